#pragma once
/// \file
/// \brief `problems/<robot>/walk.yaml`: the closed-loop walking simulation (gait generator, whole-body controller,
/// DART simulation, fall thresholds). Strict: unknown, missing, mistyped or non-finite keys are ConfigErrors with
/// file, line and key path.

#include <string>

#include "locoman/io/gait_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/sim/walking.hpp"

namespace locoman::io {

struct WalkConfig {
  std::string source_file;
  GaitConfig gait;         ///< from the file named by `gait:` (which names the robot)
  Robot robot;             ///< the robot of the gait configuration, with its home posture
  sim::WalkSettings settings;
};

[[nodiscard]] WalkConfig loadWalkConfig(const std::string& path);

/// \brief The effective configuration as YAML: the walk keys, then the gait configuration it used.
[[nodiscard]] std::string walkConfigYaml(const WalkConfig& config);

}  // namespace locoman::io
