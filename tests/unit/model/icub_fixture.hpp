#pragma once
// The iCub model of problems/icub/robot.yaml, loaded once per test executable, plus DART-side helpers that
// serve as the independent reference for locoman's own kinematics.
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include <memory>
#include <random>

#include "locoman/io/robot_config.hpp"
#include "model/robot_model_impl.hpp"
#include "test_paths.hpp"

namespace locoman::testing {

inline const io::Robot& icub() {
  static const io::Robot robot = io::loadRobot(icubRobotYaml());
  return robot;
}

/// A random configuration within the joint limits, base pose random around the origin.
inline Eigen::VectorXd randomConfiguration(const model::RobotModel& m, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd q = m.zeroConfiguration();
  for (int k = 0; k < 3; ++k) q[k] = u(rng) - 0.5;
  Eigen::Quaterniond quat(Eigen::Vector4d(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5));
  quat.normalize();
  q.segment<4>(3) = quat.coeffs();
  const auto& lim = m.limits();
  for (int j = 0; j < m.nj(); ++j) q[7 + j] = lim.lower[j] + u(rng) * (lim.upper[j] - lim.lower[j]);
  return q;
}

inline Eigen::VectorXd randomVelocity(const model::RobotModel& m, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::VectorXd v(m.nv());
  for (int i = 0; i < m.nv(); ++i) v[i] = n(rng);
  return v;
}

/// Sets DART's own skeleton to (q, v) through DART's FreeJoint conventions: the reference for shortcuts.
/// Returns T with v_dart = T v.
inline Eigen::MatrixXd setDartState(const model::RobotModel& m, dart::dynamics::Skeleton& skel,
                                    const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
  const auto& dofs = m.impl().dart_dof_of_joint;
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.linear() = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix();
  base.translation() = q.head<3>();
  Eigen::VectorXd qd(m.nv());
  qd.head<6>() = dart::dynamics::FreeJoint::convertToPositions(base);
  Eigen::MatrixXd T = Eigen::MatrixXd::Zero(m.nv(), m.nv());
  T.block<3, 3>(0, 3) = base.linear().transpose();
  T.block<3, 3>(3, 0) = base.linear().transpose();
  for (int j = 0; j < m.nj(); ++j) {
    qd[dofs[j]] = q[7 + j];
    T(dofs[j], 6 + j) = 1.0;
  }
  skel.setPositions(qd);
  skel.setVelocities(T * v);
  return T;
}

}  // namespace locoman::testing
