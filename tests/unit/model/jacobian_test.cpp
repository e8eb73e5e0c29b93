// Frame and CoM Jacobians against central finite differences on the configuration manifold.
#include <gtest/gtest.h>

#include <cmath>

#include "icub_fixture.hpp"

namespace locoman::model {
namespace {

using testing::icub;

// Central differences: truncation O(h^2), round-off O(eps/h); h = 1e-6 gives errors near 1e-9 for O(1) data.
constexpr double kStep = 1e-6;
constexpr double kTol = 1e-7;

Eigen::Vector3d rotationLog(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

TEST(Jacobians, FrameJacobiansMatchFiniteDifferences) {
  const auto& m = *icub().model;
  auto data = m.createData();
  std::mt19937 rng(3);
  Eigen::MatrixXd J(6, m.nv());
  Eigen::VectorXd qp(m.nq()), qm(m.nq()), dv = Eigen::VectorXd::Zero(m.nv());
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m.nv());
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    for (const char* name : {"l_sole", "r_sole", "l_hand_dh_frame", "r_hand_dh_frame", "head", "imu_frame"}) {
      const FrameId f = m.frameId(name);
      data.update(m, q, zero);
      data.frameJacobian(m, f, J);
      for (int i = 0; i < m.nv(); ++i) {
        dv.setZero();
        dv[i] = 1.0;
        m.integrate(q, dv, kStep, qp);
        m.integrate(q, dv, -kStep, qm);
        data.update(m, qp, zero);
        const Eigen::Isometry3d Tp = data.framePose(m, f);
        data.update(m, qm, zero);
        const Eigen::Isometry3d Tm = data.framePose(m, f);
        const Eigen::Vector3d lin = (Tp.translation() - Tm.translation()) / (2 * kStep);
        const Eigen::Vector3d ang = rotationLog(Tp.linear() * Tm.linear().transpose()) / (2 * kStep);
        ASSERT_LT((J.col(i).head<3>() - lin).norm(), kTol) << name << " column " << i;
        ASSERT_LT((J.col(i).tail<3>() - ang).norm(), kTol) << name << " column " << i;
      }
    }
  }
}

TEST(Jacobians, ComJacobianMatchesFiniteDifferencesAndVelocity) {
  const auto& m = *icub().model;
  auto data = m.createData();
  std::mt19937 rng(5);
  Eigen::MatrixXd Jc(3, m.nv());
  Eigen::VectorXd qp(m.nq()), qm(m.nq()), dv(m.nv());
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m.nv());
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    const Eigen::VectorXd v = testing::randomVelocity(m, rng);
    data.update(m, q, v);
    data.comJacobian(m, Jc);
    EXPECT_LT((Jc * v - data.comVelocity()).norm(), 1e-12);
    for (int i = 0; i < m.nv(); ++i) {
      dv.setZero();
      dv[i] = 1.0;
      m.integrate(q, dv, kStep, qp);
      m.integrate(q, dv, -kStep, qm);
      data.update(m, qp, zero);
      const Eigen::Vector3d cp = data.com();
      data.update(m, qm, zero);
      const Eigen::Vector3d cm = data.com();
      ASSERT_LT((Jc.col(i) - (cp - cm) / (2 * kStep)).norm(), kTol) << "column " << i;
    }
  }
}

TEST(Jacobians, IntegrateAndDifferenceAreInverse) {
  const auto& m = *icub().model;
  std::mt19937 rng(9);
  Eigen::VectorXd q1(m.nq()), v1(m.nv());
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    const Eigen::VectorXd v = 0.3 * testing::randomVelocity(m, rng);
    m.integrate(q, v, 1.0, q1);
    m.difference(q, q1, v1);
    EXPECT_LT((v - v1).norm(), 1e-10);
  }
}

}  // namespace
}  // namespace locoman::model
