#pragma once
/// \file
/// \brief Reads robot specifications (problems/<robot>/robot.yaml) strictly, and the stored home posture.
///
/// Every error is a locoman::ConfigError naming the file, the line and the key path: unknown keys, missing keys,
/// wrong types, non-finite numbers, and names (joints, frames) that the URDF does not have.

#include <memory>
#include <string>

#include "locoman/model/home_posture.hpp"
#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"

namespace locoman::io {

/// \brief The schema version this build reads.
inline constexpr int kRobotSchemaVersion = 1;

/// \brief A loaded robot: its description and its model, checked against each other.
struct Robot {
  model::RobotDescription description;
  std::shared_ptr<const model::RobotModel> model;
};

/// \brief Parses the YAML only (paths resolved relative to the file). Does not read the URDF.
[[nodiscard]] model::RobotDescription parseRobotDescription(const std::string& yaml_path);

/// \brief Parses, loads the URDF, checks every joint and frame name (errors point at the YAML line), and reads
/// the stored home posture when its file exists.
[[nodiscard]] Robot loadRobot(const std::string& yaml_path);

/// \brief Reads a home posture file written by writeHomePosture() for `model`.
[[nodiscard]] model::HomePosture readHomePosture(const std::string& path, const model::RobotModel& model);

/// \brief Writes a solved home posture with its provenance (YAML).
void writeHomePosture(const std::string& path, const model::RobotModel& model, const model::HomePosture& posture);

}  // namespace locoman::io
