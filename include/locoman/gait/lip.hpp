#pragma once
/// \file
/// \brief The linear inverted pendulum with dynamic extension (Scianca et al.): per axis the state
/// (x_c, xdot_c, x_z) = CoM position (m), CoM velocity (m/s), ZMP position (m), the input the ZMP velocity xdot_z
/// (m/s), piecewise constant over the sampling time delta. Exact discretisation:
///     xddot_c = eta^2 (x_c - x_z),   eta = sqrt(g / h).

#include <Eigen/Core>
#include <cmath>

namespace locoman::gait {

/// \brief LIP state of one axis.
struct LipState {
  double com = 0.0;           ///< m
  double com_velocity = 0.0;  ///< m/s
  double zmp = 0.0;           ///< m
  /// \brief The divergent component of motion (capture point) x_u = x_c + xdot_c / eta, m.
  [[nodiscard]] double dcm(double eta) const noexcept { return com + com_velocity / eta; }
};

/// \brief Exact one-step map of the LIP for a constant ZMP velocity over `dt`.
class Lip {
 public:
  Lip() = default;
  /// \param com_height h (m), \param gravity g (m/s^2), \param dt delta (s)
  Lip(double com_height, double gravity, double dt) noexcept
      : eta_(std::sqrt(gravity / com_height)), dt_(dt), ch_(std::cosh(eta_ * dt)), sh_(std::sinh(eta_ * dt)) {}

  [[nodiscard]] double eta() const noexcept { return eta_; }
  [[nodiscard]] double dt() const noexcept { return dt_; }

  /// \brief The state after dt with ZMP velocity `zmp_velocity` (m/s).
  [[nodiscard]] LipState step(const LipState& s, double zmp_velocity) const noexcept {
    LipState out;
    out.com = ch_ * s.com + sh_ / eta_ * s.com_velocity + (1.0 - ch_) * s.zmp + (dt_ - sh_ / eta_) * zmp_velocity;
    out.com_velocity = eta_ * sh_ * s.com + ch_ * s.com_velocity - eta_ * sh_ * s.zmp + (1.0 - ch_) * zmp_velocity;
    out.zmp = s.zmp + dt_ * zmp_velocity;
    return out;
  }
  /// \brief CoM acceleration of a state (m/s^2).
  [[nodiscard]] double comAcceleration(const LipState& s) const noexcept { return eta_ * eta_ * (s.com - s.zmp); }

 private:
  double eta_ = 0.0, dt_ = 0.0, ch_ = 1.0, sh_ = 0.0;
};

}  // namespace locoman::gait
