#pragma once
/// \file
/// \brief What the operator asks of the multi-mode runtime each control tick: the high-level mode's velocity
/// command and the button events (mode switches, primitives, stop). Filled by an input device (a gamepad, a scripted
/// timeline, the web console) and read by control::Runtime. Plain data, allocation-free.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>

namespace locoman::control {

/// \brief The runtime's modes.
enum class Mode : std::uint8_t {
  kStanding,  ///< double support, holding the current stance (the safe state every switch passes through)
  kWalking,   ///< high-level mode: joystick velocity -> IS-MPC gait -> whole-body controller
  kPlayback,  ///< a pre-optimised task trajectory (foot spread, stand-up) replayed under the controller
  kLowLevel,  ///< low-level mode: mocap retargeting -> CoM stabiliser -> whole-body controller
};
inline constexpr int kNumModes = 4;
/// \brief "standing", "walking", "playback", "low_level".
[[nodiscard]] const char* toString(Mode mode) noexcept;
/// \brief The inverse of toString(Mode); false for an unknown name.
[[nodiscard]] bool parseMode(std::string_view name, Mode& out) noexcept;

enum class EventType : std::uint8_t {
  kSwitchMode,     ///< go to `mode` (walking, low_level, standing)
  kPlayPrimitive,  ///< play the primitive `primitive` (an index into the runtime's primitive list), from standing
  kStop,           ///< safe stop: the walking gait stops, the low-level mode returns home; the robot ends standing
  kGrip,           ///< the operator's grip trigger: `grip` true closes the hands on what is between them, false opens
};

struct Event {
  EventType type = EventType::kStop;
  Mode mode = Mode::kStanding;  ///< kSwitchMode only
  int primitive = -1;           ///< kPlayPrimitive only
  bool grip = false;            ///< kGrip only: close (true) or open (false)
};

/// \brief One tick's operator input.
struct OperatorInput {
  /// Walking command in the robot's walking frame: vx (m/s, forward), vy (m/s, left), omega (rad/s, about z).
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  /// false when the input device is lost (unplugged, no data): the runtime ignores the velocity and stops safely.
  bool device_ok = true;
  static constexpr int kMaxEvents = 8;
  std::array<Event, kMaxEvents> events{};
  int num_events = 0;
  /// \brief Adds an event; false (and dropped) when kMaxEvents are already queued this tick.
  bool push(const Event& e) noexcept {
    if (num_events >= kMaxEvents) return false;
    events[static_cast<std::size_t>(num_events++)] = e;
    return true;
  }
  void clearEvents() noexcept { num_events = 0; }
};

inline const char* toString(Mode mode) noexcept {
  switch (mode) {
    case Mode::kStanding: return "standing";
    case Mode::kWalking: return "walking";
    case Mode::kPlayback: return "playback";
    case Mode::kLowLevel: return "low_level";
  }
  return "unknown";
}

inline bool parseMode(std::string_view name, Mode& out) noexcept {
  for (const Mode m : {Mode::kStanding, Mode::kWalking, Mode::kPlayback, Mode::kLowLevel}) {
    if (name == toString(m)) {
      out = m;
      return true;
    }
  }
  return false;
}

}  // namespace locoman::control
