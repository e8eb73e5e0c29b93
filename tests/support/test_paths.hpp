#pragma once
#include <string>

namespace locoman::testing {
inline std::string sourcePath(const std::string& relative) { return std::string(LOCOMAN_SOURCE_DIR) + "/" + relative; }
inline std::string binaryPath(const std::string& relative) { return std::string(LOCOMAN_BINARY_DIR) + "/" + relative; }
inline std::string icubRobotYaml() { return sourcePath("problems/icub/robot.yaml"); }
}  // namespace locoman::testing
