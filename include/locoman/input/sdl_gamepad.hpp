#pragma once
/// \file
/// \brief A game controller read through SDL2 (SDL's game-controller subsystem, no video: runs headless), mapped
/// by GamepadMapping. Hot-plug: the first controller (or the first matching the configured name or GUID) is opened
/// whenever none is open, also one plugged in later; a removed controller is the lost-device case of
/// GamepadMapping (device_ok false, one Stop, the command ramped to zero, resumed once the sticks are centred).
///
/// SDL's event queue and joystick list are process-wide: one SdlGamepad per process (a second one throws), read()
/// from one thread. It consumes SDL's joystick and game-controller events (SDL_JOYAXISMOTION .. 0x6FF) and leaves
/// any other event in the queue. SDL is initialised with SDL_HINT_NO_SIGNAL_HANDLERS, so SIGINT and SIGTERM stay the
/// program's own. A controller SDL does not know as a game controller (no mapping in its database) is counted and
/// listed, not opened: give SDL its mapping in the environment variable SDL_GAMECONTROLLERCONFIG.
///
/// Allocation: read() allocates nothing while the set of controllers is unchanged (tested with the virtual
/// joystick: axis motion, presses, many events per tick). Opening a controller (SDL_GameControllerOpen: SDL's
/// joystick and controller records, the mapping) allocates inside SDL, in the read() that picks it up; so may SDL's
/// device detection when a device appears or disappears (udev, or the /dev/input rescan without udev).

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "locoman/input/gamepad_mapping.hpp"
#include "locoman/input/source.hpp"

namespace locoman::input {

/// \brief Which controller to use: empty fields match any.
struct GamepadDeviceSettings {
  std::string name;  ///< case-insensitive substring of SDL's controller name
  std::string guid;  ///< SDL's joystick GUID, 32 hex digits (SDL_JoystickGetGUIDString), case-insensitive
};

/// \brief The whole configuration of `problems/<robot>/gamepad.yaml` (read by io::loadGamepadConfig).
struct GamepadConfig {
  std::string source_file;
  GamepadDeviceSettings device;
  GamepadMappingSettings mapping;
};

/// \brief A joystick SDL sees (for listings; not online).
struct ControllerInfo {
  int device_index = -1;
  std::string name;
  std::string guid;
  bool game_controller = false;  ///< SDL has a game-controller mapping for it (only those are opened)
  bool is_virtual = false;
  bool matches = false;          ///< a game controller that GamepadDeviceSettings selects
  bool open = false;             ///< the one this SdlGamepad reads
};

struct SdlGamepadStatus {
  bool open = false;                  ///< a controller is open
  std::array<char, 128> name{};       ///< the open controller's name ("" when none)
  std::array<char, 33> guid{};        ///< its GUID
  long connects = 0;                  ///< controllers opened
  long disconnects = 0;               ///< open controllers lost (removed, or SDL reports it detached)
  long open_failures = 0;             ///< SDL_GameControllerOpen failed
  long unmapped_joysticks = 0;        ///< joysticks added that SDL has no game-controller mapping for
  long sdl_events = 0;                ///< joystick and controller events consumed
  long deferred_polls = 0;            ///< reads that left events in the queue (more than kMaxEventsPerRead)
};

class SdlGamepad final : public OperatorInputSource {
 public:
  /// Events read from SDL's queue per read() at most (the rest wait for the next read).
  static constexpr int kMaxEventsPerRead = 512;

  /// \brief Initialises SDL's game-controller subsystem (no video) and configures the mapping (its ConfigError or
  /// std::invalid_argument); opens a matching controller if one is connected. Throws locoman::Error if SDL cannot
  /// be initialised or another SdlGamepad exists.
  SdlGamepad(const GamepadConfig& config, const std::vector<std::string>& primitives);
  ~SdlGamepad() override;
  SdlGamepad(const SdlGamepad&) = delete;
  SdlGamepad& operator=(const SdlGamepad&) = delete;

  /// \brief Pumps SDL's events without blocking (hot-plug, presses), reads the open controller's axes and buttons,
  /// and maps them (dt = t - the previous read's t; 0 on the first read).
  void read(double t, control::OperatorInput& out) noexcept override;

  /// \brief The last reading of the controller (zeros when none is open).
  [[nodiscard]] const GamepadState& state() const noexcept;
  [[nodiscard]] const SdlGamepadStatus& status() const noexcept;
  [[nodiscard]] const GamepadMapping& mapping() const noexcept;
  /// \brief Every joystick SDL currently sees (as of the last read; allocates: for listings and logs).
  [[nodiscard]] std::vector<ControllerInfo> controllers() const;
  /// \brief SDL's version as "major.minor.patch" (the linked library).
  [[nodiscard]] static std::string sdlVersion();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace locoman::input
