// One whole-body kinematics update per control tick: set q and v, then the CoM, its velocity and Jacobian, and
// the Jacobians of both soles, both hands and the head. locoman's flattened-tree kinematics against DART's full
// computation on the same URDF (213 bodies) as the reference.
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <random>

#include "bench_stats.hpp"
#include "dart_yardstick.hpp"
#include "locoman/io/robot_config.hpp"
#include "model/robot_model_impl.hpp"

namespace {

using locoman::bench::LatencyRecorder;

const locoman::io::Robot& robot() {
  static const auto r = locoman::io::loadRobot(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/robot.yaml");
  return r;
}

const char* kFrames[] = {"l_sole", "r_sole", "l_hand_dh_frame", "r_hand_dh_frame", "head"};

void BM_LocomanKinematicsTick(benchmark::State& state) {
  const auto& m = *robot().model;
  auto data = m.createData();
  Eigen::VectorXd q = robot().description.home->q;
  Eigen::VectorXd v = Eigen::VectorXd::Constant(m.nv(), 0.05);
  Eigen::MatrixXd J(6, m.nv()), Jc(3, m.nv());
  std::vector<locoman::model::FrameId> ids;
  for (const char* f : kFrames) ids.push_back(m.frameId(f));
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  LatencyRecorder rec;
  locoman::bench::DartYardstick dart;
  for (auto _ : state) {
    for (int j = 0; j < m.nj(); ++j) q[7 + j] += u(rng);
    rec.start();
    data.update(m, q, v);
    data.comJacobian(m, Jc);
    for (auto id : ids) data.frameJacobian(m, id, J);
    rec.stop();
    benchmark::DoNotOptimize(J.data());
    benchmark::DoNotOptimize(Jc.data());
    dart.maybeSample(50);
  }
  rec.report(state);
  dart.report(state, rec.median());
}
BENCHMARK(BM_LocomanKinematicsTick)->MinTime(1.0);

void BM_DartFullKinematicsTick(benchmark::State& state) {
  const auto& m = *robot().model;
  auto skel = m.impl().skeleton->cloneSkeleton();
  std::vector<dart::dynamics::BodyNode*> bodies;
  for (const char* f : kFrames) bodies.push_back(skel->getBodyNode(f));
  Eigen::VectorXd qd = skel->getPositions();
  Eigen::VectorXd vd = Eigen::VectorXd::Constant(m.nv(), 0.05);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  LatencyRecorder rec;
  Eigen::MatrixXd J(6, m.nv()), Jc(3, m.nv());
  for (auto _ : state) {
    for (int i = 6; i < qd.size(); ++i) qd[i] += u(rng);
    rec.start();
    skel->setPositions(qd);
    skel->setVelocities(vd);
    benchmark::DoNotOptimize(skel->getCOM());
    benchmark::DoNotOptimize(skel->getCOMLinearVelocity());
    Jc = skel->getCOMLinearJacobian();
    for (auto* b : bodies) J = skel->getWorldJacobian(b);
    rec.stop();
    benchmark::DoNotOptimize(J.data());
  }
  rec.report(state);
}
BENCHMARK(BM_DartFullKinematicsTick)->MinTime(1.0);

}  // namespace

BENCHMARK_MAIN();
