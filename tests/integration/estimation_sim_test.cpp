// The floating-base estimator against DART's truth in a closed-loop walk of problems/icub/walk.yaml, the sensors'
// noise, biases, quantisation and latencies on (iCub's defaults), the controllers reading the estimate. Control
// cases: the same walk with the estimator's leg odometry off (IMU dead reckoning) and with a miscalibrated gyroscope
// (a yaw-rate offset the filter cannot observe) drift beyond the bound the estimator meets.
#include <gtest/gtest.h>

#include <cmath>

#include "locoman/experiment/walk_config.hpp"
#include "../support/test_paths.hpp"

namespace locoman::sim {
namespace {

const io::WalkConfig& config() {
  static const io::WalkConfig c = io::loadWalkConfig(locoman::testing::sourcePath("problems/icub/walk.yaml"));
  return c;
}

// 1.5 m forward while turning 0.1 rad/s for 10 s (a curved path: the yaw estimate matters), then stopping.
const gait::CommandSchedule& commands() {
  static const gait::CommandSchedule c({{0.0, 0.15, 0.0, 0.1}, {10.0, 0.0, 0.0, 0.0}});
  return c;
}

// The bounds the estimator must meet (drift: the base's ground-plane error at the end per metre walked).
constexpr double kMaxDriftPerMetre = 0.01;       // 1 cm per m
constexpr double kMaxVelocityRms = 0.02;         // m/s
constexpr double kMaxComRms = 0.005;             // m

WalkSummary walk(const LoopEstimationSettings& e, double duration = 12.0) {
  WalkSettings s = config().settings;
  // The position-controlled walk (the controller on its own reference state, no stabiliser): the estimate then
  // feeds the runtime's measured state (anchoring, contacts, the walking LIP's re-initialisation). walk.yaml's
  // state feedback and stabiliser on the estimate are walking_sim_test's (its biased-estimate control case too).
  s.state_feedback = false;
  s.use_stabilizer = false;
  s.estimation = e;
  WalkingSimulation w(*config().robot.model, s, commands());
  w.run(duration);
  return w.summary();
}

LoopEstimationSettings defaults(bool feedback) {
  LoopEstimationSettings e;
  e.enabled = true;
  e.feedback = feedback;
  return e;
}

TEST(EstimationInTheLoop, TheControllersWalkOnTheEstimateAndItTracksTheTruth) {
  const WalkSummary r = walk(defaults(true));
  const EstimationStatistics& e = r.estimation;
  EXPECT_FALSE(r.fell) << r.fall_reason;
  ASSERT_TRUE(e.enabled);
  EXPECT_TRUE(e.feedback);
  EXPECT_GT(e.path_length, 1.2);
  EXPECT_LT(e.drift_per_metre, kMaxDriftPerMetre);
  EXPECT_LT(e.base_velocity_rms_error, kMaxVelocityRms);
  EXPECT_LT(e.com_rms_error, kMaxComRms);
  EXPECT_LT(e.com_velocity_rms_error, kMaxVelocityRms);
  EXPECT_LT(e.tilt_max_error, 0.02);
  EXPECT_EQ(e.resets, 0);
  // Detected contacts (F/T with hysteresis) agree with the simulator's (10 N) but for touch-downs and lift-offs.
  EXPECT_LT(static_cast<double>(e.contact_mismatch_ticks) / (r.duration / 0.01), 0.05);
  EXPECT_LT(r.com_rms_error, 0.02);
  EXPECT_GT(r.zmp_in_support_share, 0.95);
  std::printf("estimate in the loop: drift %.5f m/m over %.2f m, base %.4f m RMS (max %.4f), velocity %.4f m/s RMS, "
              "CoM %.4f m RMS, CoM velocity %.4f m/s RMS, tilt max %.4f rad, yaw end %.4f rad, contact mismatches %ld\n",
              e.drift_per_metre, e.path_length, e.base_rms_error, e.base_max_error, e.base_velocity_rms_error,
              e.com_rms_error, e.com_velocity_rms_error, e.tilt_max_error, e.yaw_final_error,
              e.contact_mismatch_ticks);
}

TEST(EstimationInTheLoop, ControlCasesDriftBeyondTheBound) {
  // The robot walks on the truth here (feedback off), so the runs are the same walk; only the estimate differs.
  LoopEstimationSettings no_odometry = defaults(false);
  no_odometry.estimator.use_kinematics = false;
  const WalkSummary a = walk(no_odometry);
  EXPECT_FALSE(a.fell);
  EXPECT_GT(a.estimation.drift_per_metre, kMaxDriftPerMetre);
  LoopEstimationSettings biased = defaults(false);
  biased.sensors.imu.gyro_offset = Eigen::Vector3d(0.0, 0.0, 0.02);  // rad/s about the IMU's z: yaw drifts
  const WalkSummary b = walk(biased);
  EXPECT_FALSE(b.fell);
  EXPECT_GT(b.estimation.drift_per_metre, kMaxDriftPerMetre);
  std::printf("control cases: odometry off drift %.4f m/m (velocity %.4f m/s RMS); gyro z offset 0.02 rad/s drift "
              "%.4f m/m (yaw end %.4f rad)\n",
              a.estimation.drift_per_metre, a.estimation.base_velocity_rms_error, b.estimation.drift_per_metre,
              b.estimation.yaw_final_error);
}

}  // namespace
}  // namespace locoman::sim
