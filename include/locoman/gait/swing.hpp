#pragma once
/// \file
/// \brief Swing-foot trajectory between two footsteps: quintic polynomials in x, y and yaw with zero velocity and
/// acceleration at lift-off and touch-down, and the height profile z(s) = 64 h s^3 (1 - s)^3 (apex h at mid-swing,
/// zero velocity and acceleration at both ends), s = (t - t_lift) / (t_land - t_lift).

#include <Eigen/Core>

namespace locoman::gait {

struct SwingSample {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< m, world (z above the ground)
  double yaw = 0.0;                                    ///< rad
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< m/s
  double yaw_rate = 0.0;                               ///< rad/s
};

class SwingTrajectory {
 public:
  SwingTrajectory() = default;
  /// \param from, to: (x, y) of the sole frame (m); yaw in rad; times in s with t_land > t_lift; apex in m.
  SwingTrajectory(const Eigen::Vector2d& from, double yaw_from, const Eigen::Vector2d& to, double yaw_to,
                  double t_lift, double t_land, double apex) noexcept;
  /// \brief The sample at time t (clamped to [t_lift, t_land]). Allocation-free.
  [[nodiscard]] SwingSample at(double t) const noexcept;

 private:
  Eigen::Vector2d from_ = Eigen::Vector2d::Zero(), to_ = Eigen::Vector2d::Zero();
  double yaw_from_ = 0.0, yaw_to_ = 0.0, t_lift_ = 0.0, t_land_ = 1.0, apex_ = 0.0;
};

}  // namespace locoman::gait
