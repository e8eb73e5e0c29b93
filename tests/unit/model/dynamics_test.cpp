// Dynamics in locoman's velocity convention: DART's forward dynamics (articulated-body algorithm) against the
// mass matrix and bias forces (composite-rigid-body / recursive Newton-Euler), the kinetic energy DART computes
// from body velocities, and gravity forces against locoman's own CoM Jacobian.
#include <gtest/gtest.h>

#include "icub_fixture.hpp"
#include "locoman/model/robot_dynamics.hpp"

namespace locoman::model {
namespace {

using testing::icub;

TEST(Dynamics, ForwardDynamicsGivesBackTheTorque) {
  const auto& m = *icub().model;
  RobotDynamics dyn(m);
  std::mt19937 rng(13);
  Eigen::VectorXd vdot(m.nv());
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    const Eigen::VectorXd v = testing::randomVelocity(m, rng);
    const Eigen::VectorXd tau = 10.0 * testing::randomVelocity(m, rng);
    dyn.setState(q, v);
    dyn.forwardDynamics(tau, vdot);
    const Eigen::VectorXd back = dyn.massMatrix() * vdot + dyn.biasForces();
    EXPECT_LT((back - tau).norm(), 1e-8 * (1.0 + tau.norm())) << "trial " << trial;
  }
}

TEST(Dynamics, MassMatrixIsSymmetricPositiveDefiniteAndGivesTheKineticEnergy) {
  const auto& m = *icub().model;
  RobotDynamics dyn(m);
  std::mt19937 rng(17);
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    const Eigen::VectorXd v = testing::randomVelocity(m, rng);
    dyn.setState(q, v);
    const Eigen::MatrixXd M = dyn.massMatrix();
    EXPECT_LT((M - M.transpose()).norm(), 1e-12 * M.norm());
    EXPECT_EQ(Eigen::LLT<Eigen::MatrixXd>(M).info(), Eigen::Success);
    EXPECT_NEAR(0.5 * v.dot(M * v), dyn.kineticEnergy(), 1e-9 * (1.0 + dyn.kineticEnergy()));
    // Total mass appears in the base translational block.
    EXPECT_LT((M.block<3, 3>(0, 0) - m.totalMass() * Eigen::Matrix3d::Identity()).norm(), 1e-6);
  }
}

TEST(Dynamics, GravityForcesAreTheGradientOfThePotential) {
  const auto& m = *icub().model;
  RobotDynamics dyn(m);
  auto data = m.createData();
  std::mt19937 rng(19);
  Eigen::MatrixXd Jc(3, m.nv());
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m.nv());
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    dyn.setState(q, zero);
    data.update(m, q, zero);
    data.comJacobian(m, Jc);
    // V = -m g . c  =>  dV/dq = -J_com^T m g  (locoman's own CoM Jacobian, independent of DART's dynamics)
    const Eigen::VectorXd g_ref = -Jc.transpose() * (m.totalMass() * dyn.gravity());
    // DART also weighs the 174 frame links (1e-9 kg each): up to 174e-9 kg * 9.81 m/s^2 = 1.7e-6 N of difference.
    EXPECT_LT((dyn.gravityForces() - g_ref).norm(), 5e-6);
    EXPECT_LT((dyn.biasForces() - dyn.gravityForces()).norm(), 1e-9);  // v = 0
  }
}

}  // namespace
}  // namespace locoman::model
