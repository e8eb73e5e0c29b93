#pragma once
/// \file
/// \brief The operator's button events as written in a gamepad mapping (`problems/<robot>/gamepad.yaml`) and in a
/// scripted timeline (the `event` column): `mode:<mode>`, `primitive:<name>` or `stop`. Configure-time code: a
/// primitive is named here and resolved to the runtime's index once (resolveEvent), online code sees only
/// control::Event.

#include <string>
#include <string_view>
#include <vector>

#include "locoman/control/operator_input.hpp"

namespace locoman::input {

/// \brief An event before its primitive name is resolved.
struct EventSpec {
  control::EventType type = control::EventType::kStop;
  control::Mode mode = control::Mode::kStanding;  ///< kSwitchMode: standing, walking or low_level
  std::string primitive;                          ///< kPlayPrimitive: the primitive's name
  bool grip = false;                              ///< kGrip: close (true) or open
};

/// \brief Parses `mode:standing|walking|low_level`, `primitive:<name>`, `grip:close`, `grip:open` or `stop` (no
/// spaces inside).
/// `mode:playback` is refused: a playback is started by naming its primitive. On failure returns false and sets
/// `message` to what was expected and what was found.
[[nodiscard]] bool parseEventSpec(std::string_view text, EventSpec& out, std::string& message);

/// \brief The written form (`mode:walking`, `primitive:foot_spread_left`, `stop`).
[[nodiscard]] std::string toString(const EventSpec& spec);

/// \brief Resolves the primitive name against the runtime's primitive list (index = position in the list).
/// False, with `message` naming the unknown primitive, the closest known one and the list, if it is not there.
[[nodiscard]] bool resolveEvent(const EventSpec& spec, const std::vector<std::string>& primitives,
                                control::Event& out, std::string& message);

/// \brief The written form of a resolved event (the primitive by its name in `primitives`).
[[nodiscard]] std::string describe(const control::Event& event, const std::vector<std::string>& primitives);

}  // namespace locoman::input
