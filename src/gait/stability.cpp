#include "locoman/gait/stability.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace locoman::gait {

bool parseTail(std::string_view text, Tail& out) noexcept {
  if (text == "truncated") {
    out = Tail::kTruncated;
  } else if (text == "periodic") {
    out = Tail::kPeriodic;
  } else if (text == "anticipative") {
    out = Tail::kAnticipative;
  } else {
    return false;
  }
  return true;
}

const char* toString(Tail tail) noexcept {
  switch (tail) {
    case Tail::kTruncated:
      return "truncated";
    case Tail::kPeriodic:
      return "periodic";
    case Tail::kAnticipative:
      return "anticipative";
  }
  return "unknown";
}

StabilityConstraint::StabilityConstraint(double eta, double dt, int control_samples, int preview_samples)
    : eta_(eta), dt_(dt), C_(control_samples), P_(preview_samples) {
  if (!(eta > 0.0) || !(dt > 0.0) || control_samples < 1 || preview_samples < control_samples) {
    throw std::invalid_argument("StabilityConstraint: need eta > 0, dt > 0, 1 <= C <= P; got eta " +
                                std::to_string(eta) + ", dt " + std::to_string(dt) + ", C " +
                                std::to_string(control_samples) + ", P " + std::to_string(preview_samples));
  }
  coefficients_.resize(C_);
  for (int i = 0; i < C_; ++i) coefficients_[i] = std::exp(-i * eta_ * dt_);
  tail_coefficients_.resize(P_ - C_);
  for (int i = C_; i < P_; ++i) tail_coefficients_[i - C_] = std::exp(-i * eta_ * dt_);
}

double StabilityConstraint::rhs(Tail tail, double dcm, double zmp,
                                const Eigen::Ref<const Eigen::VectorXd>& anticipated_zmp_velocity) const noexcept {
  const double base = eta_ / (1.0 - std::exp(-eta_ * dt_)) * (dcm - zmp);
  switch (tail) {
    case Tail::kTruncated:
      return base;
    case Tail::kPeriodic:
      return (1.0 - std::exp(-C_ * eta_ * dt_)) * base;
    case Tail::kAnticipative: {
      double t = 0.0;
      const Eigen::Index n = std::min<Eigen::Index>(anticipated_zmp_velocity.size(), tail_coefficients_.size());
      for (Eigen::Index i = 0; i < n; ++i) t += tail_coefficients_[i] * anticipated_zmp_velocity[i];
      return base - t;
    }
  }
  return base;
}

}  // namespace locoman::gait
