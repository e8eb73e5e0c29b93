#pragma once
/// \file
/// \brief Reads the operator-calibration configuration (problems/<robot>/calibration.yaml) strictly into
/// calibration::CalibrationSettings, with the robot specification and the retargeting configuration it names
/// (paths relative to the file). Errors: ConfigError with file, line and key path.

#include <string>

#include "locoman/calibration/calibration.hpp"

namespace locoman::io {

inline constexpr int kCalibrationSchemaVersion = 1;

struct CalibrationConfig {
  std::string source_file;
  std::string robot_file;        ///< absolute or relative to the working directory
  std::string retargeting_file;  ///< the joint map, mode and safety layer whose joint space is calibrated
  calibration::CalibrationSettings settings;
};

[[nodiscard]] CalibrationConfig loadCalibrationConfig(const std::string& path);

}  // namespace locoman::io
