// Solve times of the online QPs (IS-MPC at C = 100 and 200, a 38-variable whole-body QP) with locoman's solvers,
// each iteration a new tick: the data change slightly (LIP state drifting, task error changing) and active_set is
// warm-started from the previous tick. The reference measured in the same run: ipm, cold, on the same tick's QP
// every `stride` ticks (counters ipm_median_us, ipm_p99_us; ratio_to_ipm = active_set median / ipm median), so that
// a row gives its ratio to a second solver timed on this host at the same time.
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_stats.hpp"
#include "locoman/qp/solver.hpp"
#include "qp_problems.hpp"

namespace {

using locoman::bench::LatencyRecorder;
namespace qp = locoman::qp;

void reportWithReference(benchmark::State& state, LatencyRecorder& rec, LatencyRecorder& ref, int failures,
                         int ref_failures) {
  const double median = rec.median(), ref_median = ref.median();
  rec.report(state);
  ref.report(state, "ipm_");
  state.counters["ratio_to_ipm"] = ref_median > 0.0 ? median / ref_median : 0.0;
  state.counters["failures"] = failures;
  state.counters["ipm_failures"] = ref_failures;
}

void BM_IsmpcQp(benchmark::State& state) {
  const int C = static_cast<int>(state.range(0));
  const int stride = static_cast<int>(state.range(1));
  auto mpc = locoman::bench::makeIsmpcQp(C);
  auto solver = qp::makeSolver("active_set");
  auto reference = qp::makeSolver("ipm");
  qp::Settings s;
  s.warm_start = true;
  s.max_iterations = 2000;  // the first (cold) active-set solve of C = 200 needs about 400 working-set changes
  if (solver->setup(mpc.problem.problem(), s) != qp::Status::kSolved ||
      reference->setup(mpc.problem.problem(), qp::Settings{}) != qp::Status::kSolved) {
    state.SkipWithError("setup failed");
    return;
  }
  LatencyRecorder rec, ref;
  int tick = 0, failures = 0, ref_failures = 0;
  for (auto _ : state) {
    const double t = 0.01 * (tick % 500);
    // A smooth drift of the LIP state around the nominal walking state (a 5 s period), as between MPC ticks.
    const double com[2] = {0.01 * std::sin(t), 0.005 * std::sin(2.0 * t)};
    const double vel[2] = {0.05 + 0.01 * std::cos(t), -0.25 + 0.01 * std::cos(2.0 * t)};
    const double zmp0[2] = {0.0, 0.0};
    mpc.setState(com, vel, zmp0);
    rec.start();
    const qp::Status st = solver->solve(mpc.problem.problem());
    rec.stop();
    if (st != qp::Status::kSolved) ++failures;
    if (tick % stride == 0) {
      ref.start();
      const qp::Status rst = reference->solve(mpc.problem.problem());
      ref.stop();
      if (rst != qp::Status::kSolved) ++ref_failures;
    }
    ++tick;
  }
  reportWithReference(state, rec, ref, failures, ref_failures);
  state.counters["n"] = mpc.problem.problem().n;
  state.counters["m"] = mpc.problem.problem().m;
  state.SetLabel("active_set warm; reference ipm cold");
}
// {C, stride}: the reference every 20th (C = 100) or 50th (C = 200) tick keeps about 100 reference solves in the
// minimum time.
BENCHMARK(BM_IsmpcQp)->Args({100, 20})->Args({200, 50})->MinTime(3.0);

void BM_WbcQp(benchmark::State& state) {
  auto w = locoman::bench::makeWbcQp(3);
  auto solver = qp::makeSolver("active_set");
  auto reference = qp::makeSolver("ipm");
  qp::Settings s;
  s.warm_start = true;
  if (solver->setup(w.problem, s) != qp::Status::kSolved ||
      reference->setup(w.problem, qp::Settings{}) != qp::Status::kSolved) {
    state.SkipWithError("setup failed");
    return;
  }
  const Eigen::VectorXd q0 = w.problem.q;
  LatencyRecorder rec, ref;
  int tick = 0, failures = 0, ref_failures = 0;
  for (auto _ : state) {
    const double t = 0.01 * (tick % 1000);
    for (int i = 0; i < w.problem.n; ++i) w.problem.q[i] = q0[i] * (1.0 + 0.01 * std::sin(t + i));
    rec.start();
    const qp::Status st = solver->solve(w.problem);
    rec.stop();
    if (st != qp::Status::kSolved) ++failures;
    if (tick % 50 == 0) {
      ref.start();
      const qp::Status rst = reference->solve(w.problem);
      ref.stop();
      if (rst != qp::Status::kSolved) ++ref_failures;
    }
    ++tick;
  }
  reportWithReference(state, rec, ref, failures, ref_failures);
  state.SetLabel("active_set warm; reference ipm cold");
}
BENCHMARK(BM_WbcQp)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
