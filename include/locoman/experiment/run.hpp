#pragma once
/// \file
/// \brief A `locoman run`: the multi-mode runtime in closed loop in DART (sim::ClosedLoop) driven by a scripted
/// operator (input::ScriptedTimeline: velocities and button events) and a mocap recording played on the run's clock,
/// with a scene object (the box) tracked and judged.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "locoman/experiment/run_config.hpp"
#include "locoman/sim/loop.hpp"

namespace locoman::experiment {

/// \brief One control tick of a run's log.
struct RunSample {
  sim::LoopSample loop;
  bool has_object = false;
  Eigen::Isometry3d world_T_object = Eigen::Isometry3d::Identity();  ///< the tracked object's centre
  double object_lift = 0.0;       ///< m, its height above where it started
  double hand_to_object = 0.0;    ///< m, the larger of the two grasp links' distances to the object's surface
  bool mocap_sample = false;      ///< a mocap sample was given this tick
};

struct ModeSwitch {
  double t = 0.0;
  control::Mode from = control::Mode::kStanding, to = control::Mode::kStanding;
  bool accepted = false;
  std::string reason;  ///< why it was refused
  double blend_time = 0.0;
};

struct RunSummary {
  sim::LoopStatistics loop;
  std::vector<ModeSwitch> switches;  ///< every accepted switch, and each first refusal of a series
  int refused = 0;                   ///< refused switch requests (a button held for a second counts 100 times)
  double time_in[control::kNumModes] = {0.0, 0.0, 0.0, 0.0};  ///< s per mode
  // The tracked object.
  bool has_object = false;
  double max_lift = 0.0;         ///< m above its start
  bool lifted = false;           ///< max_lift >= the configuration's lift_height
  double held_time = 0.0;        ///< s it stayed at least lift_height up
  bool held_at_end = false;      ///< still lifted when the run ended
  double lift_at_end = 0.0;      ///< m
  double max_hand_to_object = 0.0;  ///< m, the worst grasp link's distance to its surface while it was lifted
  // The low-level mode.
  double max_waist_drop = 0.0;        ///< m, the largest drop of the base below its height when the mode began
  double min_torque_margin_low_level = 0.0;  ///< N m, predicted by the controller, in the low-level mode
  double walked_back = 0.0;           ///< m, the base's travel since the first switch to walking after the low-level mode
  [[nodiscard]] std::string text() const;  ///< the summary.txt lines (key: value)
};

class Run {
 public:
  /// \brief Builds the closed loop, the timeline and the mocap player; throws ConfigError / ParseError.
  explicit Run(const io::RunConfig& config);
  ~Run();
  Run(const Run&) = delete;
  Run& operator=(const Run&) = delete;

  /// \brief One tick; false once the robot has fallen.
  bool tick();
  /// \brief Ticks until the configuration's duration or a fall, calling `on_sample` after each tick.
  void run(const std::function<void(const RunSample&)>& on_sample = {});

  /// \brief Called in every tick after the timeline has written the operator's input and before the runtime reads
  /// it: another input (the web console's buttons) adds its events there, as a gamepad's would be. Empty: none.
  void setInputOverlay(std::function<void(double t, control::OperatorInput&)> overlay);
  /// \brief The operator's input of the last tick.
  [[nodiscard]] const control::OperatorInput& input() const noexcept;

  [[nodiscard]] const RunSample& sample() const noexcept;
  [[nodiscard]] RunSummary summary() const;
  [[nodiscard]] sim::ClosedLoop& loop() noexcept;
  [[nodiscard]] const sim::ClosedLoop& loop() const noexcept;
  [[nodiscard]] const io::RunConfig& config() const noexcept;
  /// \brief The primitive names the timeline's events are resolved against (the runtime's order).
  [[nodiscard]] const std::vector<std::string>& primitives() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace locoman::experiment
