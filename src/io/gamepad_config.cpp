#include "locoman/io/gamepad_config.hpp"

#include <algorithm>
#include <cctype>

#include "io/yaml_reader.hpp"
#include "io/text_readers.hpp"
#include "locoman/core/strings.hpp"

namespace locoman::io {

namespace {

constexpr const char* kNone = "none";

// The known name a mistyped one most likely means: its lower-case spelling if known, else the closest by edits.
std::string suggestion(const std::string& name, const std::vector<std::string>& known) {
  std::string lower = name;
  for (char& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  if (std::find(known.begin(), known.end(), lower) != known.end()) return lower;
  return closestName(name, known);
}

int axisIndex(MapReader& m, const std::string& key) {
  const std::string name = m.string(key);
  if (name == kNone) return -1;
  const int index = input::gamepadAxisIndex(name);
  if (index < 0) {
    throw m.error(key, "unknown axis '" + name + "'; did you mean '" + suggestion(name, input::gamepadAxisNames()) +
                           "'? (SDL's game-controller axes: leftx, lefty, rightx, righty, lefttrigger, "
                           "righttrigger; or none)");
  }
  return index;
}

std::string buttonList() {
  std::string s;
  for (const std::string& b : input::gamepadButtonNames()) s += (s.empty() ? "" : ", ") + b;
  return s;
}

input::AxisSettings readAxis(MapReader m) {
  input::AxisSettings a;
  a.line = m.line();
  a.axis = axisIndex(m, "axis");
  a.sign = m.number("sign");
  if (a.sign != 1.0 && a.sign != -1.0) throw m.error("sign", "expected 1 or -1, got " + std::to_string(a.sign));
  a.dead_zone = m.number("dead_zone");
  if (!(a.dead_zone >= 0.0 && a.dead_zone < 1.0)) {
    throw m.error("dead_zone", "expected a fraction of the axis range in [0, 1), got " + std::to_string(a.dead_zone));
  }
  a.scale = m.positive("scale");
  a.limit = m.positive("limit");
  a.rate_limit = m.positive("rate_limit");
  m.finish();
  return a;
}

bool isHexGuid(const std::string& s) {
  if (s.size() != 32) return false;
  for (const char c : s) {
    if (std::isxdigit(static_cast<unsigned char>(c)) == 0) return false;
  }
  return true;
}

}  // namespace

namespace {
input::GamepadConfig fromYaml(const YAML::Node& node, const std::string& path);
}  // namespace

input::GamepadConfig loadGamepadConfig(const std::string& path) {
  return fromYaml(loadYamlFile(path), path);
}

input::GamepadConfig parseGamepadConfig(std::string_view yaml, const std::string& path) {
  return fromYaml(loadYamlText(yaml, path), path);
}

namespace {

input::GamepadConfig fromYaml(const YAML::Node& node, const std::string& path) {
  MapReader root(node, path, "");
  requireSchemaVersion(root, kGamepadSchemaVersion);
  input::GamepadConfig c;
  c.source_file = path;
  c.mapping.source_file = path;
  {
    MapReader d = root.map("device");
    c.device.name = d.string("name", "");
    c.device.guid = d.string("guid", "");
    if (!c.device.guid.empty() && !isHexGuid(c.device.guid)) {
      throw d.error("guid", "expected SDL's joystick GUID, 32 hex digits (`locoman gamepad --list` prints it), got '" +
                                c.device.guid + "'");
    }
    d.finish();
  }
  {
    MapReader a = root.map("axes");
    for (int i = 0; i < input::kNumCommands; ++i) {
      const char* name = input::toString(static_cast<input::Command>(i));
      c.mapping.axes[static_cast<size_t>(i)] = readAxis(a.map(name));
    }
    a.finish();
  }
  if (root.has("enable_button")) {
    const std::string name = root.string("enable_button");
    if (name != kNone) {
      c.mapping.enable_button = input::gamepadButtonIndex(name);
      if (c.mapping.enable_button < 0) {
        throw root.error("enable_button", "unknown button '" + name + "'; did you mean '" +
                                              suggestion(name, input::gamepadButtonNames()) +
                                              "'? (SDL's game-controller buttons: " + buttonList() + "; or none)");
      }
    }
  }
  {
    const MapReader b = root.map("buttons");  // checks that it is a mapping
    const YAML::Node node_buttons = root.raw("buttons");
    for (const auto& kv : node_buttons) {  // by hand: a key written twice is an error at its second line
      const std::string button = kv.first.as<std::string>();
      input::ButtonBinding binding;
      binding.line = kv.first.Mark().line + 1;
      const std::string key = b.keyPath(button);
      binding.button = input::gamepadButtonIndex(button);
      if (binding.button < 0) {
        throw ConfigError(path, binding.line, key,
                          "unknown button '" + button + "'; did you mean '" +
                              suggestion(button, input::gamepadButtonNames()) +
                              "'? (SDL's game-controller buttons: " + buttonList() + ")");
      }
      for (const input::ButtonBinding& other : c.mapping.buttons) {
        if (other.button == binding.button) {
          throw ConfigError(path, binding.line, key,
                            "the button is bound twice (first at line " + std::to_string(other.line) + ")");
        }
      }
      if (binding.button == c.mapping.enable_button) {
        throw ConfigError(path, binding.line, key,
                          "'" + button + "' is the enable_button; it cannot also fire an event");
      }
      if (!kv.second.IsScalar()) {
        throw ConfigError(path, binding.line, key,
                          "expected an event ('mode:<mode>', 'primitive:<name>' or 'stop'), got " +
                              describe(kv.second));
      }
      std::string message;
      if (!input::parseEventSpec(kv.second.Scalar(), binding.event, message)) {
        throw ConfigError(path, binding.line, key, message);
      }
      c.mapping.buttons.push_back(std::move(binding));
    }
  }
  root.finish();
  try {
    c.mapping.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, root.line(), "", e.what());  // every field is checked above; a safety net
  }
  return c;
}

}  // namespace

}  // namespace locoman::io
