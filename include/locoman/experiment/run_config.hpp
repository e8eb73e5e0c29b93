#pragma once
/// \file
/// \brief `locoman run SPEC`: one configuration of the multi-mode runtime in closed loop in DART with a scripted
/// operator (a timeline of velocities and button events), a mocap recording played on the run's clock, and a scene
/// (e.g. problems/icub/pick_box.yaml, the paper's experiment). Strict: unknown, missing, mistyped or non-finite keys
/// are ConfigErrors with file, line and key path.

#include <optional>
#include <string>
#include <vector>

#include "locoman/control/settings.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/sim/loop.hpp"

namespace locoman::io {

/// \brief A recording played as the operator's live stream.
struct MocapPlayback {
  std::string recording;  ///< Xsens recording folder, .mvnx or .bvh
  int take = 0;
  double start = 0.0;     ///< s, run time at which the recording's first sample is played
  double lead_in = 0.0;   ///< s before `start` during which the first sample is sent every tick (the operator stands)
  double rate = 1.0;      ///< playback speed (0.5: half the operator's speed)
  double until = 0.0;     ///< s of the recording played (0: all of it)
};

struct RunConfig {
  std::string source_file;
  std::string robot_file;
  Robot robot;
  control::RuntimeSettings runtime;
  sim::LoopSettings loop;
  std::string timeline_file;           ///< the scripted operator (t,vx,vy,omega[,event]); empty: none
  std::optional<MocapPlayback> mocap;
  double duration = 0.0;               ///< s simulated
  std::string tracked_object;          ///< the scene object whose pose is logged and judged (empty: none)
  double lift_height = 0.05;           ///< m the tracked object must rise above its initial height to count lifted
};

[[nodiscard]] RunConfig loadRunConfig(const std::string& path);

}  // namespace locoman::io
