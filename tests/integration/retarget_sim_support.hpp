#pragma once
// Shared by the closed-loop retargeting tests: the configuration, the recordings, a replay as `locoman sim
// retarget` does it, and a correlation.
#include <array>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "locoman/experiment/retarget_sim_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/retargeting.hpp"
#include "test_paths.hpp"

namespace locoman::sim::testing_support {


inline const io::RetargetSimConfig& config() {
  static const io::RetargetSimConfig c =
      io::loadRetargetSimConfig(locoman::testing::sourcePath("problems/icub/retarget.yaml"));
  return c;
}

inline std::vector<mocap::HumanSample> recording(const std::string& name) {
  return mocap::readRecording(locoman::testing::sourcePath("data/xsens_recordings/" + name)).samples;
}

// The shipped walking configuration, loaded once (the fault and push tests walk as well as retarget).
inline const io::WalkConfig& walkConfig() {
  static const io::WalkConfig c = io::loadWalkConfig(locoman::testing::sourcePath("problems/icub/walk.yaml"));
  return c;
}

// N-shift, read once.
inline const std::vector<mocap::HumanSample>& nShift() {
  static const std::vector<mocap::HumanSample> s = recording("N-shift");
  return s;
}

struct LoopRun {
  std::vector<RetargetSample> log;
  RetargetSummary summary;
  std::vector<std::array<Eigen::Isometry3d, 2>> world_T_sole;  // per tick, the simulated left and right soles
};

// As `locoman sim retarget` does: settle, the recording on the simulation clock, hold_after.
inline LoopRun replay(const std::vector<mocap::HumanSample>& samples,
                      const RetargetSimSettings& settings = config().settings) {
  RetargetingSimulation loop(*config().robot.model, settings);
  SamplePlayer player(samples, settings.settle_time);
  const double end = player.end() + settings.hold_after;
  LoopRun run;
  while (loop.time() + 0.5 * settings.wbc.dt < end) {
    const bool ok = loop.tick(player.next(loop.time()));
    run.log.push_back(loop.sample());
    run.world_T_sole.push_back({loop.simulator().framePose(settings.frames.left_sole),
                                loop.simulator().framePose(settings.frames.right_sole)});
    if (!ok) break;
  }
  run.summary = loop.summary();
  return run;
}

inline double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = static_cast<double>(a.size());
  double ma = 0.0, mb = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i] / n;
    mb += b[i] / n;
  }
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace locoman::sim::testing_support
