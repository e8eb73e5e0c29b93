#include "locoman/gait/swing.hpp"

#include <algorithm>
#include <cmath>

namespace locoman::gait {

SwingTrajectory::SwingTrajectory(const Eigen::Vector2d& from, double yaw_from, const Eigen::Vector2d& to,
                                 double yaw_to, double t_lift, double t_land, double apex) noexcept
    : from_(from), to_(to), yaw_from_(yaw_from), yaw_to_(yaw_to), t_lift_(t_lift),
      t_land_(t_land > t_lift ? t_land : t_lift + 1e-9), apex_(apex) {
  // Shortest yaw path.
  while (yaw_to_ - yaw_from_ > M_PI) yaw_to_ -= 2.0 * M_PI;
  while (yaw_to_ - yaw_from_ < -M_PI) yaw_to_ += 2.0 * M_PI;
}

SwingSample SwingTrajectory::at(double t) const noexcept {
  const double T = t_land_ - t_lift_;
  const double s = std::clamp((t - t_lift_) / T, 0.0, 1.0);
  // Quintic blend with zero first and second derivatives at both ends.
  const double b = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
  const double db = 30.0 * s * s * (1.0 - s) * (1.0 - s) / T;
  const double one = 1.0 - s;
  const double z = 64.0 * apex_ * s * s * s * one * one * one;
  const double dz = 64.0 * apex_ * 3.0 * s * s * one * one * (one - s) / T;
  SwingSample out;
  out.position.head<2>() = from_ + b * (to_ - from_);
  out.position.z() = z;
  out.yaw = yaw_from_ + b * (yaw_to_ - yaw_from_);
  out.velocity.head<2>() = db * (to_ - from_);
  out.velocity.z() = dz;
  out.yaw_rate = db * (yaw_to_ - yaw_from_);
  return out;
}

}  // namespace locoman::gait
