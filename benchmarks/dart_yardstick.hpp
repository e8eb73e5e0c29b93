#pragma once
// The same-run reference of every timing row: DART 6.12's own kinematics of iCub on the same URDF (set q and v;
// CoM, its velocity and Jacobian; the world Jacobians of both soles, both hands and the head), the computation
// locoman's own kinematics replaces (model_kinematics_bench). A benchmark samples it between its own iterations,
// so the host's speed at that moment affects both, and reports
//   dart_ref_us    the median of the reference samples (us; about 140 us on the developers' host),
//   ratio_to_dart  the row's median over it.
// A user whose dart_ref_us is 4x the README's has a 4x slower host; a ratio_to_dart far from the README's means
// their build, not their host, is slow.
#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

namespace locoman::bench {

class DartYardstick {
 public:
  DartYardstick();
  ~DartYardstick();
  DartYardstick(const DartYardstick&) = delete;
  DartYardstick& operator=(const DartYardstick&) = delete;
  /// \brief One timed reference computation.
  void sample();
  /// \brief Samples every `every`-th call (returns whether it sampled).
  bool maybeSample(int every = 10);
  [[nodiscard]] double medianMicroseconds() const;
  /// \brief Sets the counters dart_ref_us and ratio_to_dart (row_median_us / dart_ref_us).
  void report(benchmark::State& state, double row_median_us) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace locoman::bench
