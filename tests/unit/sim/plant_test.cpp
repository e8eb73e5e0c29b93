// The plant's disturbances and departures from the model (issue 16): pushes (parsed, applied as the impulse they
// name: checked against the robot's momentum in free flight), link mass and CoM spreads (seeded, within their
// bounds), joint friction (it holds a joint that gravity would move), and their YAML keys.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "locoman/core/error.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/sim/simulator.hpp"
#include "../../support/test_paths.hpp"

namespace locoman::sim {
namespace {

TEST(Push, ParsesStartForceAndDuration) {
  const Push p = parsePush("1.5:-40,0.5,1e1:0.2");
  EXPECT_DOUBLE_EQ(p.start, 1.5);
  EXPECT_DOUBLE_EQ(p.force.x(), -40.0);
  EXPECT_DOUBLE_EQ(p.force.y(), 0.5);
  EXPECT_DOUBLE_EQ(p.force.z(), 10.0);
  EXPECT_DOUBLE_EQ(p.duration, 0.2);
}

TEST(Push, MalformedTextIsAnErrorNamingTheField) {
  for (const char* bad : {"", "1:2,3,4", "1:2,3:0.1", "1:2,3,4,5:0.1", "x:1,2,3:0.1", "1:1,2,3:0", "-1:1,2,3:0.1",
                          "1:1,nan,3:0.1", "1:1,2,3:0.1:7", "1:1,2,3:0.1s"}) {
    try {
      (void)parsePush(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("expected T:FX,FY,FZ:D"), std::string::npos) << e.what();
    }
  }
}

class PlantTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { robot_ = new io::Robot(io::loadRobot(locoman::testing::icubRobotYaml())); }
  static void TearDownTestSuite() {
    delete robot_;
    robot_ = nullptr;
  }
  const model::RobotModel& model() const { return *robot_->model; }
  SimulatorSettings settings() const {
    SimulatorSettings s;
    s.left_sole_frame = robot_->description.frames.left_sole;
    s.right_sole_frame = robot_->description.frames.right_sole;
    return s;
  }
  // The home posture 2 m above the ground (free flight).
  Eigen::VectorXd inTheAir() const {
    Eigen::VectorXd q = robot_->description.home->q;
    q[2] += 2.0;
    return q;
  }
  static io::Robot* robot_;
};
io::Robot* PlantTest::robot_ = nullptr;

// In free flight the robot's linear momentum changes by m g t plus the pushes' impulses (Newton; the joints' servos
// are internal forces): two pushes, one partly outside the run, in different directions.
TEST_F(PlantTest, PushesDeliverTheirImpulseToTheRobotsMomentum) {
  SimulatorSettings s = settings();
  s.pushes.push_back(parsePush("0.05:30,-20,10:0.1"));
  s.pushes.push_back(parsePush("0.25:-60,0,0:0.2"));  // half of it after the run's 0.35 s
  Simulator sim(model(), s);
  const Eigen::VectorXd q0 = inTheAir();
  sim.reset(q0, Eigen::VectorXd::Zero(model().nv()));
  const double m = sim.totalMass();
  const int steps = 350;
  Eigen::Vector3d c_prev = sim.com();
  for (int k = 0; k < steps; ++k) {
    c_prev = sim.com();
    sim.step();
  }
  ASSERT_FALSE(sim.contacts().foot_contact[0] || sim.contacts().foot_contact[1]);
  // The CoM velocity from the last step's displacement (semi-implicit Euler: v_{k+1} = (c_{k+1} - c_k) / dt).
  const double dt = s.time_step;
  const Eigen::Vector3d vc = (sim.com() - c_prev) / dt;
  const double T = steps * dt;
  const Eigen::Vector3d impulse = Eigen::Vector3d(30, -20, 10) * 0.1 + Eigen::Vector3d(-60, 0, 0) * 0.1;
  const Eigen::Vector3d expected = (impulse + Eigen::Vector3d(0, 0, -m * s.gravity * T)) / m;
  EXPECT_LT((vc - expected).norm(), 1e-3) << vc.transpose() << " vs " << expected.transpose();
  EXPECT_EQ(sim.disturbances().pushes, 2);
  EXPECT_NEAR(sim.disturbances().push_impulse, std::sqrt(30 * 30 + 20 * 20 + 10 * 10) * 0.1 + 60 * 0.1, 1e-9);
}

// The spreads: seeded (the same seed, the same plant; another seed, another), masses within the spread, CoMs moved
// while the total mass is kept when only the CoMs spread.
TEST_F(PlantTest, MassAndComSpreadsAreSeededAndBounded) {
  const Eigen::VectorXd q = inTheAir();
  const Eigen::VectorXd v = Eigen::VectorXd::Zero(model().nv());
  auto plant = [&](double mass_spread, double com_spread, unsigned seed) {
    SimulatorSettings s = settings();
    s.mismatch.link_mass_spread = mass_spread;
    s.mismatch.link_com_spread = com_spread;
    s.mismatch.seed = seed;
    auto sim = std::make_unique<Simulator>(model(), s);
    sim->reset(q, v);
    return std::make_pair(sim->totalMass(), sim->com());
  };
  const auto nominal = plant(0.0, 0.0, 1);
  const auto a = plant(0.1, 0.1, 7), b = plant(0.1, 0.1, 7), c = plant(0.1, 0.1, 8);
  EXPECT_DOUBLE_EQ(a.first, b.first);
  EXPECT_EQ(a.second, b.second);
  EXPECT_NE(a.first, c.first);
  EXPECT_NEAR(a.first, nominal.first, 0.1 * nominal.first);
  EXPECT_GT(std::abs(a.first - nominal.first), 1e-4);
  const auto com_only = plant(0.0, 0.1, 7);
  EXPECT_NEAR(com_only.first, nominal.first, 1e-9);
  const double shift = (com_only.second - nominal.second).norm();
  EXPECT_GT(shift, 1e-4);
  EXPECT_LT(shift, 0.02);  // 10 % of each link's CoM offset from its joint: millimetres on the whole body
}

// Coulomb joint friction: the robot standing at home on limp joints (implicit PD with a millionth of the servo's
// stiffness) collapses under gravity; with a joint friction above every gravity torque it stays as it stood.
TEST_F(PlantTest, JointFrictionHoldsAJointAgainstGravity) {
  auto swing = [&](double friction) {
    SimulatorSettings s = settings();
    s.servo = "implicit_pd";
    s.servo_full_effort_error = 1e6;  // kp = effort / 1e6: a limp joint
    s.joint_friction = friction;
    Simulator sim(model(), s);
    const Eigen::VectorXd q = robot_->description.home->q;
    sim.reset(q, Eigen::VectorXd::Zero(model().nv()));
    for (int k = 0; k < 200; ++k) sim.step();
    Eigen::VectorXd qq(model().nq()), vv(model().nv());
    sim.state(qq, vv);
    return (qq.tail(model().nj()) - q.tail(model().nj())).cwiseAbs().maxCoeff();
  };
  const double limp = swing(0.0), held = swing(200.0);
  EXPECT_GT(limp, 0.01);
  EXPECT_LT(held, 0.2 * limp);
}

// servo: bounded: every joint's effort within its limit. In the air, a 0.4 rad jump of the left knee's reference and
// of the left elbow's: with contact_chains the velocity-driven knee takes it in one step at several times its effort
// limit (the control case); with bounded no joint is velocity-driven and no effort exceeds its limit.
TEST_F(PlantTest, BoundedServosKeepEveryEffortWithinItsLimit) {
  auto jump = [&](const std::string& servo, double& worst_ratio, int& velocity_driven) {
    SimulatorSettings s = settings();
    s.servo = servo;
    Simulator sim(model(), s);
    const Eigen::VectorXd q = inTheAir();
    sim.reset(q, Eigen::VectorXd::Zero(model().nv()));
    Eigen::VectorXd ref = q.tail(model().nj());
    const auto& names = model().jointNames();
    for (int j = 0; j < model().nj(); ++j) {
      if (names[j] == "l_knee") ref[j] -= 0.4;
      if (names[j] == "l_elbow") ref[j] += 0.4;
    }
    sim.setJointReference(ref, Eigen::VectorXd::Zero(model().nj()));
    worst_ratio = 0.0;
    velocity_driven = 0;
    for (int k = 0; k < 100; ++k) {
      sim.step();
      for (int j = 0; j < model().nj(); ++j) {
        worst_ratio = std::max(worst_ratio, std::abs(sim.jointEfforts()[j]) / sim.effortLimit()[j]);
        velocity_driven += sim.jointDrives()[j] == JointDrive::kVelocity ? 1 : 0;
      }
    }
  };
  double ratio = 0.0;
  int velocity = 0;
  jump("contact_chains", ratio, velocity);
  EXPECT_GT(ratio, 1.5);
  EXPECT_GT(velocity, 0);
  jump("bounded", ratio, velocity);
  EXPECT_EQ(velocity, 0);
  EXPECT_LE(ratio, 1.0 + 1e-6);
}

TEST(PlantConfig, MismatchAndJointFrictionAreReadFromTheSimulationMapping) {
  const std::string src = locoman::testing::sourcePath("problems/icub/walk.yaml");
  std::ifstream in(src);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // The shipped file's own mismatch line (+-10 % by default) is replaced by the test's.
  const std::size_t own = text.find("\n  mismatch:");
  ASSERT_NE(own, std::string::npos);
  text.erase(own + 1, text.find('\n', own + 1) - own);
  const std::string anchor = "  joint_damping: 0.0";
  const std::size_t at = text.find(anchor);
  ASSERT_NE(at, std::string::npos);
  const std::string dir = locoman::testing::sourcePath("problems/icub/");
  auto write = [&](const std::string& extra) {
    std::string t = text;
    t.insert(at, extra);
    const std::string path = dir + "plant_test_walk.yaml";
    std::ofstream(path) << t;
    return path;
  };
  {
    const std::string path = write(
        "  joint_friction: 0.3\n  mismatch: {link_mass_spread: 0.1, link_com_spread: 0.05, seed: 9, "
        "com_offset: [0.0, 0.01, 0.0]}\n");
    const io::WalkConfig c = io::loadWalkConfig(path);
    EXPECT_DOUBLE_EQ(c.settings.sim.joint_friction, 0.3);
    EXPECT_DOUBLE_EQ(c.settings.sim.mismatch.link_mass_spread, 0.1);
    EXPECT_DOUBLE_EQ(c.settings.sim.mismatch.link_com_spread, 0.05);
    EXPECT_EQ(c.settings.sim.mismatch.seed, 9u);
    EXPECT_DOUBLE_EQ(c.settings.sim.mismatch.com_offset.y(), 0.01);
    std::remove(path.c_str());
  }
  for (const char* bad : {"  mismatch: {link_mass_spread: 0.7}\n", "  mismatch: {link_com_spread: -0.1}\n",
                          "  mismatch: {seed: 1.5}\n", "  mismatch: {spread: 0.1}\n", "  joint_friction: -1\n"}) {
    const std::string path = write(bad);
    EXPECT_THROW((void)io::loadWalkConfig(path), ConfigError) << bad;
    std::remove(path.c_str());
  }
}

}  // namespace
}  // namespace locoman::sim
