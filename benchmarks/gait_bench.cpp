// One gait-generator tick at iCub defaults (C = 100): footstep planning (timing rule, QP1, QP2), the IS-MPC QP
// (active set, warm-started) and the LIP integration, while walking.
#include <benchmark/benchmark.h>

#include "bench_stats.hpp"
#include "dart_yardstick.hpp"
#include "locoman/gait/gait_generator.hpp"

namespace {

void BM_GaitTick(benchmark::State& state) {
  locoman::gait::GaitSettings s;
  locoman::gait::GaitGenerator gen;
  gen.configure(s, Eigen::Vector3d(0.0, 0.07, 0.0), Eigen::Vector3d(0.0, -0.07, 0.0), 1 << 16);
  const locoman::gait::CommandSchedule cmd({{0.0, 0.15, 0.0, 0.05}});
  for (int k = 0; k < 500; ++k) (void)gen.step(cmd);  // start walking first
  locoman::bench::LatencyRecorder rec;
  locoman::bench::DartYardstick dart;
  int failures = 0;
  for (auto _ : state) {
    rec.start();
    const auto& out = gen.step(cmd);
    rec.stop();
    if (out.status != locoman::qp::Status::kSolved) ++failures;
    benchmark::DoNotOptimize(out.com.data());
    dart.maybeSample(10);
  }
  rec.report(state);
  dart.report(state, rec.median());
  state.counters["failures"] = failures;
}
BENCHMARK(BM_GaitTick)->Iterations(20000);

}  // namespace

BENCHMARK_MAIN();
