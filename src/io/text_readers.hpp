#pragma once
// Private: the in-memory entry points of the io readers (issue 20). Each file reader (include/locoman/io/*.hpp)
// checks the file's size, reads it and calls the function here on its text, so the fuzz target
// (fuzz/yaml_fuzz.cpp) runs the shipped code without a file per input. `path` names the source in the errors and
// anchors the relative paths a configuration gives. A private header: adding the functions to the public io
// headers would recompile everything that includes them.
#include <string>
#include <string_view>

#include "locoman/io/calibration_config.hpp"
#include "locoman/io/gait_config.hpp"
#include "locoman/io/gamepad_config.hpp"
#include "locoman/io/motion_config.hpp"
#include "locoman/io/operator_file.hpp"
#include "locoman/io/robot_config.hpp"

namespace locoman::io {

[[nodiscard]] GaitConfig parseGaitConfig(std::string_view yaml, const std::string& path);
[[nodiscard]] input::GamepadConfig parseGamepadConfig(std::string_view yaml, const std::string& path);
[[nodiscard]] CalibrationConfig parseCalibrationConfig(std::string_view yaml, const std::string& path);
[[nodiscard]] calibration::OperatorFile parseOperatorFile(std::string_view yaml, const std::string& path);
[[nodiscard]] MotionConfig parseMotionConfig(std::string_view yaml, const std::string& path);
/// The text of `folder`/meta.yaml.
[[nodiscard]] TrajectoryMeta parseTrajectoryMeta(std::string_view yaml, const std::string& folder);
[[nodiscard]] model::RobotDescription parseRobotDescriptionYaml(std::string_view yaml, const std::string& yaml_path);

}  // namespace locoman::io
