// A kinematic replay of the committed trajectories through the shared whole-body controller (walk.yaml's tasks;
// no dynamics, no DART): the TrajectoryPlayer's references drive the CoM task, the stance soles as contact
// constraints, the swing sole's pose task and the posture. The sanity check of the player's output for the
// closed loop: the feet end where the motion puts them, the stance feet do not move, the CoM follows.
#include <gtest/gtest.h>

#include "locoman/experiment/walk_config.hpp"
#include "locoman/trajectory/player.hpp"
#include "locoman/wbc/whole_body_controller.hpp"
#include "test_paths.hpp"

namespace locoman {
namespace {

struct Replay {
  double final_spacing = 0.0;     // m, y distance between the soles at the end
  double stance_motion = 0.0;     // m, largest motion of a sole while the reference holds it in contact
  double com_error = 0.0;         // m, largest |CoM - reference| after the ramp
  double com_final_error = 0.0;   // m
  int failures = 0;
};

Replay replay(const std::string& motion, bool follow_contacts) {
  static const io::WalkConfig cfg = io::loadWalkConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/walk.yaml");
  const model::RobotModel& m = *cfg.robot.model;
  wbc::WholeBodyController w(m, cfg.settings.wbc);
  trajectory::TrajectoryPlayer player;
  player.load(std::string(LOCOMAN_SOURCE_DIR) + "/trajectories/icub/" + motion, {cfg.settings.wbc.dt});
  player.requireJoints(m.jointNames());
  const int com = w.taskIndex("com"), foot[2] = {w.taskIndex("left_foot"), w.taskIndex("right_foot")};
  const int posture = w.taskIndex("posture");
  std::vector<std::pair<int, model::FrameId>> frames;
  for (const char* t : {"waist", "torso", "head"}) frames.emplace_back(w.taskIndex(t), m.frameId(w.task(w.taskIndex(t)).frame));
  const model::FrameId sole[2] = {m.frameId("l_sole"), m.frameId("r_sole")};
  Eigen::VectorXd q = player.trajectory().q.col(0), v = Eigen::VectorXd::Zero(m.nv());
  model::KinematicsData kin = m.createData(), kref = m.createData();
  kin.update(m, q, v);
  trajectory::RampIn ramp;
  ramp.q = q;
  ramp.com = kin.com();
  ramp.world_T_left = kin.framePose(m, sole[0]);
  ramp.world_T_right = kin.framePose(m, sole[1]);
  ramp.duration = 0.5;
  EXPECT_TRUE(player.start(ramp));
  Replay out;
  Eigen::Isometry3d held[2], stance[2];
  bool was[2] = {false, false}, contact[2] = {false, false};
  const int ticks = static_cast<int>(std::lround(player.totalDuration() / cfg.settings.wbc.dt)) + 50;
  for (int n = 0; n < ticks; ++n) {
    const trajectory::Reference& r = player.step();
    // As the closed loop does (sim/walking.cpp): a foot that touches down keeps the pose where it landed.
    bool in[2] = {r.contact[0] || !follow_contacts, r.contact[1] || !follow_contacts};
    for (int side = 0; side < 2; ++side) {
      if (in[side] && !contact[side]) stance[side] = kin.framePose(m, sole[side]);
      if (in[side] && n == 0) stance[side] = r.world_T_sole[side];
      contact[side] = in[side];
    }
    w.setContacts(in[0], stance[0], in[1], stance[1]);
    for (int side = 0; side < 2; ++side) {
      w.setEnabled(foot[side], !in[side]);
      w.setPoseTarget(foot[side], r.world_T_sole[side], r.sole_linear_velocity[side], r.sole_angular_velocity[side]);
    }
    w.setComTarget(com, r.com, r.com_velocity);
    w.setPostureTarget(posture, r.q.tail(m.nj()));
    kref.update(m, r.q, r.v);
    for (const auto& [task, frame] : frames) {
      w.setPoseTarget(task, kref.framePose(m, frame), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    }
    const wbc::Command& c = w.step(q, v);
    q = c.q_next;
    v = c.v;
    kin.update(m, q, v);
    for (int side = 0; side < 2; ++side) {
      const Eigen::Isometry3d T = kin.framePose(m, sole[side]);
      if (r.contact[side] && !r.ramping) {
        if (!was[side]) held[side] = T;
        out.stance_motion = std::max(out.stance_motion, (T.translation() - held[side].translation()).norm());
      }
      was[side] = r.contact[side] && !r.ramping;
    }
    if (!r.ramping) out.com_error = std::max(out.com_error, (kin.com() - r.com).norm());
    out.com_final_error = (kin.com() - r.com).norm();
  }
  out.final_spacing = kin.framePose(m, sole[0]).translation().y() - kin.framePose(m, sole[1]).translation().y();
  out.failures = w.failures();
  return out;
}

TEST(PlayerReplay, TheFootSpreadsThroughTheWholeBodyController) {
  for (const auto& [motion, spacing] : std::vector<std::pair<std::string, double>>{
           {"foot_spread_left", 0.20}, {"foot_spread_right", 0.20}, {"return_home_left", 0.14}}) {
    const Replay r = replay(motion, true);
    EXPECT_NEAR(r.final_spacing, spacing, 0.01) << motion;
    EXPECT_LE(r.stance_motion, 0.001) << motion;
    EXPECT_LE(r.com_error, 0.02) << motion;
    EXPECT_LE(r.com_final_error, 0.005) << motion;
    EXPECT_EQ(r.failures, 0) << motion;
  }
  // Control case: with the player's contact schedule ignored (both feet held) the foot does not get there.
  const Replay c = replay("foot_spread_left", false);
  EXPECT_GT(std::abs(c.final_spacing - 0.20), 0.01);
}

TEST(PlayerReplay, TheStandUpsFollowThroughTheWholeBodyController) {
  for (const char* motion : {"stand_up", "sit_to_stand"}) {
    const Replay r = replay(motion, true);
    EXPECT_NEAR(r.final_spacing, 0.14, 0.01) << motion;
    EXPECT_LE(r.stance_motion, 0.001) << motion;
    EXPECT_LE(r.com_error, 0.02) << motion;
    EXPECT_LE(r.com_final_error, 0.005) << motion;
    EXPECT_EQ(r.failures, 0) << motion;
  }
}

}  // namespace
}  // namespace locoman
