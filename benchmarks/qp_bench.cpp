// Solve times of the online QPs (IS-MPC at C = 100 and 200, a 38-variable whole-body QP) with locoman's solvers,
// each iteration a new tick: the data change slightly (LIP state drifting, task error changing) and the solver is
// warm-started where it can be (active_set); ipm always starts cold.
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_stats.hpp"
#include "locoman/qp/solver.hpp"
#include "qp_problems.hpp"

namespace {

using locoman::bench::LatencyRecorder;
namespace qp = locoman::qp;

const char* kSolvers[] = {"ipm", "active_set"};

void BM_IsmpcQp(benchmark::State& state) {
  const int C = static_cast<int>(state.range(0));
  const char* name = kSolvers[state.range(1)];
  auto mpc = locoman::bench::makeIsmpcQp(C);
  auto solver = qp::makeSolver(name);
  qp::Settings s;
  s.warm_start = true;
  s.max_iterations = 2000;  // the first (cold) active-set solve of C = 200 needs about 400 working-set changes
  if (solver->setup(mpc.problem.problem(), s) != qp::Status::kSolved) {
    state.SkipWithError("setup failed");
    return;
  }
  LatencyRecorder rec;
  int tick = 0, failures = 0;
  for (auto _ : state) {
    const double t = 0.01 * (tick++ % 500);
    // A smooth drift of the LIP state around the nominal walking state (a 5 s period), as between MPC ticks.
    const double com[2] = {0.01 * std::sin(t), 0.005 * std::sin(2.0 * t)};
    const double vel[2] = {0.05 + 0.01 * std::cos(t), -0.25 + 0.01 * std::cos(2.0 * t)};
    const double zmp0[2] = {0.0, 0.0};
    mpc.setState(com, vel, zmp0);
    rec.start();
    const qp::Status st = solver->solve(mpc.problem.problem());
    rec.stop();
    if (st != qp::Status::kSolved) ++failures;
  }
  rec.report(state);
  state.counters["n"] = mpc.problem.problem().n;
  state.counters["m"] = mpc.problem.problem().m;
  state.counters["failures"] = failures;
  state.SetLabel(name);
}
BENCHMARK(BM_IsmpcQp)->ArgsProduct({{100, 200}, {0, 1}})->MinTime(1.0);

void BM_WbcQp(benchmark::State& state) {
  const char* name = kSolvers[state.range(0)];
  auto w = locoman::bench::makeWbcQp(3);
  auto solver = qp::makeSolver(name);
  qp::Settings s;
  s.warm_start = true;
  if (solver->setup(w.problem, s) != qp::Status::kSolved) {
    state.SkipWithError("setup failed");
    return;
  }
  const Eigen::VectorXd q0 = w.problem.q;
  LatencyRecorder rec;
  int tick = 0, failures = 0;
  for (auto _ : state) {
    const double t = 0.01 * (tick++ % 1000);
    for (int i = 0; i < w.problem.n; ++i) w.problem.q[i] = q0[i] * (1.0 + 0.01 * std::sin(t + i));
    rec.start();
    const qp::Status st = solver->solve(w.problem);
    rec.stop();
    if (st != qp::Status::kSolved) ++failures;
  }
  rec.report(state);
  state.counters["failures"] = failures;
  state.SetLabel(name);
}
BENCHMARK(BM_WbcQp)->Arg(0)->Arg(1)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
