#pragma once
/// \file
/// \brief Reads the retargeting configuration (problems/<robot>/retargeting.yaml) strictly: unknown, missing,
/// mistyped or non-finite keys, unknown robot joints and unknown MVN joints are ConfigErrors with file, line and
/// key path (names with a "did you mean").

#include <string>

#include "locoman/model/robot_model.hpp"
#include "locoman/retarget/retargeter.hpp"

namespace locoman::io {

/// \brief The schema version this build reads.
inline constexpr int kRetargetSchemaVersion = 1;

struct RetargetConfig {
  std::string source_file;
  retarget::RetargetSettings settings;
};

/// \brief Reads the file and checks every robot joint name against `model`.
[[nodiscard]] RetargetConfig loadRetargetConfig(const std::string& path, const model::RobotModel& model);

}  // namespace locoman::io
