#pragma once
/// \file
/// \brief Rigid-body dynamics of a RobotModel, computed by DART, in locoman's velocity convention.
///
/// Equation of motion: `M(q) vdot + h(q, v) = tau`, where `v` and `vdot` follow RobotModel's convention (base
/// linear and angular velocity in the world frame) and `tau` is the generalised force dual to `v` (for the base:
/// the world-frame force at the base origin and the world-frame torque). `h` includes gravity and the terms that
/// come from expressing DART's body-frame base velocity in the world frame.

#include <Eigen/Core>
#include <memory>

#include "locoman/model/robot_model.hpp"

namespace locoman::model {

class RobotDynamics {
 public:
  /// \brief Clones the model's DART skeleton (the model is not modified).
  explicit RobotDynamics(const RobotModel& model);
  ~RobotDynamics();
  RobotDynamics(RobotDynamics&&) noexcept;
  RobotDynamics& operator=(RobotDynamics&&) noexcept;

  /// \brief Sets the state. q: nq, v: nv.
  void setState(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v);
  /// \brief Joint-space mass matrix M (nv x nv, kg, kg m, kg m^2).
  [[nodiscard]] const Eigen::MatrixXd& massMatrix();
  /// \brief h(q, v): Coriolis, centrifugal and gravity forces (nv).
  [[nodiscard]] const Eigen::VectorXd& biasForces();
  /// \brief g(q): gravity forces alone (nv); `g = -J_com^T m g_vec`.
  [[nodiscard]] const Eigen::VectorXd& gravityForces();
  /// \brief vdot for the generalised force tau (nv), with DART's articulated-body algorithm.
  void forwardDynamics(const Eigen::Ref<const Eigen::VectorXd>& tau, Eigen::Ref<Eigen::VectorXd> vdot);
  /// \brief Kinetic energy 1/2 v^T M v computed by DART from body velocities (J).
  [[nodiscard]] double kineticEnergy() const;
  /// \brief Gravity vector of the model, world frame (m/s^2).
  [[nodiscard]] Eigen::Vector3d gravity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace locoman::model
