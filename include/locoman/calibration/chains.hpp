#pragma once
/// \file
/// \brief The six chains whose limb-length ratios the Cartesian retargeting uses (retarget::LimbRatios), with the
/// human and robot points that define them.
///
/// | chain | retargeted vector (human, MVN segments) | robot vector (RobotFrames, RetargetSettings::limb_roots) |
/// |---|---|---|
/// | head | waist -> Head | waist -> head |
/// | left_arm, right_arm | Left/RightUpperArm (shoulder joint) -> Left/RightHand | limb_roots.*_arm -> left/right_hand |
/// | left_leg, right_leg | Left/RightUpperLeg (hip joint) -> Left/RightFoot | limb_roots.*_leg -> left/right_sole |
/// | pelvis_height | waist height (world z) | waist height above the lower sole |
///
/// with the human waist = (Pelvis + L5) / 2 (the authors' definition) and the robot waist = RobotFrames::waist. With
/// `chain_origin: waist` (retargeter.hpp) the arm and leg vectors start at the waist on both sides instead.

#include <array>
#include <string_view>

#include "locoman/retarget/retargeter.hpp"

namespace locoman::calibration {

enum class Chain : int { kHead = 0, kLeftArm, kRightArm, kLeftLeg, kRightLeg, kPelvisHeight };
inline constexpr int kNumChains = 6;
inline constexpr std::array<std::string_view, kNumChains> kChainNames = {"head",     "left_arm",  "right_arm",
                                                                         "left_leg", "right_leg", "pelvis_height"};
inline constexpr std::array<Chain, kNumChains> kChains = {Chain::kHead,    Chain::kLeftArm,  Chain::kRightArm,
                                                          Chain::kLeftLeg, Chain::kRightLeg, Chain::kPelvisHeight};

/// \brief Residual dimension of a chain: 3 (a vector), 1 for the pelvis height.
[[nodiscard]] constexpr int dimension(Chain c) noexcept { return c == Chain::kPelvisHeight ? 1 : 3; }
[[nodiscard]] constexpr int index(Chain c) noexcept { return static_cast<int>(c); }
[[nodiscard]] constexpr std::string_view name(Chain c) noexcept { return kChainNames[static_cast<size_t>(c)]; }

/// \brief The ratio of a chain in the retargeting's ratios.
[[nodiscard]] inline double ratioOf(const retarget::LimbRatios& r, Chain c) noexcept {
  switch (c) {
    case Chain::kHead:
      return r.head;
    case Chain::kLeftArm:
      return r.left_arm;
    case Chain::kRightArm:
      return r.right_arm;
    case Chain::kLeftLeg:
      return r.left_leg;
    case Chain::kRightLeg:
      return r.right_leg;
    case Chain::kPelvisHeight:
      return r.pelvis_height;
  }
  return 0.0;
}
inline void setRatio(retarget::LimbRatios& r, Chain c, double v) noexcept {
  switch (c) {
    case Chain::kHead:
      r.head = v;
      break;
    case Chain::kLeftArm:
      r.left_arm = v;
      break;
    case Chain::kRightArm:
      r.right_arm = v;
      break;
    case Chain::kLeftLeg:
      r.left_leg = v;
      break;
    case Chain::kRightLeg:
      r.right_leg = v;
      break;
    case Chain::kPelvisHeight:
      r.pelvis_height = v;
      break;
  }
}

}  // namespace locoman::calibration
