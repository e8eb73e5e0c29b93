// Low-level mode, per mocap sample: retargeting (joint map, safety, Cartesian deltas, CoM offset) and the CoM
// stabiliser (support polygon of both feet, QP with `active_set`), on a synthetic operator moving sinusoidally.
#include <benchmark/benchmark.h>

#include <cmath>

#include "bench_stats.hpp"
#include "dart_yardstick.hpp"
#include "locoman/io/retarget_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/retarget/retargeter.hpp"
#include "locoman/stabilizer/com_stabilizer.hpp"

namespace {

using namespace locoman;

std::vector<mocap::HumanSample> syntheticStream(int n) {
  std::vector<mocap::HumanSample> v(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    auto& s = v[static_cast<size_t>(k)];
    const double t = 0.01 * k;
    s.t = t;
    s.has_joint_angles = true;
    for (int j = 0; j < mocap::kNumJoints; ++j) {
      s.joint_angles[static_cast<size_t>(j)] =
          Eigen::Vector3d(0.1 * std::sin(t + j), 0.1 * std::cos(0.7 * t + j), 0.3 * std::sin(0.5 * t + j));
    }
    s.has_segment_poses = true;
    for (int g = 0; g < mocap::kNumSegments; ++g) {
      s.segment_position[static_cast<size_t>(g)] = Eigen::Vector3d(0.05 * std::sin(t + g), 0.0, 0.05 * g);
      s.segment_orientation[static_cast<size_t>(g)].setIdentity();
    }
    s.segment_position[static_cast<size_t>(mocap::Segment::kLeftFoot)] = {0.0, 0.15, 0.1};
    s.segment_position[static_cast<size_t>(mocap::Segment::kRightFoot)] = {0.0, -0.15, 0.1};
    s.has_com = true;
    s.com = Eigen::Vector3d(0.02 * std::sin(t), 0.1 * std::sin(0.5 * t), 1.0);
  }
  return v;
}

struct Pipeline {
  io::Robot robot = io::loadRobot(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/robot.yaml");
  retarget::Retargeter retargeter;
  stabilizer::ComStabilizer stabilizer;
  std::vector<mocap::HumanSample> stream = syntheticStream(4000);
  explicit Pipeline(retarget::ChainOrigin origin) {
    auto config =
        io::loadRetargetConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/retargeting.yaml", *robot.model);
    config.settings.chain_origin = origin;
    retargeter.configure(config.settings, *robot.model, robot.description.frames, robot.description.home->q);
    stabilizer::StabilizerSettings s;
    s.dt = 0.01;
    stabilizer.configure(s);
  }
};

// Arg 0: the shipped chain_origin limb_root (the trunk part's forward kinematics per sample); 1: waist (none).
void BM_RetargetAndStabilise(benchmark::State& state) {
  Pipeline p(state.range(0) == 0 ? retarget::ChainOrigin::kLimbRoot : retarget::ChainOrigin::kWaist);
  auto out = p.retargeter.makeOutput();
  retarget::RetargetInput in;
  in.left_sole = {0.0, 0.07};
  in.right_sole = {0.0, -0.07};
  stabilizer::SupportPolygon polygon;
  stabilizer::StabilizerInput sin;
  stabilizer::StabilizerOutput sout;
  const stabilizer::FootRectangle foot;
  Eigen::Vector2d com(0.0, 0.0);
  Eigen::Vector2d com_velocity(0.0, 0.0);
  locoman::bench::LatencyRecorder rec;
  locoman::bench::DartYardstick dart;
  size_t k = 0;
  int fallbacks = 0;
  for (auto _ : state) {
    const auto& sample = p.stream[k % p.stream.size()];
    in.t = 0.01 * static_cast<double>(k);
    in.sample = &sample;
    ++k;
    rec.start();
    p.retargeter.step(in, out);
    (void)stabilizer::makeSupportPolygon(foot, {in.left_sole, 0.0}, {in.right_sole, 0.0}, true, true, polygon);
    sin.reference_com = out.com;
    sin.reference_com_velocity = out.com_velocity;
    sin.measured_com = com;
    sin.measured_com_velocity = com_velocity;
    p.stabilizer.step(sin, polygon, sout);
    rec.stop();
    com = sout.com;  // the robot follows the stabilised reference exactly
    com_velocity = sout.com_velocity;
    if (sout.status != stabilizer::StabilizerStatus::kSolved) ++fallbacks;
    benchmark::DoNotOptimize(sout.zmp.data());
    dart.maybeSample(10);
  }
  rec.report(state);
  dart.report(state, rec.median());
  state.counters["fallbacks"] = fallbacks;
}
BENCHMARK(BM_RetargetAndStabilise)->Arg(0)->Arg(1)->Iterations(20000);

void BM_StabiliserOnly(benchmark::State& state) {
  stabilizer::ComStabilizer st;
  st.configure(stabilizer::StabilizerSettings{});
  stabilizer::SupportPolygon polygon;
  (void)stabilizer::makeSupportPolygon(stabilizer::FootRectangle{}, {{0.02, 0.07}, 0.1}, {{0.0, -0.07}, -0.1},
                                       true, true, polygon);
  stabilizer::StabilizerInput in;
  stabilizer::StabilizerOutput out;
  locoman::bench::LatencyRecorder rec;
  locoman::bench::DartYardstick dart;
  int k = 0;
  for (auto _ : state) {
    in.reference_com_velocity = {0.05 * std::sin(0.01 * k), 0.3 * std::cos(0.013 * k)};  // saturates at times
    ++k;
    rec.start();
    st.step(in, polygon, out);
    rec.stop();
    in.measured_com = out.com;
    in.measured_com_velocity = out.com_velocity;
    benchmark::DoNotOptimize(out.zmp.data());
    dart.maybeSample(10);
  }
  rec.report(state);
  dart.report(state, rec.median());
}
BENCHMARK(BM_StabiliserOnly)->Iterations(20000);

}  // namespace

BENCHMARK_MAIN();
