#pragma once
// Shared helpers of the offline tests: small motion instances from the committed specifications.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "locoman/io/motion_config.hpp"
#include "test_paths.hpp"

namespace locoman::testing {

inline std::string motionSpecPath(const std::string& name) {
  return std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/motions/" + name + ".yaml";
}

/// A committed specification with its phase durations replaced (shorter instances for derivative tests).
inline io::MotionConfig shortMotion(const std::string& name, const std::vector<double>& durations) {
  io::MotionConfig c = io::loadMotionConfig(motionSpecPath(name));
  for (size_t i = 0; i < c.spec.phases.size() && i < durations.size(); ++i) c.spec.phases[i].second = durations[i];
  return c;
}

/// Writes `text` to a fresh file in the build tree and returns its path.
inline std::string writeTemp(const std::string& name, const std::string& text) {
  const std::filesystem::path dir = std::filesystem::path(LOCOMAN_BINARY_DIR) / "tests" / "offline_tmp";
  std::filesystem::create_directories(dir);
  const std::filesystem::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

/// The committed specification's text with one line replaced (`from` must occur), robot path made absolute.
inline std::string specVariant(const std::string& name, const std::string& from, const std::string& to) {
  std::ifstream in(motionSpecPath(name));
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string robot = "robot: ../robot.yaml";
  const auto r = text.find(robot);
  if (r != std::string::npos) {
    text.replace(r, robot.size(), "robot: " + std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/robot.yaml");
  }
  if (!from.empty()) {
    const auto p = text.find(from);
    if (p == std::string::npos) throw std::runtime_error("specVariant: '" + from + "' not in " + name);
    text.replace(p, from.size(), to);
  }
  return text;
}

}  // namespace locoman::testing
