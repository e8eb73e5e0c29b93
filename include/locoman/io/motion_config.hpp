#pragma once
/// \file
/// \brief Reads motion specifications (problems/<robot>/motions/*.yaml) strictly into offline::MotionSpec: unknown,
/// missing, mistyped or non-finite keys, phases that are not whole numbers of knots, unknown joints and frames are
/// ConfigErrors with file, line and key path. Also reads a trajectory folder's meta.yaml (the provenance the
/// staleness check and `locoman check` compare against).

#include <string>

#include "locoman/io/robot_config.hpp"
#include "locoman/offline/motion.hpp"

namespace locoman::io {

/// \brief The schema version this build reads.
inline constexpr int kMotionSchemaVersion = 1;

struct MotionConfig {
  offline::MotionSpec spec;
  Robot robot;  ///< the robot the specification names (with its home posture)
};

[[nodiscard]] MotionConfig loadMotionConfig(const std::string& path);

/// \brief What meta.yaml says about a trajectory's inputs and outcome.
struct TrajectoryMeta {
  std::string source_file;
  std::string motion;
  std::string spec_file, spec_sha256;
  std::string robot_file, robot_sha256;
  std::string urdf_file, urdf_sha256;
  std::string home_file, home_sha256;
  std::string commit;
  std::string status;
  bool converged = false;
  int iterations = 0;
  double objective = 0.0;
  double max_violation = 0.0;
  double wall_time = 0.0;
};

/// \brief Reads `folder`/meta.yaml. Throws ConfigError.
[[nodiscard]] TrajectoryMeta readTrajectoryMeta(const std::string& folder);

}  // namespace locoman::io
