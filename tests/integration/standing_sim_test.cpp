// The high-level mode in closed loop in DART with zero velocity commands: the robot stands still for 10 s.
#include <gtest/gtest.h>

#include "locoman/io/gait_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/sim/walking.hpp"
#include "../support/test_paths.hpp"

namespace locoman::sim {
namespace {

wbc::TaskSettings task(const char* name, wbc::TaskType type, const char* frame, double gain, double weight) {
  wbc::TaskSettings t;
  t.name = name;
  t.type = type;
  t.frame = frame;
  t.gain = gain;
  t.weight = weight;
  return t;
}

TEST(StandingSim, ZeroCommandsKeepTheComWithinOneCentimetre) {
  const io::Robot robot = io::loadRobot(locoman::testing::icubRobotYaml());
  const io::GaitConfig gc = io::loadGaitConfig(locoman::testing::sourcePath("problems/icub/ismpc.yaml"));
  WalkSettings ws;
  ws.gait = gc.settings;
  ws.left_foot = gc.left_foot;
  ws.right_foot = gc.right_foot;
  ws.sole = robot.description.sole;
  ws.frames = robot.description.frames;
  ws.home = robot.description.home->q;
  ws.wbc.tasks = {task("com", wbc::TaskType::kCom, "", 10, 10), task("left_foot", wbc::TaskType::kPose, "l_sole", 10, 10),
                  task("right_foot", wbc::TaskType::kPose, "r_sole", 10, 10),
                  task("waist", wbc::TaskType::kOrientation, "root_link", 5, 1),
                  task("torso", wbc::TaskType::kOrientation, "chest", 5, 1),
                  task("head", wbc::TaskType::kOrientation, "head", 5, 0.1),
                  task("posture", wbc::TaskType::kPosture, "", 5, 0.01)};
  WalkingSimulation walk(*robot.model, ws, gait::CommandSchedule({{0.0, 0.0, 0.0, 0.0}}));
  Eigen::Vector3d com0 = Eigen::Vector3d::Zero();
  double drift = 0.0;
  int n = 0;
  walk.run(10.0, [&](const WalkSample& s) {
    if (n++ == 0) com0 = s.com;
    drift = std::max(drift, (s.com - com0).norm());
    EXPECT_FALSE(s.fallen) << s.t;
  });
  const WalkSummary sum = walk.summary();
  EXPECT_NEAR(sum.duration, 10.0, 1e-9);
  EXPECT_FALSE(sum.fell) << sum.fall_reason;
  EXPECT_LT(drift, 0.01);
  EXPECT_LT(sum.com_rms_error, 0.01);
  EXPECT_GT(sum.worst_position_margin, 0.0);  // joint limits never reached
  EXPECT_GE(sum.zmp_in_support_share, 0.95);
  EXPECT_EQ(sum.controller_failures, 0);
}

}  // namespace
}  // namespace locoman::sim
