#include "locoman/offline/motion.hpp"

#include <algorithm>

namespace locoman::offline {

const char* toString(MotionKind kind) noexcept {
  switch (kind) {
    case MotionKind::kFootSpread: return "foot_spread";
    case MotionKind::kReturnHome: return "return_home";
    case MotionKind::kStandUp: return "stand_up";
    case MotionKind::kSitToStand: return "sit_to_stand";
  }
  return "unknown";
}

std::vector<std::string> phaseNames(MotionKind kind) {
  switch (kind) {
    case MotionKind::kFootSpread:
    case MotionKind::kReturnHome: return {"shift", "swing", "recentre", "hold"};
    case MotionKind::kStandUp: return {"crouch", "rise", "hold"};
    case MotionKind::kSitToStand: return {"seated", "rise", "hold"};
  }
  return {};
}

double minJerk(double u) noexcept {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
}

double minJerkRate(double u) noexcept {
  u = std::clamp(u, 0.0, 1.0);
  return 30.0 * u * u * (1.0 - u) * (1.0 - u);
}

double swingProfile(double height, double s) noexcept {
  s = std::clamp(s, 0.0, 1.0);
  const double a = s * (1.0 - s);
  return 64.0 * height * a * a * a;
}

}  // namespace locoman::offline
