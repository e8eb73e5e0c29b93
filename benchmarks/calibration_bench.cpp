// The operator calibration of a 2-minute recording (goal: under 10 s with the bootstrap): a synthetic operator
// (1.75 m, the protocol: N-pose, T-pose, 120 s of the recordings' motion plus multi-sine excitation, N-pose; the
// issue's noise, outliers, drift and dropouts; 100 Hz, 12,800 samples, ~1,270 frames), `calibrate()` with the
// shipped configuration (Stage H, Stage R, both covariances, 200 block-bootstrap resamples on 2 threads). Same-run
// references: the same calibration without the bootstrap, with the earlier robust scale (the measured noise left in
// it), and DART's kinematics tick (dart_yardstick.hpp: dart_ref_us,
// ratio_to_dart), sampled 200 times after each iteration.
#include <benchmark/benchmark.h>

#include <cstdio>

#include "bench_stats.hpp"
#include "calibration_fixture.hpp"
#include "dart_yardstick.hpp"

namespace {

using namespace locoman::calibration;
namespace fixture = locoman::calibration::testing;

const SyntheticRecording& twoMinutes() {
  static const SyntheticRecording* rec = [] {
    SyntheticSubject subject;
    subject.left_forearm_extra = 0.02;
    return new SyntheticRecording(synthesize(fixture::sourceSkeleton(), subject, fixture::protocolMotion(1, 120.0),
                                             fixture::protocolCorruption(1), fixture::motionSources()));
  }();
  return *rec;
}

void run(benchmark::State& state, int resamples, bool scale_without_noise = true) {
  const auto& ic = fixture::icub();
  const CalibrationRobot robot = ic.calibration_robot();
  CalibrationSettings s = ic.config.settings;
  s.bootstrap_resamples = resamples;
  s.scale_without_noise = scale_without_noise;
  const auto& rec = twoMinutes();
  locoman::bench::LatencyRecorder lat(64);
  locoman::bench::DartYardstick dart;
  CalibrationResult last;
  for (auto _ : state) {
    lat.start();
    last = calibrate(rec.samples, robot, s);
    lat.stop();
    // (DoNotOptimize on a double lvalue corrupts it with this Google Benchmark: "+r" on a floating-point value.)
    benchmark::ClobberMemory();
    for (int i = 0; i < 200; ++i) dart.sample();
  }
  lat.report(state);
  dart.report(state, lat.median());
  for (const Chain c : kChains) {
    const ChainEstimate& e = last[c];
    std::fprintf(stderr, "  %-14s %.4f +- %.4f (bootstrap %.4f) %s\n", std::string(name(c)).c_str(), e.value, e.sigma,
                 e.sigma_bootstrap, e.identified ? "identified" : e.reason.c_str());
  }
  state.counters["frames"] = last.series.frames();
  state.counters["samples"] = static_cast<double>(rec.samples.size());
  state.counters["stage_h_s"] = last.seconds_stage_h;
  state.counters["solve_s"] = last.seconds_solve;
  state.counters["covariance_s"] = last.seconds_covariance;
  state.counters["bootstrap_s"] = last.seconds_bootstrap;
  state.counters["bootstrap_iterations"] = last.bootstrap_iterations;
  state.counters["identified"] = [&] {
    int n = 0;
    for (const auto& e : last.chains) n += e.identified ? 1 : 0;
    return n;
  }();
}

void BM_CalibrateTwoMinutesWithBootstrap(benchmark::State& state) { run(state, 200); }
void BM_CalibrateTwoMinutesNoBootstrap(benchmark::State& state) { run(state, 0); }
// The earlier robust scale (the measured noise left in it): a same-run reference for the scale's cost.
void BM_CalibrateTwoMinutesWithBootstrapNoisyScale(benchmark::State& state) { run(state, 200, false); }

BENCHMARK(BM_CalibrateTwoMinutesWithBootstrap)->Unit(benchmark::kMillisecond)->Iterations(5)->UseRealTime();
BENCHMARK(BM_CalibrateTwoMinutesNoBootstrap)->Unit(benchmark::kMillisecond)->Iterations(5)->UseRealTime();
BENCHMARK(BM_CalibrateTwoMinutesWithBootstrapNoisyScale)->Unit(benchmark::kMillisecond)->Iterations(3)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
