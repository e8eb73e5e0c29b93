#pragma once
/// \file
/// \brief The IS-MPC stability constraint (Scianca, De Simone, Lanari, Oriolo, T-RO 2020, eq. 17-18): the one linear
/// equality per axis on the C ZMP velocities of the control horizon that keeps the CoM bounded with respect to the
/// ZMP:
///     sum_{i=0}^{C-1} exp(-i eta delta) u_i = eta / (1 - exp(-eta delta)) (x_u - x_z) - tail,
/// with x_u = x_c + xdot_c / eta. It follows from the boundedness condition x_u(t) = eta int exp(-eta (s - t)) x_z(s) ds
/// with x_z piecewise linear. Tails:
/// - truncated: the ZMP stops at the end of the horizon (tail = 0); equivalent to x_u(T_c) = x_z(T_c);
/// - periodic: the C controls repeat forever: the right-hand side times (1 - exp(-C eta delta)); equivalent to
///   x_u(T_c) - x_z(T_c) = x_u(0) - x_z(0);
/// - anticipative: the ZMP velocities between T_c and T_p come from the candidate footsteps (conjectured ZMP), with
///   a truncated residual after T_p: tail = sum_{i=C}^{P-1} exp(-i eta delta) u~_i.
/// GaitGenerator builds its anticipative row in the equivalent positional form (the conjectured ZMP after T_c is the
/// support-box centre, its footsteps being the MPC's variables where they are ones), so that the tail is consistent
/// from tick to tick; see gait_generator.hpp.
/// Note: public code has had eta^3 in place of eta here (DIAG ismpc before 7ca2cd2); the tests integrate the LIP to
/// check these coefficients.

#include <Eigen/Core>
#include <string_view>

namespace locoman::gait {

enum class Tail { kTruncated, kPeriodic, kAnticipative };

/// \brief "truncated", "periodic", "anticipative"; false for anything else.
[[nodiscard]] bool parseTail(std::string_view text, Tail& out) noexcept;
[[nodiscard]] const char* toString(Tail tail) noexcept;

class StabilityConstraint {
 public:
  StabilityConstraint() = default;
  /// \param eta sqrt(g/h) (1/s), \param dt delta (s), \param control_samples C, \param preview_samples P >= C
  StabilityConstraint(double eta, double dt, int control_samples, int preview_samples);

  /// \brief Coefficients exp(-i eta delta), i = 0..C-1 (preallocated).
  [[nodiscard]] const Eigen::VectorXd& coefficients() const noexcept { return coefficients_; }
  /// \brief Right-hand side for the current state. For kAnticipative, `anticipated_zmp_velocity` holds the P - C
  /// conjectured ZMP velocities (m/s) after the control horizon; ignored otherwise. Allocation-free.
  [[nodiscard]] double rhs(Tail tail, double dcm, double zmp,
                           const Eigen::Ref<const Eigen::VectorXd>& anticipated_zmp_velocity) const noexcept;

 private:
  double eta_ = 0.0, dt_ = 0.0;
  int C_ = 0, P_ = 0;
  Eigen::VectorXd coefficients_;
  Eigen::VectorXd tail_coefficients_;  // exp(-i eta delta), i = C..P-1
};

}  // namespace locoman::gait
