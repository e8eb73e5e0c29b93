// The whole-body controller at iCub size (38 variables, walking tasks, single support): the QP solve alone
// (active set, warm), one controller step (task kinematics, QP assembly, solve, torque prediction), and one full
// control tick of the high-level mode (kinematics update, gait-generator tick, controller step) on a kinematic loop.
#include <benchmark/benchmark.h>

#include <chrono>
#include <memory>

#include "bench_stats.hpp"
#include "dart_yardstick.hpp"
#include "locoman/gait/gait_generator.hpp"
#include "locoman/io/gait_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/experiment/retarget_sim_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/retargeting.hpp"
#include "locoman/sim/walking.hpp"
#include "locoman/qp/solver.hpp"
#include "locoman/wbc/whole_body_controller.hpp"

namespace {

using namespace locoman;

// The shipped walking configuration: its robot and its controller tasks (problems/icub/walk.yaml).
const io::WalkConfig& walkConfig() {
  static const io::WalkConfig c = io::loadWalkConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/walk.yaml");
  return c;
}
const io::Robot& robot() { return walkConfig().robot; }

// A controller in single support on the left foot, its right foot and CoM moving along slow sinusoids.
struct Scenario {
  const model::RobotModel& m = *robot().model;
  wbc::WholeBodyController c{m, walkConfig().settings.wbc};
  model::KinematicsData kin = m.createData();
  Eigen::VectorXd q = robot().description.home->q, v = Eigen::VectorXd::Zero(m.nv());
  Eigen::Isometry3d L, R;
  Eigen::Vector3d com0;
  double t = 0.0;
  Scenario() {
    kin.update(m, q, v);
    L = kin.framePose(m, m.frameId("l_sole"));
    R = kin.framePose(m, m.frameId("r_sole"));
    com0 = kin.com();
    c.setContacts(true, L, false, R);
    c.setEnabled(c.taskIndex("left_foot"), false);
    c.setPostureTarget(c.taskIndex("posture"), q.tail(m.nj()));
    for (const char* name : {"waist", "torso", "head"}) {
      const int i = c.taskIndex(name);
      c.setPoseTarget(i, kin.framePose(m, m.frameId(c.task(i).frame)), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    }
  }
  void setTargets() noexcept {
    t += 0.01;
    Eigen::Isometry3d swing = R;
    swing.translation() += Eigen::Vector3d(0.05 * std::sin(t), 0.0, 0.02 * (1.0 - std::cos(2.0 * t)));
    c.setPoseTarget(c.taskIndex("right_foot"), swing, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    c.setComTarget(c.taskIndex("com"), com0 + Eigen::Vector3d(0.01 * std::sin(t), 0.05, 0.0), Eigen::Vector3d::Zero());
  }
  const wbc::Command& step() noexcept {
    const wbc::Command& cmd = c.step(q, v);
    q = cmd.q_next;
    return cmd;
  }
};

void BM_WbcQpSolveWarm(benchmark::State& state) {
  Scenario s;
  for (int k = 0; k < 50; ++k) {
    s.setTargets();
    (void)s.step();
  }
  auto solver = qp::makeSolver("active_set");
  if (solver->setup(s.c.levelProblem(0), qp::Settings{}) != qp::Status::kSolved) state.SkipWithError("setup");
  bench::LatencyRecorder rec;
  bench::DartYardstick dart;
  int failures = 0;
  for (auto _ : state) {
    state.PauseTiming();
    s.setTargets();
    (void)s.step();  // the controller moves on; its QP has new values
    dart.maybeSample(5);
    state.ResumeTiming();
    rec.start();
    const qp::Status st = solver->solve(s.c.levelProblem(0));
    rec.stop();
    if (st != qp::Status::kSolved) ++failures;
  }
  rec.report(state);
  dart.report(state, rec.median());
  state.counters["failures"] = failures;
}
BENCHMARK(BM_WbcQpSolveWarm)->Iterations(5000);

void BM_WbcStep(benchmark::State& state) {
  Scenario s;
  bench::LatencyRecorder rec;
  bench::DartYardstick dart;
  int held = 0;
  for (auto _ : state) {
    s.setTargets();
    rec.start();
    const auto& cmd = s.step();
    rec.stop();
    if (cmd.held) ++held;
    dart.maybeSample(5);
  }
  rec.report(state);
  dart.report(state, rec.median());
  state.counters["held"] = held;
}
BENCHMARK(BM_WbcStep)->Iterations(5000);

// One full control tick of the high-level mode in the closed loop (locoman sim walk, problems/icub/walk.yaml,
// walking forward at 0.15 m/s): kinematics update of the simulated state, reference and task targets, whole-body
// step, gait-generator tick. The physics steps between ticks are run but not timed.
void BM_ClosedLoopControlTick(benchmark::State& state) {
  const io::WalkConfig& config = walkConfig();
  sim::WalkingSimulation walk(*config.robot.model, config.settings,
                              gait::CommandSchedule({{0.0, 0.15, 0.0, 0.0}}));
  for (int k = 0; k < 150; ++k) (void)walk.tick();  // past the initial double support
  bench::LatencyRecorder rec, physics;
  bench::DartYardstick dart;
  int fallen = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    if (!walk.tick()) {
      ++fallen;
      break;
    }
    const double tick = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rec.record(walk.sample().controller_time);
    physics.record(tick - walk.sample().controller_time);
    dart.maybeSample(2);
  }
  rec.report(state);
  // DART's own share of the same ticks (its 10 physics steps per tick), the second same-run reference.
  state.counters["physics_median_us"] = physics.median();
  if (physics.median() > 0.0) state.counters["control_to_physics"] = rec.median() / physics.median();
  dart.report(state, rec.median());
  state.counters["fallen"] = fallen;
}
BENCHMARK(BM_ClosedLoopControlTick)->Iterations(1500)->Unit(benchmark::kMillisecond);

// One full control tick of the low-level mode in the closed loop (locoman sim retarget, problems/icub/retarget.yaml,
// the N-shift recording: weight shifts with upper-body motion): the newest mocap sample, retargeting, support rule,
// CoM stabiliser, whole-body step and servo references. The physics steps between ticks are run but not timed.
void BM_LowLevelControlTick(benchmark::State& state) {
  const io::RetargetSimConfig config =
      io::loadRetargetSimConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/retarget.yaml");
  const auto samples =
      mocap::readRecording(std::string(LOCOMAN_SOURCE_DIR) + "/data/xsens_recordings/N-shift", 0).samples;
  sim::RetargetingSimulation loop(*config.robot.model, config.settings);
  sim::SamplePlayer player(samples, config.settings.settle_time);
  bench::LatencyRecorder rec, physics;
  bench::DartYardstick dart;
  int fallen = 0;
  for (auto _ : state) {
    if (player.finished()) {
      state.SkipWithError("recording ended");
      break;
    }
    const mocap::HumanSample* sample = player.next(loop.time());
    const auto t0 = std::chrono::steady_clock::now();
    const bool ok = loop.control(sample);
    const auto t1 = std::chrono::steady_clock::now();
    rec.record(std::chrono::duration<double>(t1 - t0).count());
    if (!ok || !loop.advance()) {
      ++fallen;
      break;
    }
    physics.record(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count());
    dart.maybeSample(2);
  }
  rec.report(state);
  state.counters["physics_median_us"] = physics.median();
  if (physics.median() > 0.0) state.counters["control_to_physics"] = rec.median() / physics.median();
  dart.report(state, rec.median());
  state.counters["fallen"] = fallen;
}
BENCHMARK(BM_LowLevelControlTick)->Iterations(900)->Unit(benchmark::kMillisecond);

// Kinematics update + gait tick + controller step on a kinematic loop (no physics): the feet stay in double
// support while the gait walks on, so the controller also works against its limits and torque rows.
void BM_ControlTickKinematicLoop(benchmark::State& state) {
  Scenario s;
  const auto config = io::loadGaitConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/ismpc.yaml");
  gait::GaitGenerator gen;
  gen.configure(config.settings, config.left_foot, config.right_foot, 1 << 16);
  const gait::CommandSchedule cmd({{0.0, 0.15, 0.0, 0.0}});
  for (int k = 0; k < 300; ++k) (void)gen.step(cmd);
  s.c.setContacts(true, s.L, true, s.R);
  bench::LatencyRecorder rec;
  bench::DartYardstick dart;
  for (auto _ : state) {
    dart.maybeSample(5);
    rec.start();
    s.kin.update(s.m, s.q, s.v);
    const auto& g = gen.step(cmd);
    s.c.setComTarget(s.c.taskIndex("com"), Eigen::Vector3d(g.com.x(), g.com.y(), s.com0.z()),
                     Eigen::Vector3d(g.com_velocity.x(), g.com_velocity.y(), 0.0));
    const auto& out = s.step();
    rec.stop();
    benchmark::DoNotOptimize(out.v.data());
  }
  rec.report(state);
  dart.report(state, rec.median());
}
BENCHMARK(BM_ControlTickKinematicLoop)->Iterations(5000);

}  // namespace

BENCHMARK_MAIN();
