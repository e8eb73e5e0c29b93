#include "locoman/input/event_spec.hpp"

#include <algorithm>

#include "locoman/core/strings.hpp"

namespace locoman::input {

namespace {

constexpr std::string_view kExpected =
    "expected 'mode:<standing|walking|low_level>', 'primitive:<name>', 'grip:<close|open>' or 'stop'";

std::string joined(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s.empty() ? "(none)" : s;
}

}  // namespace

bool parseEventSpec(std::string_view text, EventSpec& out, std::string& message) {
  out = EventSpec{};
  if (text == "stop") {
    out.type = control::EventType::kStop;
    return true;
  }
  const auto colon = text.find(':');
  if (colon == std::string_view::npos) {
    message = std::string(kExpected) + ", got '" + std::string(text) + "'";
    return false;
  }
  const std::string_view kind = text.substr(0, colon);
  const std::string_view name = text.substr(colon + 1);
  if (kind == "mode") {
    control::Mode mode{};
    if (!control::parseMode(name, mode)) {
      message = "unknown mode '" + std::string(name) + "' in '" + std::string(text) +
                "'; expected standing, walking or low_level";
      return false;
    }
    if (mode == control::Mode::kPlayback) {
      message = "'" + std::string(text) + "': a playback is started by its primitive, 'primitive:<name>'";
      return false;
    }
    out.type = control::EventType::kSwitchMode;
    out.mode = mode;
    return true;
  }
  if (kind == "grip") {
    if (name != "close" && name != "open") {
      message = "'" + std::string(text) + "': expected 'grip:close' or 'grip:open'";
      return false;
    }
    out.type = control::EventType::kGrip;
    out.grip = name == "close";
    return true;
  }
  if (kind == "primitive") {
    const bool valid = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
      return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
             c == '.';
    });
    if (!valid) {
      message = "'" + std::string(text) + "': expected a primitive name of letters, digits, '_', '-' or '.'";
      return false;
    }
    out.type = control::EventType::kPlayPrimitive;
    out.primitive = std::string(name);
    return true;
  }
  message = std::string(kExpected) + ", got '" + std::string(text) + "'";
  return false;
}

std::string toString(const EventSpec& spec) {
  switch (spec.type) {
    case control::EventType::kSwitchMode: return std::string("mode:") + control::toString(spec.mode);
    case control::EventType::kPlayPrimitive: return "primitive:" + spec.primitive;
    case control::EventType::kGrip: return spec.grip ? "grip:close" : "grip:open";
    case control::EventType::kStop: return "stop";
  }
  return "unknown";
}

bool resolveEvent(const EventSpec& spec, const std::vector<std::string>& primitives, control::Event& out,
                  std::string& message) {
  out = control::Event{};
  out.type = spec.type;
  if (spec.type == control::EventType::kSwitchMode) out.mode = spec.mode;
  if (spec.type == control::EventType::kGrip) out.grip = spec.grip;
  if (spec.type != control::EventType::kPlayPrimitive) return true;
  const auto it = std::find(primitives.begin(), primitives.end(), spec.primitive);
  if (it == primitives.end()) {
    message = "unknown primitive '" + spec.primitive + "'";
    if (!primitives.empty()) message += "; did you mean '" + closestName(spec.primitive, primitives) + "'?";
    message += " (the runtime's primitives: " + joined(primitives) + ")";
    return false;
  }
  out.primitive = static_cast<int>(it - primitives.begin());
  return true;
}

std::string describe(const control::Event& event, const std::vector<std::string>& primitives) {
  switch (event.type) {
    case control::EventType::kSwitchMode: return std::string("mode:") + control::toString(event.mode);
    case control::EventType::kPlayPrimitive:
      if (event.primitive >= 0 && static_cast<size_t>(event.primitive) < primitives.size()) {
        return "primitive:" + primitives[static_cast<size_t>(event.primitive)];
      }
      return "primitive:#" + std::to_string(event.primitive);
    case control::EventType::kGrip: return event.grip ? "grip:close" : "grip:open";
    case control::EventType::kStop: return "stop";
  }
  return "unknown";
}

}  // namespace locoman::input
