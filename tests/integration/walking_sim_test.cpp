// The high-level mode in closed loop in DART, configured by problems/icub/walk.yaml: standing still and walking.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <cstdio>

#include "locoman/experiment/walk_config.hpp"
#include "locoman/io/gait_config.hpp"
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
  double base_turn = 0.0;  // rad, the base's yaw change from the first tick to the last (unwrapped)
  double feet_heading = 0.0;  // rad, the mean orientation of the gait's last left and right footsteps
  double saturated_share = 0.0;  // ticks in which a joint reached its effort bound in some physics step
  stabilizer::StabilizerCounters stabilizer;
};

// The shipped walk.yaml (balance feedback on: the controller on the measured state, the LIP stabiliser), its open
// loop (the controller on its integrated reference, no stabiliser), the measured state without the stabiliser, and
// the shipped loop with the former fixed kinematic box and the T-RO timing rule alone (issue 16's control case).
enum class Variant { kShipped, kOpenLoop, kMeasuredState, kFormerBox, kBiasedEstimate };

// The biased estimator of the control case: the base's roll read 0.04 rad off (2.3 degrees, an IMU mounted that much
// askew): the measured CoM seems 2 cm to the side of the true one at iCub's CoM height.
constexpr double kRollBias = 0.04;

WalkSettings settingsOf(Variant v) {
  WalkSettings settings = config().settings;
  if (v == Variant::kOpenLoop) {
    settings.state_feedback = false;
    settings.use_stabilizer = false;
  } else if (v == Variant::kMeasuredState) {
    settings.state_feedback = true;
    settings.use_stabilizer = false;
  } else if (v == Variant::kFormerBox) {
    auto& f = settings.gait.footsteps;
    f.kinematic_box_x = 0.30;
    f.kinematic_box_y = 0.06;
    f.kinematic_box_centre_x = 0.0;
    f.kinematic_box_centre_y = 0.0;
    f.inner_lateral.clear();
    f.timing_box_fill = 0.0;
  } else if (v == Variant::kBiasedEstimate) {
    settings.estimation.tilt_bias = Eigen::Vector2d(kRollBias, 0.0);
  }
  return settings;
}

Outcome simulate(const gait::CommandSchedule& commands, double duration, Variant variant = Variant::kShipped) {
  const WalkSettings settings = settingsOf(variant);
  WalkingSimulation walk(*config().robot.model, settings, commands);
  Outcome r;
  Eigen::Vector3d com0 = Eigen::Vector3d::Zero();
  double last_yaw = 0.0;
  int n = 0;
  walk.run(duration, [&](const WalkSample& s) {
    if (n++ == 0) {
      com0 = s.com;
      last_yaw = s.base_rpy.z();
    }
    r.com_drift = std::max(r.com_drift, (s.com - com0).norm());
    r.limits_held = r.limits_held && s.position_margin >= 0.0;
    r.base_turn += std::remainder(s.base_rpy.z() - last_yaw, 2.0 * M_PI);
    r.saturated_share += s.servo_effort_ratio >= 0.999 ? 1.0 : 0.0;
    last_yaw = s.base_rpy.z();
  });
  r.saturated_share /= std::max(1, n);
  r.summary = walk.summary();
  r.stabilizer = walk.stabilizerCounters();
  const auto& steps = walk.gait().footsteps();
  if (steps.size() >= 2) r.feet_heading = 0.5 * (steps[steps.size() - 1].theta + steps[steps.size() - 2].theta);
  return r;
}

// The acceptance for every walking scenario: no fall, joint limits never exceeded, CoM tracked within 2 cm
// RMS, the measured ZMP inside the support polygon in at least 95 % of the samples, the base ends within 0.2 m or
// a quarter of the path (whichever is larger) of the commanded unicycle's end, no failed solve.
void expectWalked(const Outcome& r, double max_saturated_share = 0.02) {
  const WalkSummary& s = r.summary;
  ASSERT_FALSE(s.fell) << s.fall_reason << " at " << s.fall_time;
  EXPECT_TRUE(r.limits_held);
  EXPECT_GT(s.worst_position_margin, 0.0);
  EXPECT_LT(s.com_rms_error, 0.02);
  EXPECT_GE(s.zmp_in_support_share, 0.95);
  EXPECT_LT(s.end_error, std::max(0.2, 0.25 * s.unicycle_path));
  EXPECT_EQ(s.controller_failures, 0);
  EXPECT_EQ(s.gait_failures, 0);
  EXPECT_LT(r.saturated_share, max_saturated_share) << "joints at their effort bound";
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

// The first double support of a walk shifts the CoM over the first stance foot with both feet down: the two
// servoed legs and the ground form a closed chain. Its internal force stays small (the feet's horizontal forces,
// which sum to the CoM's small acceleration, are each under 15 N; with DART's default mixing they reach 80-105 N),
// and the leg joints' efforts are the controller's quasi-static prediction within 20 % and 3 N m (with the
// default: a knee at 34.5 N m for a predicted 10.4).
struct DoubleSupportForces {
  double worst_force = 0.0;   // N, the larger foot's horizontal ground force
  double worst_effort = 0.0;  // N m beyond 20 % + 3 N m of the controller's quasi-static prediction
  bool both_loaded = true;    // both feet in contact in every sample
};

DoubleSupportForces firstWeightShift(double constraint_mixing) {
  WalkSettings settings = config().settings;
  settings.sim.servo_constraint_mixing = constraint_mixing;
  // On the exact plant: the reference of the effort check is the controller's quasi-static prediction from its
  // model, which the shipped +-10 % plant departs from by the mismatch (1.5 N m beyond the bound measured with it).
  settings.sim.mismatch = ModelMismatch{};
  WalkingSimulation walk(*config().robot.model, settings, gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}}));
  const auto& m = *config().robot.model;
  DoubleSupportForces r;
  walk.run(0.6, [&](const WalkSample& s) {
    if (s.t < 0.1) return;  // settling on the ground
    const auto& c = walk.simulator().contacts();
    r.both_loaded = r.both_loaded && c.foot_contact[0] && c.foot_contact[1];
    for (int side = 0; side < 2; ++side) {
      r.worst_force = std::max(r.worst_force, c.foot_wrench[side].head<2>().norm());
    }
    const auto& tau = walk.controller().command().predicted_torque;
    for (int j = 0; j < m.nj(); ++j) {
      if (walk.simulator().jointDrives()[j] != sim::JointDrive::kConstraintServo) continue;
      const double e = std::abs(walk.simulator().jointEfforts()[j] - tau[j]) - 0.2 * std::abs(tau[j]) - 3.0;
      r.worst_effort = std::max(r.worst_effort, e);
    }
  });
  return r;
}

TEST(WalkingSim, DoubleSupportHasNoInternalForceFight) {
  const DoubleSupportForces shipped = firstWeightShift(config().settings.sim.servo_constraint_mixing);
  EXPECT_TRUE(shipped.both_loaded);
  EXPECT_LT(shipped.worst_force, 15.0);
  EXPECT_LE(shipped.worst_effort, 0.0);
  // The control: with DART's default mixing the same weight shift builds up the internal force (and may lift a
  // foot off the ground: 0 N on the right foot at 0.49 s).
  const DoubleSupportForces rigid = firstWeightShift(1e-9);
  EXPECT_GT(rigid.worst_force, 30.0);
  EXPECT_GT(rigid.worst_effort, 5.0);
}

// 3 m forward at 0.15 m/s, then a stop, with the shipped balance feedback: the measured CoP keeps at least 5 mm
// from the support polygon's edge in 95 % of the ticks (15.9 mm measured; the stabiliser's QP solved every tick).
TEST(WalkingSim, ThreeMetresForward) {
  const Outcome r = simulate(gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}}), 26.0);
  expectWalked(r);
  EXPECT_NEAR(r.summary.unicycle_path, 3.0, 1e-6);
  EXPECT_GT(r.summary.displacement.x(), 2.5);
  EXPECT_GE(r.summary.cop_margin_p05, 0.005);
  ASSERT_TRUE(config().settings.use_stabilizer && config().settings.state_feedback);
  EXPECT_GE(r.stabilizer.solved, r.stabilizer.ticks);
  EXPECT_GT(r.stabilizer.ticks, 2500);
  EXPECT_EQ(r.stabilizer.fallbacks, 0);
  EXPECT_EQ(r.stabilizer.held, 0);
}

// The control case of the estimate (issue 16: "the estimator replaced by a biased one"): the shipped walk with the
// base's roll estimate biased by kRollBias. The first 8 s of it (3 m would only repeat them): it falls, or its CoP
// loses the margin ThreeMetresForward asserts.
TEST(WalkingSim, OnABiasedEstimateTheWalkLosesItsCopMargin) {
  ASSERT_TRUE(config().settings.estimation.enabled && config().settings.estimation.feedback);
  const Outcome r = simulate(gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}}), 8.0, Variant::kBiasedEstimate);
  std::printf("[ biased estimate ] roll bias %.3f rad: fell %d (%.2f s, %s), CoP p05 margin %.4f m\n", kRollBias,
              r.summary.fell, r.summary.fall_time, r.summary.fall_reason.c_str(), r.summary.cop_margin_p05);
  EXPECT_TRUE(r.summary.fell || r.summary.cop_margin_p05 < 0.005);
}

// The control case: the same walk open loop (the controller on its integrated reference, no stabiliser) walks too,
// but its CoP sits on the support's edge (p05 margin 0.004 mm before issue 16): the margin assertion above fails.
TEST(WalkingSim, ThreeMetresForwardOpenLoopHasNoCopMargin) {
  const Outcome r =
      simulate(gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}}), 26.0, Variant::kOpenLoop);
  EXPECT_FALSE(r.summary.fell);
  EXPECT_GT(r.summary.displacement.x(), 2.5);
  EXPECT_LT(r.summary.cop_margin_p05, 0.005);
}

// The controller on the measured state without the stabiliser walks as well.
TEST(WalkingSim, ThreeMetresForwardOnTheMeasuredState) {
  const Outcome r =
      simulate(gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}}), 26.0, Variant::kMeasuredState);
  expectWalked(r);
  EXPECT_GT(r.summary.displacement.x(), 2.5);
}

// Turning in place at 0.3 rad/s for 10 s, then a stop: the first second is the initial double support (the robot
// turns with its steps only), so the footsteps turn by 3.0 - 0.3 = 2.7 rad, the base with them, and it stays
// within 0.2 m of where it started. Before issue 16 the T-RO timing rule gave 2 s steps at |v| = 0 and QP1 capped
// each at pi/8: about 0.2 rad/s.
TEST(WalkingSim, TurnsInPlaceAtPointThreeRadPerSecond) {
  const Outcome r = simulate(gait::CommandSchedule({{0.0, 0.0, 0.0, 0.3}, {10.0, 0.0, 0.0, 0.0}}), 13.0);
  expectWalked(r);
  const double standing = config().settings.gait.initial_double_support;  // s
  EXPECT_NEAR(r.feet_heading, r.summary.unicycle_end.z() - 0.3 * standing, 0.1);
  EXPECT_NEAR(r.base_turn, r.feet_heading, 0.1);
  EXPECT_LT(r.summary.displacement.norm(), 0.2);
}

// Sideways to the left at 0.05 m/s for 10 s (0.45 m after the 1 s start): at least 80 % of it (0.395 m measured).
// Before issue 16 the box allowed about 0.018 m/s.
TEST(WalkingSim, SidewaysAtFiveCentimetresPerSecond) {
  const Outcome r = simulate(gait::CommandSchedule({{0.0, 0.0, 0.05, 0.0}, {10.0, 0.0, 0.0, 0.0}}), 13.0);
  expectWalked(r);
  EXPECT_GT(r.summary.displacement.y(), 0.8 * 0.05 * (10.0 - config().settings.gait.initial_double_support));
  EXPECT_LT(std::abs(r.summary.displacement.x()), 0.1);
  EXPECT_LT(std::abs(r.base_turn), 0.1);
}

// The control of the sideways test without DART: the gait generator alone with the former box (0.30 x 0.06 m,
// T-RO timing) plans the same command's footsteps 0.2 m short; with the derived box they reach 0.45 m.
TEST(WalkingSim, FormerBoxCannotPlanFiveCentimetresPerSecondSideways) {
  auto lastY = [](Variant v) {
    const WalkSettings s = settingsOf(v);
    gait::GaitGenerator g;
    g.configure(s.gait, s.left_foot, s.right_foot);
    const gait::CommandSchedule c({{0.0, 0.0, 0.05, 0.0}, {10.0, 0.0, 0.0, 0.0}});
    for (int k = 0; k < 1300; ++k) g.step(c);
    double y = 0.0;
    for (const auto& f : g.footsteps()) y = std::max(y, f.position.y() - (f.side == gait::Side::kLeft ? 0.07 : -0.07));
    return y;
  };
  const double derived = lastY(Variant::kShipped), former = lastY(Variant::kFormerBox);
  std::printf("[ sideways 0.05 m/s ] footsteps' lateral progress: derived box %.3f m, former box %.3f m\n", derived,
              former);
  EXPECT_GT(derived, 0.4);
  EXPECT_LT(former, 0.3);
}

// The script of issue 16 (problems/icub/commands/back_turn_walk.csv): 6 s backward at 0.1 m/s, 6 s turning in place
// at 0.3 rad/s (1.8 rad), 6 s forward at 0.1 m/s, a stop. The robot ends within 0.2 m of the commanded path's end
// (0.126 m measured) with its feet on the commanded 1.8 rad; the former box and timing (the control) end 0.44 m off
// (a held-out script of this kind ended 0.97 m off, having turned 1.2 of 1.8 rad).
gait::CommandSchedule backTurnWalk() {
  return io::readCommands(locoman::testing::sourcePath("problems/icub/commands/back_turn_walk.csv"));
}

TEST(WalkingSim, BackwardTurnAndWalkOnEndsOnTheCommandedPath) {
  const Outcome r = simulate(backTurnWalk(), 21.0);
  expectWalked(r);
  EXPECT_LT(r.summary.end_error, 0.2);
  EXPECT_NEAR(r.feet_heading, 1.8, 0.1);
  EXPECT_LT(r.summary.displacement.x(), -0.5);  // the walk back and the turn bring it behind and to the left
}

TEST(WalkingSim, BackwardTurnAndWalkOnWithTheFormerBoxMissesTheEnd) {
  const Outcome r = simulate(backTurnWalk(), 21.0, Variant::kFormerBox);
  EXPECT_FALSE(r.summary.fell);
  EXPECT_GT(r.summary.end_error, 0.3);
  EXPECT_GT(r.summary.gait_saturations, 100);
}

// The cusp: forward on a curve (vx 0.2 m/s, omega 0.2 rad/s) for 10 s, then backwards (vx -0.2 m/s) for 10 s.
// The commanded unicycle starts turning at t = 0, the robot only with its first step after the initial double
// support (1 s): its footsteps turn by 2 - 0.2 = 1.8 rad (to one step's turn), and the base ends on their heading.
TEST(WalkingSim, Cusp) {
  const Outcome r = simulate(
      gait::CommandSchedule({{0.0, 0.2, 0.0, 0.2}, {10.0, -0.2, 0.0, 0.0}, {20.0, 0.0, 0.0, 0.0}}), 22.0);
  // At 0.2 m/s (above the gait's 0.15 m/s cruise velocity) the stance knees and hips reach their 37 N m bound in
  // some physics step of about 10 % of the ticks.
  expectWalked(r, 0.15);
  EXPECT_NEAR(r.summary.unicycle_path, 4.0, 1e-6);
  const double standing = config().settings.gait.initial_double_support;  // s
  EXPECT_NEAR(r.feet_heading, r.summary.unicycle_end.z() - 0.2 * standing, 0.14);
  EXPECT_NEAR(r.base_turn, r.feet_heading, 0.1);
}

}  // namespace
}  // namespace locoman::sim
