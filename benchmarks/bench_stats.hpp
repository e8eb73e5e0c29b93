#pragma once
// Per-iteration latency statistics for Google Benchmark: each iteration is timed on its own, and
// the median, the 99th percentile and the maximum are reported as counters (microseconds), in
// wall-clock time (median_us, p99_us, max_us) and in the thread's CPU time (cpu_median_us,
// cpu_p99_us, cpu_max_us; CLOCK_THREAD_CPUTIME_ID, which leaves out the time the thread is
// preempted on a loaded machine).
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

namespace locoman::bench {

class LatencyRecorder {
 public:
  explicit LatencyRecorder(size_t reserve = 1 << 20) {
    samples_.reserve(reserve);
    cpu_samples_.reserve(reserve);
  }
  void start() {
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c0_);
    t0_ = std::chrono::steady_clock::now();
  }
  void stop() {
    const auto t1 = std::chrono::steady_clock::now();
    timespec c1{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &c1);
    if (samples_.size() < samples_.capacity()) {
      samples_.push_back(std::chrono::duration<double, std::micro>(t1 - t0_).count());
      cpu_samples_.push_back(1e6 * static_cast<double>(c1.tv_sec - c0_.tv_sec) +
                             1e-3 * static_cast<double>(c1.tv_nsec - c0_.tv_nsec));
    }
  }
  /// \brief Records a duration measured elsewhere (s).
  void record(double seconds) {
    if (samples_.size() < samples_.capacity()) samples_.push_back(seconds * 1e6);
  }
  /// \brief Median of the wall-clock samples so far (us; 0 without samples).
  [[nodiscard]] double median() const {
    if (samples_.empty()) return 0.0;
    std::vector<double> v = samples_;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    return v[v.size() / 2];
  }
  void report(benchmark::State& state) {
    if (samples_.empty()) return;
    put(state, samples_, "");
    if (!cpu_samples_.empty()) put(state, cpu_samples_, "cpu_");  // record() gives wall time only
  }

 private:
  static void put(benchmark::State& state, std::vector<double>& v, const std::string& prefix) {
    if (v.empty()) return;
    std::sort(v.begin(), v.end());
    auto at = [&](double p) {
      return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
    };
    state.counters[prefix + "median_us"] = at(0.5);
    state.counters[prefix + "p99_us"] = at(0.99);
    state.counters[prefix + "max_us"] = v.back();
  }
  std::vector<double> samples_, cpu_samples_;
  std::chrono::steady_clock::time_point t0_;
  timespec c0_{};
};

}  // namespace locoman::bench
