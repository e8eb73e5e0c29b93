// Pushes on the base in closed loop in DART, on a plant whose link masses, inertias and CoMs are spread by +-10 %: the largest impulse survived in four directions while standing (the
// runtime's standing mode), walking (0.15 m/s forward, `sim walk`) and in the low-level mode (a real recording through
// `sim retarget`'s loop), found by bisection. The control case of each: the bracket's upper end is a push of the same
// duration that the robot does not survive (checked, not assumed). The numbers are in the README (docs/plant.md).
//
// Every push lasts 0.1 s (a shove, not a blow: DART's 1 ms contact solver resolves it) on the base's centre of mass;
// the run goes on 2.5 s after it, long enough for a push that tips the robot to end in a fall (base below 0.35 m,
// tilted over 45 degrees, or a link other than the feet on the ground).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "locoman/experiment/retarget_sim_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/loop.hpp"
#include "locoman/sim/retargeting.hpp"
#include "locoman/sim/walking.hpp"
#include "sim/closed_loop.hpp"
#include "retarget_sim_support.hpp"
#include "test_paths.hpp"

namespace locoman::sim {
namespace {

constexpr double kPushDuration = 0.1;  // s
constexpr double kAfter = 2.5;         // s simulated after the push

// The robustness tests' plant (issue 16): every link's mass, inertia and CoM spread by +-10 % from the controller's
// model (seeded).
void mismatch(SimulatorSettings& s) {
  s.mismatch.link_mass_spread = 0.1;
  s.mismatch.link_com_spread = 0.1;
  s.mismatch.seed = 1;
}

using testing_support::nShift;
using testing_support::walkConfig;

const io::RetargetSimConfig& retargetConfig() { return testing_support::config(); }

Push pushOf(double start, const Eigen::Vector2d& direction, double impulse) {
  Push p;
  p.start = start;
  p.duration = kPushDuration;
  p.force << direction * (impulse / kPushDuration), 0.0;
  return p;
}

struct Outcome {
  bool fell = false;
  Disturbances disturbances;
  std::string reason;
  int reinitialisations = -1;  // walking: the gait LIP's re-initialisations from the estimated CoM (-1: not walking)
};

// The runtime's standing mode: pushed at 1 s.
Outcome standing(const Eigen::Vector2d& direction, double impulse) {
  constexpr double kAt = 1.0;
  WalkSettings ws = walkConfig().settings;
  control::RuntimeSettings rs = detail::runtimeSettingsOf(ws);
  rs.start = control::Mode::kStanding;
  LoopSettings ls;
  ls.sim = ws.sim;
  ls.fall = ws.fall;
  ls.estimation = ws.estimation;  // walk.yaml's: the controllers read the estimate
  mismatch(ls.sim);
  if (impulse > 0.0) ls.sim.pushes.push_back(pushOf(kAt, direction, impulse));
  ClosedLoop loop(*walkConfig().robot.model, rs, ls);
  const control::OperatorInput input;
  while (loop.time() < kAt + kAfter && loop.tick(input, nullptr)) {
  }
  const LoopStatistics st = loop.statistics();
  return {st.fell, st.disturbances, st.fall_reason};
}

// Walking forward at 0.15 m/s (`sim walk`): pushed at 3 s, in the third step.
Outcome walking(const Eigen::Vector2d& direction, double impulse) {
  constexpr double kAt = 3.0;
  WalkSettings ws = walkConfig().settings;
  mismatch(ws.sim);
  if (impulse > 0.0) ws.sim.pushes.push_back(pushOf(kAt, direction, impulse));
  WalkingSimulation walk(*walkConfig().robot.model, ws, gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}}));
  walk.run(kAt + kAfter);
  const WalkSummary s = walk.summary();
  return {s.fell, s.disturbances, s.fall_reason, walk.gait().reinitialisations()};
}

// The low-level mode on the authors' N-shift recording (the operator shifts the weight between the feet): pushed at
// 3 s, 2.5 s into the recording.
Outcome lowLevel(const Eigen::Vector2d& direction, double impulse) {
  constexpr double kAt = 3.0;
  const std::vector<mocap::HumanSample>& samples = nShift();
  RetargetSimSettings rs = retargetConfig().settings;
  mismatch(rs.sim);
  if (impulse > 0.0) rs.sim.pushes.push_back(pushOf(kAt, direction, impulse));
  RetargetingSimulation loop(*retargetConfig().robot.model, rs);
  SamplePlayer player(samples, rs.settle_time);
  while (loop.time() < kAt + kAfter && loop.tick(player.next(loop.time()))) {
  }
  const RetargetSummary s = loop.summary();
  return {s.fell, s.disturbances, s.fall_reason};
}

using Scenario = std::function<Outcome(const Eigen::Vector2d&, double)>;

struct Bracket {
  double survived = 0.0, fell = 0.0;  // N s
};

// Bisection on the impulse between a survived lower end and a fallen upper end; both ends are runs, so the upper end is
// the control case: the same push, larger, is not survived.
Bracket bisect(const Scenario& run, const Eigen::Vector2d& direction, double hi, int steps, const char* name) {
  Bracket b{0.0, hi};
  const Outcome top = run(direction, hi);
  EXPECT_TRUE(top.fell) << name << ": the bracket's upper end " << hi << " N s must be a fall (the control case)";
  EXPECT_EQ(top.disturbances.pushes, 1);
  EXPECT_NEAR(top.disturbances.push_impulse, hi, 1e-6 * hi + 1e-9);
  int reinit_survived = -1;
  for (int k = 0; k < steps; ++k) {
    const double mid = 0.5 * (b.survived + b.fell);
    const Outcome o = run(direction, mid);
    EXPECT_EQ(o.disturbances.pushes, 1);
    (o.fell ? b.fell : b.survived) = mid;
    if (!o.fell) reinit_survived = o.reinitialisations;
  }
  if (top.reinitialisations >= 0) {
    std::printf("[ push ] %-9s gait LIP re-initialised %d times in the largest survived push's run, %d in the top's\n",
                name, reinit_survived, top.reinitialisations);
  }
  std::printf("[ push ] %-9s %-8s survived %5.2f N s, fell at %5.2f N s\n", name,
              direction.x() > 0.5    ? "forward"
              : direction.x() < -0.5 ? "backward"
              : direction.y() > 0.5  ? "left"
                                     : "right",
              b.survived, b.fell);
  return b;
}

const Eigen::Vector2d kDirections[4] = {{1.0, 0.0}, {-1.0, 0.0}, {0.0, 1.0}, {0.0, -1.0}};

// Each scenario: the unpushed run stands (no push counted), four bisections of 4 steps from a bracket whose top falls;
// the survived impulse must be at least `floor` N s in every direction (iCub, 33 kg: 1 N s is 3 cm/s of its CoM).
void expectRobust(const Scenario& run, double hi, double floor, const char* name) {
  const Outcome none = run(Eigen::Vector2d::UnitX(), 0.0);
  ASSERT_FALSE(none.fell) << name << " without a push: " << none.reason;
  EXPECT_EQ(none.disturbances.pushes, 0);
  for (const Eigen::Vector2d& d : kDirections) {
    const Bracket b = bisect(run, d, hi, 4, name);
    EXPECT_GE(b.survived, floor) << name;
    EXPECT_LE(b.fell - b.survived, hi / 16.0 + 1e-9);
  }
}

TEST(PushRecovery, Standing) { expectRobust(standing, 32.0, 2.0, "standing"); }
TEST(PushRecovery, Walking) { expectRobust(walking, 32.0, 1.0, "walking"); }
TEST(PushRecovery, LowLevel) { expectRobust(lowLevel, 32.0, 2.0, "low-level"); }

}  // namespace
}  // namespace locoman::sim
