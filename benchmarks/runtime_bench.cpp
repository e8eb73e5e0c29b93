// The multi-mode runtime's full control tick in each mode, in the paper's experiment in closed loop (locoman run
// problems/icub/pick_box.yaml: standing, walking to the box, the foot-spread playback, the low-level pick-up). Each
// tick's controller time (kinematics of the simulated state, the active mode, the blend, the whole-body step) is
// recorded under the mode it ran in; the physics steps between ticks run untimed. Same-run references: DART's own
// kinematics tick of iCub (ratio_to_dart) and DART's physics steps of the same ticks (control_to_physics).
#include <benchmark/benchmark.h>

#include <chrono>
#include <string>

#include "bench_stats.hpp"
#include "dart_yardstick.hpp"
#include "locoman/experiment/run.hpp"
#include "locoman/experiment/run_config.hpp"

namespace locoman {
namespace {

void BM_RuntimeTickPerMode(benchmark::State& state) {
  const io::RunConfig config = io::loadRunConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/pick_box.yaml");
  for (auto _ : state) {
    experiment::Run run(config);
    bench::LatencyRecorder per_mode[control::kNumModes], all, physics;
    bench::DartYardstick dart;
    auto last = std::chrono::steady_clock::now();
    run.run([&](const experiment::RunSample& s) {
      const auto now = std::chrono::steady_clock::now();
      const double tick = std::chrono::duration<double>(now - last).count();
      last = now;
      const double c = s.loop.walk.controller_time;
      per_mode[static_cast<int>(s.loop.mode)].record(c);
      all.record(c);
      physics.record(tick - c);
      dart.maybeSample(10);
    });
    for (int m = 0; m < control::kNumModes; ++m) {
      const std::string name = std::string(control::toString(static_cast<control::Mode>(m))) + "_";
      per_mode[m].report(state, name);
      if (dart.medianMicroseconds() > 0.0) {
        state.counters[name + "ratio_to_dart"] = per_mode[m].median() / dart.medianMicroseconds();
      }
    }
    all.report(state);
    state.counters["physics_median_us"] = physics.median();
    if (physics.median() > 0.0) state.counters["control_to_physics"] = all.median() / physics.median();
    dart.report(state, all.median());
    state.counters["fell"] = run.summary().loop.fell ? 1.0 : 0.0;
  }
}
BENCHMARK(BM_RuntimeTickPerMode)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
}  // namespace locoman

BENCHMARK_MAIN();
