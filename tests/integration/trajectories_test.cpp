// The committed pre-optimised trajectories (trajectories/icub/<motion>/): not stale (their meta.yaml's hashes of
// the specification, robot, URDF and home posture match the files), converged, and every one passes the
// independent checker; the checker's control cases (the same trajectories made infeasible in known ways) fail it.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "locoman/io/motion_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/offline/optimiser.hpp"
#include "locoman/trajectory/trajectory.hpp"
#include "locoman/verify/trajectory_checker.hpp"
#include "test_paths.hpp"

namespace locoman {
namespace {

namespace fs = std::filesystem;

const char* const kMotions[] = {"foot_spread_left", "foot_spread_right", "return_home_left", "stand_up", "sit_to_stand"};

std::string source(const std::string& rel) { return std::string(LOCOMAN_SOURCE_DIR) + "/" + rel; }
std::string folder(const std::string& motion) { return source("trajectories/icub/" + motion); }

const io::Robot& robot() {
  static const io::Robot r = io::loadRobot(source("problems/icub/robot.yaml"));
  return r;
}

TEST(CommittedTrajectories, EveryMotionSpecificationHasOne) {
  std::vector<std::string> specs;
  for (const auto& e : fs::directory_iterator(source("problems/icub/motions"))) {
    if (e.path().extension() == ".yaml") specs.push_back(e.path().stem().string());
  }
  EXPECT_EQ(specs.size(), std::size(kMotions));
  for (const auto& s : specs) {
    EXPECT_TRUE(fs::exists(folder(s) + "/trajectory.csv")) << s << ": run scripts/regenerate_trajectories.sh";
    EXPECT_TRUE(fs::exists(folder(s) + "/meta.yaml")) << s;
    EXPECT_TRUE(fs::exists(folder(s) + "/check.txt")) << s;
    EXPECT_TRUE(fs::exists(folder(s) + "/trajectory.png")) << s;
  }
}

TEST(CommittedTrajectories, AreNotStale) {
  // meta.yaml names its inputs relative to the repository (the regenerate script runs there).
  for (const char* m : kMotions) {
    const io::TrajectoryMeta meta = io::readTrajectoryMeta(folder(m));
    EXPECT_EQ(meta.motion, m);
    EXPECT_TRUE(meta.converged) << m << ": " << meta.status;
    const struct {
      std::string file, hash, what;
    } inputs[] = {{meta.spec_file, meta.spec_sha256, "specification"},
                  {meta.robot_file, meta.robot_sha256, "robot specification"},
                  {meta.urdf_file, meta.urdf_sha256, "URDF"},
                  {meta.home_file, meta.home_sha256, "home posture"}};
    for (const auto& in : inputs) {
      EXPECT_EQ(offline::sha256File(source(in.file)), in.hash)
          << m << ": the " << in.what << " " << in.file << " changed since the trajectory was made; regenerate it with "
          << "scripts/regenerate_trajectories.sh";
    }
    const trajectory::Trajectory t = trajectory::readTrajectoryCsv(folder(m) + "/trajectory.csv");
    EXPECT_EQ(t.header.spec_sha256, meta.spec_sha256) << m;
    EXPECT_EQ(t.header.urdf_sha256, meta.urdf_sha256) << m;
    EXPECT_LT(meta.wall_time, 60.0) << m;  // as measured when it was made (benchmarks/offline_bench.cpp measures)
    EXPECT_LE(meta.max_violation, 1e-6) << m;
  }
}

TEST(CommittedTrajectories, PassTheIndependentChecker) {
  for (const char* m : kMotions) {
    const verify::CheckReport r =
        verify::checkTrajectory(folder(m) + "/trajectory.csv", robot().description, verify::CheckSettings{});
    EXPECT_TRUE(r.passed()) << m << ":\n" << r.failures();
    EXPECT_NEAR(r.mass, 33.06, 0.01) << m;
    for (const char* item : {"friction_feasible_mu_low", "friction_and_torque_feasible_mu_high", "zmp_margin",
                             "zmp_full_vs_model", "stance_drift", "self_collision_distance", "joint_velocity_ratio"}) {
      EXPECT_NE(r.item(item), nullptr) << m << ": " << item;
    }
    const double fs_margin = r.item("zmp_margin")->value;
    EXPECT_GE(fs_margin, 0.01) << m;
  }
}

/// A committed trajectory rewritten with a change, checked.
verify::CheckReport checkVariant(const std::string& motion, const std::function<void(trajectory::Trajectory&)>& edit,
                                 const model::RobotDescription& d, const std::string& name) {
  trajectory::Trajectory t = trajectory::readTrajectoryCsv(folder(motion) + "/trajectory.csv");
  edit(t);
  const std::string path = std::string(LOCOMAN_BINARY_DIR) + "/tests/" + name + ".csv";
  trajectory::writeTrajectoryCsv(path, t);
  return verify::checkTrajectory(path, d, verify::CheckSettings{});
}

TEST(CheckerControlCases, TheSameMotionThreeTimesFasterIsDynamicallyInfeasible) {
  // Same knots, a third of the knot interval: accelerations x9. The kinematic items still pass; the full dynamics
  // (the ZMP leaves the support, no force distribution exists) must not.
  const verify::CheckReport r = checkVariant(
      "foot_spread_left",
      [](trajectory::Trajectory& t) {
        t.header.knot_interval /= 3.0;
        t.t /= 3.0;
      },
      robot().description, "fast");
  EXPECT_FALSE(r.passed());
  EXPECT_FALSE(r.item("zmp_margin")->passed) << r.text();
  EXPECT_FALSE(r.item("friction_feasible_mu_low")->passed) << r.text();
  EXPECT_TRUE(r.item("stance_drift")->passed) << r.text();
}

TEST(CheckerControlCases, DartsDefaultInertiaForMasslessLinksIsCaught) {
  model::RobotDescription d = robot().description;
  // DART gives links without <inertial> 1 kg (iCub would weigh 207 kg); the model sets them to 1e-9 kg. With 50 g
  // each (RobotModel refuses 1 kg: it tells frames from links by mass) DART's mass is 8.7 kg off.
  d.model.massless_link_mass = 0.05;
  const verify::CheckReport r = checkVariant("foot_spread_left", [](trajectory::Trajectory&) {}, d, "heavy");
  EXPECT_GT(r.mass, 41.0);
  EXPECT_NEAR(r.urdf_mass, 33.06, 0.01);
  EXPECT_FALSE(r.item("mass")->passed);
}

TEST(CheckerControlCases, WeakKneesCannotHoldTheStandUp) {
  model::RobotDescription d = robot().description;
  for (const char* knee : {"l_knee", "r_knee"}) d.model.limit_overrides[knee].effort = 5.0;  // N m (URDF: 37)
  const verify::CheckReport r = checkVariant("stand_up", [](trajectory::Trajectory&) {}, d, "weak");
  EXPECT_FALSE(r.item("friction_and_torque_feasible_mu_high")->passed) << r.text();
  EXPECT_TRUE(r.item("friction_feasible_mu_low")->passed) << r.text();
}

TEST(CheckerControlCases, AStanceFootThatSlidesIsCaught) {
  // The base (and so both stance feet) moved 5 mm at one double-support knot.
  const verify::CheckReport r = checkVariant(
      "foot_spread_left", [](trajectory::Trajectory& t) { t.q(0, 10) += 0.005; }, robot().description, "slide");
  EXPECT_FALSE(r.item("stance_drift")->passed) << r.text();
  EXPECT_GT(r.item("stance_drift")->value, 0.004);
}

TEST(CheckerControlCases, AnArmThroughTheBodyIsASelfCollision) {
  const verify::CheckReport r = checkVariant(
      "foot_spread_left",
      [](trajectory::Trajectory& t) {
        // The left arm hanging straight down, slightly backwards: the hand in the thigh and the pelvis.
        for (int k = 0; k < t.knots(); ++k) {
          t.q(7 + 6, k) = 0.1;   // l_shoulder_pitch
          t.q(7 + 7, k) = 0.0;   // l_shoulder_roll
          t.q(7 + 8, k) = 0.0;   // l_shoulder_yaw
          t.q(7 + 9, k) = 0.3;   // l_elbow
        }
      },
      robot().description, "arm");
  EXPECT_FALSE(r.item("self_collision_distance")->passed) << r.text();
}

}  // namespace
}  // namespace locoman
