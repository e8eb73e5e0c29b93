#include "dart_yardstick.hpp"

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <algorithm>
#include <chrono>
#include <random>
#include <string>

#include "locoman/io/robot_config.hpp"
#include "model/robot_model_impl.hpp"

namespace locoman::bench {

struct DartYardstick::Impl {
  io::Robot robot = io::loadRobot(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/robot.yaml");
  dart::dynamics::SkeletonPtr skel = robot.model->impl().skeleton->cloneSkeleton();
  std::vector<dart::dynamics::BodyNode*> bodies;
  Eigen::VectorXd q, v;
  Eigen::MatrixXd J, Jc;
  std::mt19937 rng{1};
  std::uniform_real_distribution<double> u{-1e-3, 1e-3};
  std::vector<double> samples;
  int calls = 0;
  Impl() {
    for (const char* f : {"l_sole", "r_sole", "l_hand_dh_frame", "r_hand_dh_frame", "head"}) {
      bodies.push_back(skel->getBodyNode(f));
    }
    q = skel->getPositions();
    v = Eigen::VectorXd::Constant(skel->getNumDofs(), 0.05);
    samples.reserve(1 << 16);
  }
};

DartYardstick::DartYardstick() : impl_(std::make_unique<Impl>()) {}
DartYardstick::~DartYardstick() = default;

void DartYardstick::sample() {
  Impl& d = *impl_;
  for (int i = 6; i < d.q.size(); ++i) d.q[i] += d.u(d.rng);
  const auto t0 = std::chrono::steady_clock::now();
  d.skel->setPositions(d.q);
  d.skel->setVelocities(d.v);
  benchmark::DoNotOptimize(d.skel->getCOM());
  benchmark::DoNotOptimize(d.skel->getCOMLinearVelocity());
  d.Jc = d.skel->getCOMLinearJacobian();
  for (auto* b : d.bodies) d.J = d.skel->getWorldJacobian(b);
  const auto t1 = std::chrono::steady_clock::now();
  benchmark::DoNotOptimize(d.J.data());
  if (d.samples.size() < d.samples.capacity()) {
    d.samples.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
}

bool DartYardstick::maybeSample(int every) {
  if (impl_->calls++ % every != 0) return false;
  sample();
  return true;
}

double DartYardstick::medianMicroseconds() const {
  std::vector<double> s = impl_->samples;
  if (s.empty()) return 0.0;
  std::nth_element(s.begin(), s.begin() + static_cast<long>(s.size() / 2), s.end());
  return s[s.size() / 2];
}

void DartYardstick::report(benchmark::State& state, double row_median_us) const {
  const double ref = medianMicroseconds();
  state.counters["dart_ref_us"] = ref;
  if (ref > 0.0) state.counters["ratio_to_dart"] = row_median_us / ref;
}

}  // namespace locoman::bench
