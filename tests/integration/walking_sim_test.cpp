// The high-level mode in closed loop in DART, configured by problems/icub/walk.yaml: standing still and walking.
#include <gtest/gtest.h>

#include <algorithm>

#include "locoman/io/walk_config.hpp"
#include "../support/test_paths.hpp"

namespace locoman::sim {
namespace {

const io::WalkConfig& config() {
  static const io::WalkConfig c = io::loadWalkConfig(locoman::testing::sourcePath("problems/icub/walk.yaml"));
  return c;
}

struct Outcome {
  WalkSummary summary;
  double com_drift = 0.0;  // max |com - com at the first tick|, m
  bool limits_held = true;
};

Outcome simulate(const gait::CommandSchedule& commands, double duration) {
  WalkingSimulation walk(*config().robot.model, config().settings, commands);
  Outcome r;
  Eigen::Vector3d com0 = Eigen::Vector3d::Zero();
  int n = 0;
  walk.run(duration, [&](const WalkSample& s) {
    if (n++ == 0) com0 = s.com;
    r.com_drift = std::max(r.com_drift, (s.com - com0).norm());
    r.limits_held = r.limits_held && s.position_margin >= 0.0;
  });
  r.summary = walk.summary();
  return r;
}

TEST(WalkingSim, StandingStillForTenSecondsKeepsTheComWithinOneCentimetre) {
  const Outcome r = simulate(gait::CommandSchedule({{0.0, 0.0, 0.0, 0.0}}), 10.0);
  EXPECT_NEAR(r.summary.duration, 10.0, 1e-9);
  EXPECT_FALSE(r.summary.fell) << r.summary.fall_reason;
  EXPECT_LT(r.com_drift, 0.01);
  EXPECT_TRUE(r.limits_held);
  EXPECT_GE(r.summary.zmp_in_support_share, 0.95);
  EXPECT_EQ(r.summary.controller_failures, 0);
}

// 3 m forward at 0.15 m/s, then a stop: no fall, joint limits never exceeded, CoM tracked within 2 cm RMS, the
// measured ZMP inside the support polygon in at least 95 % of the samples, and the base ends within 0.2 m or a
// quarter of the path (whichever is larger) of the commanded unicycle's end.
TEST(WalkingSim, ThreeMetresForward) {
  const Outcome r = simulate(gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}}), 26.0);
  const WalkSummary& s = r.summary;
  ASSERT_FALSE(s.fell) << s.fall_reason << " at " << s.fall_time;
  EXPECT_TRUE(r.limits_held);
  EXPECT_GT(s.worst_position_margin, 0.0);
  EXPECT_LT(s.com_rms_error, 0.02);
  EXPECT_GE(s.zmp_in_support_share, 0.95);
  EXPECT_NEAR(s.unicycle_path, 3.0, 1e-6);
  EXPECT_LT(s.end_error, std::max(0.2, 0.25 * s.unicycle_path));
  EXPECT_GT(s.displacement.x(), 2.0);
  EXPECT_EQ(s.controller_failures, 0);
  EXPECT_EQ(s.gait_failures, 0);
}

}  // namespace
}  // namespace locoman::sim
