// TrajectoryPlayer::step() (one control tick's reference from the resampled tables, with the planar alignment),
// against a plain linear interpolation of the knot rows of the same file to the same outputs in the same run
// (the reference: what a player without resampling would do per tick), and against reloading the file.
//
//   build/release/benchmarks/player_bench
#include "bench_stats.hpp"
#include "locoman/trajectory/player.hpp"

namespace {

using namespace locoman::trajectory;

std::string folder() { return std::string(LOCOMAN_SOURCE_DIR) + "/trajectories/icub/foot_spread_left"; }

void BM_PlayerStep(benchmark::State& state) {
  TrajectoryPlayer p;
  PlayerSettings s;
  s.dt = 0.01;
  p.load(folder(), s);
  RampIn r;
  r.q = p.trajectory().q.col(0);
  r.com = p.trajectory().com.col(0);
  r.world_T_left.translation() << 1.0, 2.07, 0.0105;
  r.world_T_right.translation() << 1.0, 1.93, 0.0105;
  r.duration = 0.5;
  locoman::bench::LatencyRecorder rec;
  (void)p.start(r);
  long n = 0;
  for (auto _ : state) {
    if (++n % 500 == 0) (void)p.start(r);  // 5 s: ramp-in and trajectory, over and over
    rec.start();
    const Reference& ref = p.step();
    rec.stop();
    benchmark::DoNotOptimize(ref.q.data());
  }
  rec.report(state);
}
BENCHMARK(BM_PlayerStep)->MinTime(1.0);

/// The same outputs by linear interpolation between the two knots around t, from the file's columns.
void BM_LinearKnotInterpolationReference(benchmark::State& state) {
  const Trajectory t = readTrajectoryCsv(folder() + "/trajectory.csv");
  Eigen::VectorXd q(t.nq()), v(t.nv()), f(t.forces.rows());
  Eigen::Vector3d c, cv;
  Eigen::Isometry3d soles[2];
  const double h = t.header.knot_interval;
  locoman::bench::LatencyRecorder rec;
  long n = 0;
  for (auto _ : state) {
    const double time = 0.01 * static_cast<double>(n++ % 400);
    rec.start();
    const int k = std::min(static_cast<int>(time / h), t.knots() - 2);
    const double a = time / h - k;
    q = (1.0 - a) * t.q.col(k) + a * t.q.col(k + 1);
    q.segment<4>(3).normalize();
    v = (1.0 - a) * t.v.col(k) + a * t.v.col(k + 1);
    c = (1.0 - a) * t.com.col(k) + a * t.com.col(k + 1);
    cv = (1.0 - a) * t.com_velocity.col(k) + a * t.com_velocity.col(k + 1);
    f = (1.0 - a) * t.forces.col(k) + a * t.forces.col(k + 1);
    for (int side = 0; side < 2; ++side) {
      const Eigen::MatrixXd& S = side == 0 ? t.left_sole : t.right_sole;
      soles[side].setIdentity();
      soles[side].translation() = (1.0 - a) * S.col(k).head<3>() + a * S.col(k + 1).head<3>();
      const Eigen::Quaterniond qa(S(6, k), S(3, k), S(4, k), S(5, k)), qb(S(6, k + 1), S(3, k + 1), S(4, k + 1), S(5, k + 1));
      soles[side].linear() = qa.slerp(a, qb).toRotationMatrix();
    }
    rec.stop();
    benchmark::DoNotOptimize(q.data());
    benchmark::DoNotOptimize(f.data());
    benchmark::DoNotOptimize(soles);
  }
  rec.report(state);
}
BENCHMARK(BM_LinearKnotInterpolationReference)->MinTime(1.0);

/// Loading: reading the file, fitting the splines and resampling at 100 Hz (setup, not per tick).
void BM_PlayerLoad(benchmark::State& state) {
  PlayerSettings s;
  s.dt = 0.01;
  for (auto _ : state) {
    TrajectoryPlayer p;
    p.load(folder(), s);
    benchmark::DoNotOptimize(p.numSamples());
  }
}
BENCHMARK(BM_PlayerLoad)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
