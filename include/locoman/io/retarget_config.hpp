#pragma once
/// \file
/// \brief Reads the retargeting configuration (problems/<robot>/retargeting.yaml) strictly: unknown, missing,
/// mistyped or non-finite keys, unknown robot joints and unknown MVN joints are ConfigErrors with file, line and
/// key path (names with a "did you mean").
///
/// `limb_ratios` takes one of three forms: the authors' four typed ratios {head, hands, feet, base_z} (left = right);
/// the six chains typed {head, left_arm, right_arm, left_leg, right_leg, pelvis_height}; or an operator file
/// written by `locoman calibrate`, {operator: FILE (relative to this file), unidentified: error | static | typed}:
/// a ratio the calibration did not identify is an error naming the file, line, chain and reason, unless
/// `unidentified: static` uses that chain's static length ratio from the same file or `unidentified: typed` the
/// chain's ratio from `typed: {...}` (either typed form).

#include <optional>
#include <string>

#include "locoman/calibration/operator_file.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/retarget/retargeter.hpp"

namespace locoman::io {

/// \brief The schema version this build reads.
inline constexpr int kRetargetSchemaVersion = 1;

struct RetargetConfig {
  std::string source_file;
  retarget::RetargetSettings settings;
  /// "typed", or the operator file the ratios come from (`limb_ratios: {operator: FILE}`).
  std::string ratios_source = "typed";
  std::optional<calibration::OperatorFile> operator_file;
};

/// \brief Reads the file and checks every robot joint name against `model`.
[[nodiscard]] RetargetConfig loadRetargetConfig(const std::string& path, const model::RobotModel& model);

}  // namespace locoman::io
