#pragma once
/// \file
/// \brief The gamepad mapping, pure logic (no SDL): the normalised axes and buttons of a standard game controller
/// -> the operator's walking command (vx, vy, omega) and button events, with dead zones, saturation, rate limits,
/// and the safe behaviour of a lost device.
///
/// Per command axis: a = the normalised axis value (sticks in [-1, 1], triggers in [0, 1]; SDL's y axes point
/// down), then
///   shaped  = 0                                      if |a| <= dead_zone
///           = sign(a) (min(|a|, 1) - dead_zone) / (1 - dead_zone)   otherwise (continuous at the dead zone),
///   target  = clamp(sign * scale * shaped, -limit, limit)            (scale: command at full deflection),
///   command_k = command_{k-1} + clamp(target - command_{k-1}, -rate_limit dt, rate_limit dt).
/// Buttons fire their event on a press (a rising edge, or a press and release inside one tick).
///
/// The link to the device has three states. kNoDevice -> (a controller appears) kWaitingForCentre -> (every bound
/// axis inside its dead zone) kActive -> (the controller is lost) kNoDevice. Only kActive gives device_ok true,
/// stick commands and button events; a button held while the link becomes active does not fire. Losing an active
/// device pushes one kStop event and ramps the command to zero through the rate limits; a controller that comes back
/// (or another one) drives the robot again only once its sticks are centred.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/control/operator_input.hpp"
#include "locoman/input/event_spec.hpp"

namespace locoman::input {

/// \brief Axes and buttons of SDL's standard game controller, indexed as SDL_GameControllerAxis and
/// SDL_GameControllerButton (SDL 2.26), named as SDL names them (SDL_GameControllerGetStringForAxis/Button).
inline constexpr int kGamepadAxes = 6;      ///< leftx, lefty, rightx, righty, lefttrigger, righttrigger
inline constexpr int kGamepadButtons = 21;  ///< a, b, x, y, back, guide, start, leftstick, ..., touchpad
/// \brief SDL's index of an axis name; -1 if unknown.
[[nodiscard]] int gamepadAxisIndex(std::string_view name) noexcept;
/// \brief SDL's index of a button name; -1 if unknown.
[[nodiscard]] int gamepadButtonIndex(std::string_view name) noexcept;
/// \brief The name of an axis index ("" out of range).
[[nodiscard]] const char* gamepadAxisName(int index) noexcept;
/// \brief The name of a button index ("" out of range).
[[nodiscard]] const char* gamepadButtonName(int index) noexcept;
[[nodiscard]] std::vector<std::string> gamepadAxisNames();
[[nodiscard]] std::vector<std::string> gamepadButtonNames();

/// \brief One reading of a controller.
struct GamepadState {
  bool connected = false;
  /// Identifies the connection: a device that changes it while connected (another controller, or the same one
  /// re-opened) is a loss followed by a new connection (a Stop if it was active, then centring again).
  std::uint32_t connection = 0;
  std::array<double, kGamepadAxes> axes{};     ///< normalised: sticks [-1, 1], triggers [0, 1]
  std::array<bool, kGamepadButtons> held{};    ///< the button is down now
  std::array<bool, kGamepadButtons> pressed{}; ///< it went down since the previous reading (may be up again)
};

/// \brief The walking command's components, in OperatorInput::velocity order.
enum class Command : std::uint8_t { kVx = 0, kVy = 1, kOmega = 2 };
inline constexpr int kNumCommands = 3;
/// \brief "vx", "vy", "omega".
[[nodiscard]] const char* toString(Command command) noexcept;

/// \brief How one command component is made from one axis (units: m/s, m/s^2 for vx, vy; rad/s, rad/s^2 for omega).
struct AxisSettings {
  int axis = -1;             ///< gamepad axis index; -1: not bound (the component stays 0)
  double sign = 1.0;         ///< +1 or -1 (SDL's lefty is +1 down: forward vx needs -1)
  double dead_zone = 0.15;   ///< of the normalised axis, in [0, 1)
  double scale = 0.0;        ///< command at full deflection, > 0
  double limit = 0.0;        ///< saturation |command| <= limit, > 0
  double rate_limit = 0.0;   ///< |d command / dt| <= rate_limit, > 0 (also the ramp to zero on a lost device)
  int line = 0;              ///< line in the mapping file (error messages)
};

/// \brief A button and the event it fires.
struct ButtonBinding {
  int button = -1;  ///< gamepad button index
  EventSpec event;
  int line = 0;     ///< line in the mapping file (error messages)
};

struct GamepadMappingSettings {
  std::string source_file;                        ///< for error messages ("" when built in code)
  std::array<AxisSettings, kNumCommands> axes{};  ///< vx, vy, omega
  /// Optional dead-man button (-1: none): while configured and not held, the targets are zero (the command ramps
  /// down through the rate limits; device_ok stays true and no Stop is sent).
  int enable_button = -1;
  std::vector<ButtonBinding> buttons;
  /// \brief Throws std::invalid_argument naming the field: an axis or button index out of range, sign not +-1,
  /// dead zone outside [0, 1), scale, limit or rate limit not positive and finite, a button bound twice, the
  /// enable button also bound to an event.
  void validate() const;
};

enum class LinkState : std::uint8_t { kNoDevice, kWaitingForCentre, kActive };
/// \brief "no_device", "waiting_for_centre", "active".
[[nodiscard]] const char* toString(LinkState state) noexcept;

struct GamepadMappingStatus {
  LinkState link = LinkState::kNoDevice;
  bool enabled = false;                            ///< kActive and (no enable button, or it is held)
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  ///< the saturated target before the rate limit
  long losses = 0;          ///< active -> lost transitions (each sent one Stop)
  long activations = 0;     ///< -> kActive transitions (the first connection counts)
  long events = 0;          ///< events queued
  long events_dropped = 0;  ///< events dropped because OperatorInput::kMaxEvents were already queued in the tick
};

/// \brief The mapping's online part: configure once, then update() every tick.
class GamepadMapping {
 public:
  GamepadMapping() = default;
  /// \brief configure().
  GamepadMapping(const GamepadMappingSettings& settings, const std::vector<std::string>& primitives);

  /// \brief Validates the settings (std::invalid_argument) and resolves every `primitive:<name>` against the
  /// runtime's primitive list (index = position): an unknown name is a ConfigError at the binding's file, line
  /// and key `buttons.<button>`. Resets.
  void configure(const GamepadMappingSettings& settings, const std::vector<std::string>& primitives);

  /// \brief Back to kNoDevice with a zero command (no Stop is sent).
  void reset() noexcept;

  /// \brief One tick: `dt` (s) since the previous update (a negative or non-finite dt counts as 0). Overwrites
  /// `out` (velocity, device_ok, events). Allocation-free.
  void update(const GamepadState& state, double dt, control::OperatorInput& out) noexcept;

  /// \brief The target of one component for a normalised axis value: dead zone, scale, saturation (no rate limit).
  [[nodiscard]] double shape(Command command, double axis_value) const noexcept;
  /// \brief Every bound axis inside its dead zone.
  [[nodiscard]] bool centred(const GamepadState& state) const noexcept;

  [[nodiscard]] const GamepadMappingStatus& status() const noexcept { return status_; }
  [[nodiscard]] const GamepadMappingSettings& settings() const noexcept { return settings_; }
  [[nodiscard]] const Eigen::Vector3d& command() const noexcept { return command_; }
  /// \brief The resolved event of a button (nullptr if the button fires none).
  [[nodiscard]] const control::Event* eventOf(int button) const noexcept;

 private:
  GamepadMappingSettings settings_;
  std::array<control::Event, kGamepadButtons> events_{};
  std::array<bool, kGamepadButtons> bound_{};
  std::array<bool, kGamepadButtons> previous_held_{};
  std::uint32_t connection_ = 0;
  Eigen::Vector3d command_ = Eigen::Vector3d::Zero();
  GamepadMappingStatus status_;
};

}  // namespace locoman::input
