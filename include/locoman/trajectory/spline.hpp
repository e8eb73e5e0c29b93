#pragma once
/// \file
/// \brief The continuous trajectory a knot file stands for: clamped C2 cubic splines (zero velocity at both ends)
/// through the knot values. The player resamples them, the checker samples them at 1 kHz, the optimiser writes
/// the velocity columns from them. Evaluation is allocation-free and noexcept.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace locoman::trajectory {

/// \brief Vector-valued clamped cubic spline on the uniform knots t_k = t0 + k h (k = 0..K-1).
class CubicSpline {
 public:
  /// \brief values: dim x K, K >= 2, finite. The end slopes are zero. Throws std::invalid_argument.
  void fit(double t0, double h, const Eigen::MatrixXd& values);
  [[nodiscard]] int dim() const noexcept { return static_cast<int>(y_.rows()); }
  [[nodiscard]] int knots() const noexcept { return static_cast<int>(y_.cols()); }
  [[nodiscard]] double start() const noexcept { return t0_; }
  [[nodiscard]] double end() const noexcept { return t0_ + h_ * static_cast<double>(y_.cols() - 1); }
  /// \brief Value and (optionally) first and second derivatives at t (clamped into [start, end]). The outputs
  /// must have size dim().
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> value, Eigen::VectorXd* d1 = nullptr,
                Eigen::VectorXd* d2 = nullptr) const noexcept;

 private:
  double t0_ = 0.0, h_ = 1.0;
  Eigen::MatrixXd y_;  // dim x K
  Eigen::MatrixXd m_;  // second derivatives at the knots
};

/// \brief The left Jacobian of SO(3): d/dt exp(r) = [J_l(r) rdot]x exp(r).
[[nodiscard]] Eigen::Matrix3d leftJacobianSO3(const Eigen::Vector3d& r) noexcept;
/// \brief log(R) as a rotation vector (angle < pi).
[[nodiscard]] Eigen::Vector3d logSO3(const Eigen::Matrix3d& R) noexcept;
[[nodiscard]] Eigen::Matrix3d expSO3(const Eigen::Vector3d& r) noexcept;

/// \brief A pose channel (position + orientation): the position spline and the spline of the rotation vector
/// r_k = log(R_k R_0') relative to the first knot; R(t) = exp(r(t)) R_0, angular velocity J_l(r) rdot (world).
class PoseSpline {
 public:
  /// \brief poses: 7 x K (x y z qx qy qz qw). Throws std::invalid_argument when the orientation turns by more than
  /// 2.5 rad from the first knot (the rotation-vector chart would not be smooth).
  void fit(double t0, double h, const Eigen::MatrixXd& poses);
  void evaluate(double t, Eigen::Isometry3d& pose, Eigen::Vector3d& linear_velocity,
                Eigen::Vector3d& angular_velocity) const noexcept;
  [[nodiscard]] double start() const noexcept { return spline_.start(); }
  [[nodiscard]] double end() const noexcept { return spline_.end(); }

 private:
  CubicSpline spline_;  // 6 channels: p, r
  Eigen::Matrix3d R0_ = Eigen::Matrix3d::Identity();
  mutable Eigen::VectorXd y_, d1_;
};

/// \brief The configuration channel: q = [base position, base quaternion, joints], v = [base linear velocity,
/// base angular velocity (world), joint velocities], as RobotModel's convention.
class ConfigurationSpline {
 public:
  /// \brief q: nq x K. Throws std::invalid_argument (see PoseSpline).
  void fit(double t0, double h, const Eigen::MatrixXd& q);
  [[nodiscard]] int nq() const noexcept { return nj_ + 7; }
  [[nodiscard]] int nv() const noexcept { return nj_ + 6; }
  [[nodiscard]] double start() const noexcept { return spline_.start(); }
  [[nodiscard]] double end() const noexcept { return spline_.end(); }
  /// \brief q (nq) and v (nv) at t; `joint_acceleration` (nj) if given.
  void evaluate(double t, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> v,
                Eigen::VectorXd* joint_acceleration = nullptr) const noexcept;

 private:
  int nj_ = 0;
  CubicSpline spline_;  // 6 + nj channels: p, r, joints
  Eigen::Matrix3d R0_ = Eigen::Matrix3d::Identity();
  mutable Eigen::VectorXd y_, d1_, d2_;
};

}  // namespace locoman::trajectory
