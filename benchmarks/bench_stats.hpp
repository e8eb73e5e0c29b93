#pragma once
// Per-iteration latency statistics for Google Benchmark: each iteration is timed on its own, and the median,
// the 99th percentile and the maximum are reported as counters (microseconds).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <vector>

namespace locoman::bench {

class LatencyRecorder {
 public:
  explicit LatencyRecorder(size_t reserve = 1 << 20) { samples_.reserve(reserve); }
  void start() { t0_ = std::chrono::steady_clock::now(); }
  void stop() {
    const auto t1 = std::chrono::steady_clock::now();
    if (samples_.size() < samples_.capacity()) samples_.push_back(std::chrono::duration<double, std::micro>(t1 - t0_).count());
  }
  /// \brief Records a duration measured elsewhere (s).
  void record(double seconds) {
    if (samples_.size() < samples_.capacity()) samples_.push_back(seconds * 1e6);
  }
  void report(benchmark::State& state) {
    if (samples_.empty()) return;
    std::sort(samples_.begin(), samples_.end());
    auto at = [&](double p) { return samples_[std::min(samples_.size() - 1, static_cast<size_t>(p * samples_.size()))]; };
    state.counters["median_us"] = at(0.5);
    state.counters["p99_us"] = at(0.99);
    state.counters["max_us"] = samples_.back();
  }

 private:
  std::vector<double> samples_;
  std::chrono::steady_clock::time_point t0_;
};

}  // namespace locoman::bench
