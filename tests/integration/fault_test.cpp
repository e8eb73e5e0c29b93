// Faults between the operator and the closed loop in DART (issue 16), on a plant whose link masses, inertias and CoMs
// are spread by +-10 %, each fault counted: in the low-level mode, mocap
// dropouts of 0.1 s, 0.5 s and 2 s (beyond the retargeter's 1 s timeout: it returns home and approaches again), joint
// angle spikes and NaN samples on the authors' N-shift recording; the same recording as an MVN network stream whose
// datagrams are lost, reordered and duplicated; in the high-level mode a joystick lost mid-walk and injected
// whole-body solver failures. The criteria: no fall, no non-finite joint command in any tick (the runtime's
// references and the controller's command), every fault counted where the summary reports it. Control cases: a
// solver failing for 1 s mid-walk is a fall (the limit stated in docs/plant.md lies between), and the spike with
// the retargeter's spike rejection switched off reaches the joint references.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "locoman/experiment/retarget_sim_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/faults.hpp"
#include "locoman/sim/loop.hpp"
#include "locoman/sim/retargeting.hpp"
#include "sim/closed_loop.hpp"
#include "retarget_sim_support.hpp"
#include "test_paths.hpp"

namespace locoman::sim {
namespace {

using testing_support::nShift;
using testing_support::walkConfig;

const io::RetargetSimConfig& retargetConfig() { return testing_support::config(); }

struct LowLevelRun {
  RetargetSummary summary;
  long nonfinite = 0;           // ticks with a non-finite controller command or simulated state
  // rad, the largest tick-to-tick change of a joint's posture-task error (target - q) in the 50 ms after a spike
  double max_posture_jump = 0;
};

// The low-level loop on N-shift for `duration` s, every sample through `filter` (t, sample) -> sample.
// The robustness tests' plant (issue 16): link masses, inertias and CoMs spread by +-10 % (seeded).
void mismatch(SimulatorSettings& s) {
  s.mismatch.link_mass_spread = 0.1;
  s.mismatch.link_com_spread = 0.1;
  s.mismatch.seed = 2;
}

template <class Filter>
LowLevelRun lowLevel(double duration, Filter&& filter, RetargetSimSettings settings,
                     const std::vector<double>& spikes = {}) {
  mismatch(settings.sim);
  RetargetingSimulation loop(*retargetConfig().robot.model, settings);
  SamplePlayer player(nShift(), settings.settle_time);
  LowLevelRun r;
  const auto& model = *retargetConfig().robot.model;
  Eigen::VectorXd q(model.nq()), v(model.nv());
  const int posture = loop.controller().taskIndex("posture");
  Eigen::VectorXd last_target;
  while (loop.time() < duration) {
    const mocap::HumanSample* in = player.next(loop.time());
    const bool ok = loop.tick(filter(loop.time(), in));
    const wbc::Command& c = loop.controller().command();
    loop.simulator().state(q, v);
    if (!c.v.allFinite() || !c.q_next.allFinite() || !q.allFinite() || !v.allFinite()) ++r.nonfinite;
    const Eigen::VectorXd target = loop.controller().taskObject(posture).error();
    bool after_spike = false;
    for (double ts : spikes) after_spike = after_spike || (loop.time() >= ts && loop.time() < ts + 0.05);
    if (after_spike && last_target.size() == target.size()) {
      r.max_posture_jump = std::max(r.max_posture_jump, (target - last_target).cwiseAbs().maxCoeff());
    }
    last_target = target;
    if (!ok) break;
  }
  r.summary = loop.summary();
  return r;
}

TEST(Faults, MocapDropoutsSpikesAndNanSamplesInTheLowLevelMode) {
  MocapFaultSettings f;
  f.dropouts = {{2.0, 2.1}, {3.0, 3.5}, {4.0, 6.0}};
  f.spikes = {2.5, 3.8, 7.0};
  f.spike_size = 1.0;
  f.nan_samples = {2.7, 7.5};
  MocapFaults faults(f);
  const LowLevelRun r = lowLevel(
      10.0, [&](double t, const mocap::HumanSample* s) { return faults.apply(t, s); }, retargetConfig().settings,
      f.spikes);
  const RetargetSummary& s = r.summary;
  ASSERT_FALSE(s.fell) << s.fall_reason << " at " << s.fall_time;
  EXPECT_EQ(r.nonfinite, 0);
  EXPECT_EQ(s.disturbances.nonfinite_commands, 0);
  EXPECT_EQ(s.controller_failures, 0);
  EXPECT_EQ(faults.counters().dropouts, 3);
  EXPECT_EQ(faults.counters().spiked, 3);
  EXPECT_EQ(faults.counters().nan, 2);
  EXPECT_GT(faults.counters().dropped, 200);  // 2.6 s of a 108 Hz stream, sampled at the 100 Hz control rate
  // Counted where the summary reports them: the NaN samples rejected, the spikes held, one return home (the 2 s
  // dropout; the 0.1 s and 0.5 s ones are held through).
  EXPECT_EQ(s.retarget.invalid_samples, 2);
  EXPECT_GE(s.retarget.spikes, 3);
  EXPECT_EQ(s.retarget.timeouts, 1);
  EXPECT_LT(r.max_posture_jump, 0.1) << "a spike reached the posture target";
  std::printf("[ faults ] low level: %ld spiked joint values held, %ld invalid samples, %ld timeouts; largest posture "
              "target step %.4f rad\n",
              s.retarget.spikes, s.retarget.invalid_samples, s.retarget.timeouts, r.max_posture_jump);
}

// The control case of the spike: without the retargeter's spike rejection the 1 rad jump reaches the posture target.
TEST(Faults, WithoutSpikeRejectionTheSpikeReachesTheReferences) {
  MocapFaultSettings f;
  f.spikes = {2.5};
  MocapFaults faults(f);
  RetargetSimSettings settings = retargetConfig().settings;
  settings.retarget.safety.spike_threshold = 1e6;
  const LowLevelRun r =
      lowLevel(3.0, [&](double t, const mocap::HumanSample* s) { return faults.apply(t, s); }, settings, f.spikes);
  EXPECT_EQ(r.summary.retarget.spikes, 0);
  EXPECT_GT(r.max_posture_jump, 0.5);
}

TEST(Faults, LostReorderedAndDuplicatedDatagramsInTheLowLevelMode) {
  DatagramFaultSettings f;
  f.loss = 0.05;
  f.reorder = 0.05;
  f.duplicate = 0.05;
  f.seed = 3;
  DatagramChannel channel(f);
  long delivered = 0, sent = 0;
  const LowLevelRun r = lowLevel(
      8.0,
      [&](double, const mocap::HumanSample* s) {
        sent += s != nullptr ? 1 : 0;
        const mocap::HumanSample* out = channel.pass(s);
        delivered += out != nullptr ? 1 : 0;
        return out;
      },
      retargetConfig().settings);
  const RetargetSummary& s = r.summary;
  ASSERT_FALSE(s.fell) << s.fall_reason << " at " << s.fall_time;
  EXPECT_EQ(r.nonfinite, 0);
  const auto& st = channel.statistics();
  EXPECT_GT(channel.lost(), 0);
  EXPECT_GT(channel.reordered(), 0);
  EXPECT_GT(channel.duplicated(), 0);
  // The assembler saw them: duplicates, reordered or late datagrams, and samples lost or given up.
  EXPECT_GT(st.duplicates + st.late, 0u);
  EXPECT_GT(st.reordered + st.late, 0u);
  EXPECT_GT(st.lost_samples + st.incomplete_samples, 0u);
  EXPECT_LT(delivered, sent);
  EXPECT_GT(delivered, sent / 2);
  EXPECT_EQ(s.retarget.samples, delivered);  // every delivered sample was valid and used
  std::printf("[ faults ] datagrams: %ld samples sent, %ld delivered; %ld datagrams lost, %ld reordered, %ld "
              "duplicated; assembler: %llu duplicates, %llu reordered, %llu late, %llu lost samples, %llu incomplete\n",
              sent, delivered, channel.lost(), channel.reordered(), channel.duplicated(),
              static_cast<unsigned long long>(st.duplicates), static_cast<unsigned long long>(st.reordered),
              static_cast<unsigned long long>(st.late), static_cast<unsigned long long>(st.lost_samples),
              static_cast<unsigned long long>(st.incomplete_samples));
}

struct WalkRun {
  LoopStatistics stats;
  long nonfinite = 0;
  double stopped_at = -1.0;  // s, when the runtime was standing again after the input was lost
};

// Walking forward at 0.15 m/s from the operator's input (the runtime's walking mode); at `at` s either the input
// device is lost or `solver_failures` whole-body solves fail.
WalkRun walk(double duration, double at, bool lose_input, int solver_failures) {
  WalkSettings ws = walkConfig().settings;
  const control::RuntimeSettings rs = detail::runtimeSettingsOf(ws);
  LoopSettings ls;
  ls.sim = ws.sim;
  ls.fall = ws.fall;
  mismatch(ls.sim);
  ClosedLoop loop(*walkConfig().robot.model, rs, ls);
  control::OperatorInput input;
  input.velocity = Eigen::Vector3d(0.15, 0.0, 0.0);
  WalkRun r;
  bool injected = false;
  while (loop.time() < duration) {
    if (loop.time() >= at) {
      if (lose_input) {
        input.device_ok = false;
        input.velocity = Eigen::Vector3d(0.3, 0.0, 0.0);  // what a lost device may still report: to be ignored
      }
      if (!injected && solver_failures > 0) loop.runtime().controller().injectFailures(solver_failures);
      injected = true;
    }
    const bool ok = loop.tick(input, nullptr);
    const control::RuntimeOutput& out = loop.runtime().output();
    if (!out.q_ref.allFinite() || !out.qdot_ref.allFinite()) ++r.nonfinite;
    if (lose_input && injected && r.stopped_at < 0.0 && loop.runtime().mode() == control::Mode::kStanding) {
      r.stopped_at = loop.time();
    }
    if (!ok) break;
  }
  r.stats = loop.statistics();
  return r;
}

TEST(Faults, AJoystickLostMidWalkStopsTheRobotSafely) {
  const WalkRun r = walk(9.0, 3.0, true, 0);
  ASSERT_FALSE(r.stats.fell) << r.stats.fall_reason << " at " << r.stats.fall_time;
  EXPECT_EQ(r.nonfinite, 0);
  EXPECT_EQ(r.stats.disturbances.nonfinite_commands, 0);
  EXPECT_GT(r.stats.disturbances.input_lost_ticks, 500);  // counted in the summary
  EXPECT_GT(r.stopped_at, 3.0);
  EXPECT_LT(r.stopped_at, 6.0) << "the walk stops within its stop rule";
}

TEST(Faults, InjectedSolverFailuresMidWalkAreHeldAndCounted) {
  const WalkRun r = walk(6.0, 3.0, false, 5);
  ASSERT_FALSE(r.stats.fell) << r.stats.fall_reason << " at " << r.stats.fall_time;
  EXPECT_EQ(r.nonfinite, 0);
  EXPECT_EQ(r.stats.controller_failures, 5);
  // The control case: a solver failing for 1 s mid-walk (the command held and halved each tick, the gait going on) is
  // a fall.
  const WalkRun control = walk(6.0, 3.0, false, 100);
  EXPECT_TRUE(control.stats.fell);
  EXPECT_EQ(control.nonfinite, 0);
}

}  // namespace
}  // namespace locoman::sim
