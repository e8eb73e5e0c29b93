#pragma once
/// \file
/// \brief Reads the closed-loop retargeting configuration (problems/<robot>/retarget.yaml) strictly: the robot
/// and retargeting files it names (relative to it), the stabiliser, the support rule, the whole-body controller's
/// tasks and gains, the simulator and the fall thresholds. Unknown, missing, mistyped or non-finite keys are
/// ConfigErrors with file, line and key path; settings the modules reject are ConfigErrors naming the file.

#include <memory>
#include <string>

#include "locoman/io/robot_config.hpp"
#include "locoman/sim/retargeting.hpp"

namespace locoman::io {

/// \brief The schema version this build reads (2: the controller's `controller:` mapping, the schema walk.yaml
/// uses; version 1 had a `wbc:` task list).
inline constexpr int kRetargetSimSchemaVersion = 2;

struct RetargetSimConfig {
  std::string source_file;
  std::string robot_file;        ///< absolute or relative to the working directory, as resolved
  std::string retargeting_file;
  Robot robot;                   ///< loaded (the model the settings refer to)
  sim::RetargetSimSettings settings;
};

/// \brief Reads and checks everything, including the robot (URDF, home posture) and the retargeting map.
[[nodiscard]] RetargetSimConfig loadRetargetSimConfig(const std::string& path);

}  // namespace locoman::io
