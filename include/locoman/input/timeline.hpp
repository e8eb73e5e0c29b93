#pragma once
/// \file
/// \brief A scripted operator: a CSV timeline `t,vx,vy,omega[,event]` replayed as the operator's input.
///
/// Rows are in time order (equal times allowed: several events at one instant); each row's velocity holds from its
/// t until the next row (zero before the first row, the last row's after it); a row's event (`mode:<mode>`,
/// `primitive:<name>`, `stop`, or empty) fires once, in the first tick whose time reaches the row's t. The
/// velocity files of `locoman gait` and `locoman sim walk` (`t,vx,vy,omega`) are timelines without events.

#include <Eigen/Core>
#include <istream>
#include <string>
#include <vector>

#include "locoman/input/event_spec.hpp"
#include "locoman/input/source.hpp"

namespace locoman::input {

struct TimelineRow {
  double t = 0.0;                                        ///< s, >= 0
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< vx, vy (m/s), omega (rad/s), walking frame
  bool has_event = false;
  EventSpec event;
  int line = 0;  ///< line in the file
};

struct TimelineScript {
  std::string source_file;
  bool has_event_column = false;
  std::vector<TimelineRow> rows;
};

/// \brief Reads a timeline. Strict: the header must be `t,vx,vy,omega` or `t,vx,vy,omega,event`, every row has
/// the header's number of fields, numbers are finite, t >= 0 and non-decreasing, events are well formed (their
/// primitive names are checked by ScriptedTimeline::configure). Blank lines and lines starting with `#` are
/// skipped. Throws ParseError (file, line, what was expected and found).
[[nodiscard]] TimelineScript readTimeline(const std::string& path);

/// \brief Parses a timeline's text from a stream (readTimeline after its size check; the fuzz target's entry
/// point). `path` names the source in the errors and is the script's source_file.
[[nodiscard]] TimelineScript parseTimeline(std::istream& in, const std::string& path);

/// \brief The online replay of a timeline.
class ScriptedTimeline final : public OperatorInputSource {
 public:
  /// \brief Times within this of a row's t count as reaching it (a runtime clock summed tick by tick).
  static constexpr double kTimeTolerance = 1e-9;

  ScriptedTimeline() = default;
  /// \brief configure().
  ScriptedTimeline(const TimelineScript& script, const std::vector<std::string>& primitives);

  /// \brief Resolves the primitive names against the runtime's primitive list (index = position); an unknown
  /// name is a ParseError at the row's file and line. Resets.
  void configure(const TimelineScript& script, const std::vector<std::string>& primitives);

  /// \brief Re-arms every event and rewinds.
  void reset() noexcept;

  /// \brief The tick at time t: the velocity at t, device_ok true, and the events of the rows reached since the
  /// previous read that have not fired yet, in file order. More than OperatorInput::kMaxEvents due in one tick
  /// are not dropped: the rest fire in the next ticks. Time going backwards fires nothing (reset() replays).
  void read(double t, control::OperatorInput& out) noexcept override;

  /// \brief The velocity the script holds at t (no events, no state).
  [[nodiscard]] Eigen::Vector3d velocityAt(double t) const noexcept;
  /// \brief t of the last row (0 for an empty script).
  [[nodiscard]] double endTime() const noexcept;
  /// \brief Events fired since the last reset.
  [[nodiscard]] int firedEvents() const noexcept { return next_event_; }
  /// \brief Events of the script.
  [[nodiscard]] int numEvents() const noexcept { return static_cast<int>(event_times_.size()); }
  [[nodiscard]] const std::string& sourceFile() const noexcept { return source_file_; }

 private:
  [[nodiscard]] int rowAt(double t) const noexcept;  ///< last row with row t <= t + tolerance, -1 before the first

  std::string source_file_;
  std::vector<double> times_;
  std::vector<Eigen::Vector3d> velocities_;
  std::vector<double> event_times_;
  std::vector<control::Event> events_;
  int next_event_ = 0;
};

}  // namespace locoman::input
