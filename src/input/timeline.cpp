#include "locoman/input/timeline.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <string_view>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"

namespace locoman::input {

namespace {

constexpr std::string_view kHeader4 = "t,vx,vy,omega";
constexpr std::string_view kHeader5 = "t,vx,vy,omega,event";
constexpr std::array<const char*, 4> kColumns = {"t", "vx", "vy", "omega"};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    const size_t length = comma == std::string_view::npos ? std::string_view::npos : comma - start;
    fields.push_back(trim(line.substr(start, length)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return fields;
}

std::string joinedHeader(const std::vector<std::string_view>& fields) {
  std::string s;
  for (const auto f : fields) s += (s.empty() ? "" : ",") + std::string(f);
  return s;
}

}  // namespace

TimelineScript readTimeline(const std::string& path) {
  checkFileSize(path, kMaxTableBytes, "the timeline file");
  std::ifstream file(path);
  if (!file) throw ParseError(path, 0, "cannot open the timeline file");
  return parseTimeline(file, path);
}

TimelineScript parseTimeline(std::istream& f, const std::string& path) {
  TimelineScript script;
  script.source_file = path;
  std::string line;
  int n = 0;
  bool header = false;
  size_t columns = 0;
  while (std::getline(f, line)) {
    ++n;
    const std::string_view text = trim(line);
    if (text.empty() || text.front() == '#') continue;
    const std::vector<std::string_view> fields = split(text);
    if (!header) {
      const std::string h = joinedHeader(fields);
      if (h != kHeader4 && h != kHeader5) {
        throw ParseError(path, n, "expected the header '" + std::string(kHeader4) + "' or '" + std::string(kHeader5) +
                                      "', got '" + std::string(text) + "'");
      }
      header = true;
      columns = fields.size();
      script.has_event_column = columns == 5;
      continue;
    }
    if (fields.size() != columns) {
      throw ParseError(path, n, "expected " + std::to_string(columns) + " fields (" +
                                    std::string(columns == 5 ? kHeader5 : kHeader4) + "), got " +
                                    std::to_string(fields.size()) + ": '" + std::string(text) + "'");
    }
    TimelineRow row;
    row.line = n;
    double v[4];
    for (size_t k = 0; k < 4; ++k) {
      const std::string_view cell = fields[k];
      double x = 0.0;
      const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), x);
      if (cell.empty() || ec != std::errc() || end != cell.data() + cell.size()) {
        throw ParseError(path, n, std::string("column ") + kColumns[k] + ": expected a number, got '" +
                                      std::string(cell) + "'");
      }
      if (!std::isfinite(x)) {
        throw ParseError(path, n, std::string("column ") + kColumns[k] + ": expected a finite number, got '" +
                                      std::string(cell) + "'");
      }
      v[k] = x;
    }
    row.t = v[0];
    row.velocity = Eigen::Vector3d(v[1], v[2], v[3]);
    if (row.t < 0.0) throw ParseError(path, n, "column t: expected t >= 0 s, got " + std::string(fields[0]));
    if (!script.rows.empty() && row.t < script.rows.back().t) {
      throw ParseError(path, n, "column t: times must not go backwards: " + std::string(fields[0]) +
                                    " s after " + std::to_string(script.rows.back().t) + " s (line " +
                                    std::to_string(script.rows.back().line) + ")");
    }
    if (columns == 5 && !fields[4].empty()) {
      std::string message;
      if (!parseEventSpec(fields[4], row.event, message)) throw ParseError(path, n, "column event: " + message);
      row.has_event = true;
    }
    script.rows.push_back(std::move(row));
  }
  if (!header) throw ParseError(path, n, "empty file; expected the header '" + std::string(kHeader5) + "'");
  if (script.rows.empty()) throw ParseError(path, n, "no rows after the header");
  return script;
}

ScriptedTimeline::ScriptedTimeline(const TimelineScript& script, const std::vector<std::string>& primitives) {
  configure(script, primitives);
}

void ScriptedTimeline::configure(const TimelineScript& script, const std::vector<std::string>& primitives) {
  std::vector<double> times;
  std::vector<Eigen::Vector3d> velocities;
  std::vector<double> event_times;
  std::vector<control::Event> events;
  for (const TimelineRow& row : script.rows) {
    if (!(std::isfinite(row.t) && row.t >= 0.0 && row.velocity.allFinite()) ||
        (!times.empty() && row.t < times.back())) {
      throw ParseError(script.source_file, row.line, "row t = " + std::to_string(row.t) +
                                                         ": expected finite values and non-decreasing t >= 0");
    }
    times.push_back(row.t);
    velocities.push_back(row.velocity);
    if (!row.has_event) continue;
    std::string message;
    control::Event e;
    if (!resolveEvent(row.event, primitives, e, message)) {
      throw ParseError(script.source_file, row.line, "column event: " + message);
    }
    event_times.push_back(row.t);
    events.push_back(e);
  }
  source_file_ = script.source_file;
  times_ = std::move(times);
  velocities_ = std::move(velocities);
  event_times_ = std::move(event_times);
  events_ = std::move(events);
  reset();
}

void ScriptedTimeline::reset() noexcept { next_event_ = 0; }

int ScriptedTimeline::rowAt(double t) const noexcept {
  // First row with row.t > t + tolerance; the one before holds.
  const auto it = std::upper_bound(times_.begin(), times_.end(), t + kTimeTolerance);
  return static_cast<int>(it - times_.begin()) - 1;
}

Eigen::Vector3d ScriptedTimeline::velocityAt(double t) const noexcept {
  if (!std::isfinite(t)) return Eigen::Vector3d::Zero();
  const int row = rowAt(t);
  return row < 0 ? Eigen::Vector3d::Zero() : velocities_[static_cast<size_t>(row)];
}

double ScriptedTimeline::endTime() const noexcept { return times_.empty() ? 0.0 : times_.back(); }

void ScriptedTimeline::read(double t, control::OperatorInput& out) noexcept {
  out.clearEvents();
  out.device_ok = true;
  out.velocity = velocityAt(t);
  if (!std::isfinite(t)) return;
  const int n = static_cast<int>(event_times_.size());
  while (next_event_ < n && event_times_[static_cast<size_t>(next_event_)] <= t + kTimeTolerance) {
    if (!out.push(events_[static_cast<size_t>(next_event_)])) break;  // the rest fire in the next tick
    ++next_event_;
  }
}

}  // namespace locoman::input
