#include "locoman/input/gamepad_mapping.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "locoman/core/error.hpp"

namespace locoman::input {

namespace {

// SDL 2.26's names, in SDL_GameControllerAxis / SDL_GameControllerButton order (checked against SDL by
// tests/unit/input/sdl_gamepad_test.cpp).
constexpr std::array<const char*, kGamepadAxes> kAxisNames = {"leftx",  "lefty",       "rightx",
                                                              "righty", "lefttrigger", "righttrigger"};
constexpr std::array<const char*, kGamepadButtons> kButtonNames = {
    "a",      "b",         "x",          "y",            "back",          "guide",  "start",
    "leftstick", "rightstick", "leftshoulder", "rightshoulder", "dpup", "dpdown", "dpleft",
    "dpright", "misc1",    "paddle1",    "paddle2",      "paddle3",       "paddle4", "touchpad"};

template <size_t N>
int indexOf(const std::array<const char*, N>& names, std::string_view name) noexcept {
  for (size_t i = 0; i < N; ++i) {
    if (name == names[i]) return static_cast<int>(i);
  }
  return -1;
}

bool finitePositive(double v) { return std::isfinite(v) && v > 0.0; }

}  // namespace

int gamepadAxisIndex(std::string_view name) noexcept { return indexOf(kAxisNames, name); }
int gamepadButtonIndex(std::string_view name) noexcept { return indexOf(kButtonNames, name); }
const char* gamepadAxisName(int index) noexcept {
  return index >= 0 && index < kGamepadAxes ? kAxisNames[static_cast<size_t>(index)] : "";
}
const char* gamepadButtonName(int index) noexcept {
  return index >= 0 && index < kGamepadButtons ? kButtonNames[static_cast<size_t>(index)] : "";
}
std::vector<std::string> gamepadAxisNames() { return {kAxisNames.begin(), kAxisNames.end()}; }
std::vector<std::string> gamepadButtonNames() { return {kButtonNames.begin(), kButtonNames.end()}; }

const char* toString(Command command) noexcept {
  switch (command) {
    case Command::kVx: return "vx";
    case Command::kVy: return "vy";
    case Command::kOmega: return "omega";
  }
  return "unknown";
}

const char* toString(LinkState state) noexcept {
  switch (state) {
    case LinkState::kNoDevice: return "no_device";
    case LinkState::kWaitingForCentre: return "waiting_for_centre";
    case LinkState::kActive: return "active";
  }
  return "unknown";
}

void GamepadMappingSettings::validate() const {
  for (int i = 0; i < kNumCommands; ++i) {
    const AxisSettings& a = axes[static_cast<size_t>(i)];
    const std::string name = std::string("axes.") + toString(static_cast<Command>(i));
    if (a.axis < -1 || a.axis >= kGamepadAxes) {
      throw std::invalid_argument(name + ".axis: expected an axis index in [0, " + std::to_string(kGamepadAxes) +
                                  ") or -1 (unbound), got " + std::to_string(a.axis));
    }
    if (a.sign != 1.0 && a.sign != -1.0) {
      throw std::invalid_argument(name + ".sign: expected 1 or -1, got " + std::to_string(a.sign));
    }
    if (!(std::isfinite(a.dead_zone) && a.dead_zone >= 0.0 && a.dead_zone < 1.0)) {
      throw std::invalid_argument(name + ".dead_zone: expected a number in [0, 1), got " +
                                  std::to_string(a.dead_zone));
    }
    if (!finitePositive(a.scale)) {
      throw std::invalid_argument(name + ".scale: expected a positive number, got " + std::to_string(a.scale));
    }
    if (!finitePositive(a.limit)) {
      throw std::invalid_argument(name + ".limit: expected a positive number, got " + std::to_string(a.limit));
    }
    if (!finitePositive(a.rate_limit)) {
      throw std::invalid_argument(name + ".rate_limit: expected a positive number, got " +
                                  std::to_string(a.rate_limit));
    }
  }
  if (enable_button < -1 || enable_button >= kGamepadButtons) {
    throw std::invalid_argument("enable_button: expected a button index in [0, " + std::to_string(kGamepadButtons) +
                                ") or -1 (none), got " + std::to_string(enable_button));
  }
  std::array<bool, kGamepadButtons> seen{};
  for (const ButtonBinding& b : buttons) {
    if (b.button < 0 || b.button >= kGamepadButtons) {
      throw std::invalid_argument("buttons: expected a button index in [0, " + std::to_string(kGamepadButtons) +
                                  "), got " + std::to_string(b.button));
    }
    const std::string name = std::string("buttons.") + gamepadButtonName(b.button);
    if (seen[static_cast<size_t>(b.button)]) throw std::invalid_argument(name + ": the button is bound twice");
    seen[static_cast<size_t>(b.button)] = true;
    if (b.button == enable_button) {
      throw std::invalid_argument(name + ": the enable button cannot also fire an event");
    }
  }
}

GamepadMapping::GamepadMapping(const GamepadMappingSettings& settings, const std::vector<std::string>& primitives) {
  configure(settings, primitives);
}

void GamepadMapping::configure(const GamepadMappingSettings& settings, const std::vector<std::string>& primitives) {
  settings.validate();
  std::array<control::Event, kGamepadButtons> events{};
  std::array<bool, kGamepadButtons> bound{};
  for (const ButtonBinding& b : settings.buttons) {
    std::string message;
    control::Event e;
    if (!resolveEvent(b.event, primitives, e, message)) {
      throw ConfigError(settings.source_file, b.line, std::string("buttons.") + gamepadButtonName(b.button),
                        message);
    }
    events[static_cast<size_t>(b.button)] = e;
    bound[static_cast<size_t>(b.button)] = true;
  }
  settings_ = settings;
  events_ = events;
  bound_ = bound;
  reset();
}

void GamepadMapping::reset() noexcept {
  previous_held_.fill(false);
  connection_ = 0;
  command_.setZero();
  status_ = GamepadMappingStatus{};
}

double GamepadMapping::shape(Command command, double axis_value) const noexcept {
  const AxisSettings& a = settings_.axes[static_cast<size_t>(command)];
  if (a.axis < 0 || !std::isfinite(axis_value)) return 0.0;
  const double magnitude = std::min(std::abs(axis_value), 1.0);
  if (magnitude <= a.dead_zone) return 0.0;
  const double shaped = std::copysign((magnitude - a.dead_zone) / (1.0 - a.dead_zone), axis_value);
  return std::clamp(a.sign * a.scale * shaped, -a.limit, a.limit);
}

bool GamepadMapping::centred(const GamepadState& state) const noexcept {
  for (const AxisSettings& a : settings_.axes) {
    if (a.axis < 0) continue;
    const double v = state.axes[static_cast<size_t>(a.axis)];
    if (!(std::abs(v) <= a.dead_zone)) return false;  // NaN is not centred
  }
  return true;
}

const control::Event* GamepadMapping::eventOf(int button) const noexcept {
  if (button < 0 || button >= kGamepadButtons || !bound_[static_cast<size_t>(button)]) return nullptr;
  return &events_[static_cast<size_t>(button)];
}

void GamepadMapping::update(const GamepadState& state, double dt, control::OperatorInput& out) noexcept {
  out.clearEvents();
  if (!(std::isfinite(dt) && dt > 0.0)) dt = 0.0;
  auto push = [&](const control::Event& e) {
    if (out.push(e)) {
      ++status_.events;
    } else {
      ++status_.events_dropped;
    }
  };

  bool became_active = false;
  const bool other_connection = state.connected && status_.link != LinkState::kNoDevice &&
                                state.connection != connection_;
  if (!state.connected || other_connection) {
    if (status_.link == LinkState::kActive) {
      push(control::Event{control::EventType::kStop, control::Mode::kStanding, -1});
      ++status_.losses;
    }
    status_.link = LinkState::kNoDevice;
    previous_held_.fill(false);
  }
  if (state.connected) {
    connection_ = state.connection;
    if (status_.link == LinkState::kNoDevice) status_.link = LinkState::kWaitingForCentre;
    if (status_.link == LinkState::kWaitingForCentre && centred(state)) {
      status_.link = LinkState::kActive;
      ++status_.activations;
      became_active = true;
    }
  }

  status_.target.setZero();
  status_.enabled = false;
  if (status_.link == LinkState::kActive) {
    status_.enabled =
        settings_.enable_button < 0 || state.held[static_cast<size_t>(settings_.enable_button)];
    if (status_.enabled) {
      for (int i = 0; i < kNumCommands; ++i) {
        const AxisSettings& a = settings_.axes[static_cast<size_t>(i)];
        if (a.axis >= 0) status_.target[i] = shape(static_cast<Command>(i), state.axes[static_cast<size_t>(a.axis)]);
      }
    }
    if (!became_active) {  // a button already down when the link becomes active does not fire
      for (int b = 0; b < kGamepadButtons; ++b) {
        const auto k = static_cast<size_t>(b);
        if (bound_[k] && (state.pressed[k] || (state.held[k] && !previous_held_[k]))) push(events_[k]);
      }
    }
  }
  if (state.connected) previous_held_ = state.held;

  for (int i = 0; i < kNumCommands; ++i) {
    const double step = settings_.axes[static_cast<size_t>(i)].rate_limit * dt;
    command_[i] += std::clamp(status_.target[i] - command_[i], -step, step);
  }
  out.velocity = command_;
  out.device_ok = status_.link == LinkState::kActive;
}

}  // namespace locoman::input
