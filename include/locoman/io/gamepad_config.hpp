#pragma once
/// \file
/// \brief Reads a gamepad mapping (problems/<robot>/gamepad.yaml) into input::GamepadConfig.

#include <string>

#include "locoman/input/sdl_gamepad.hpp"

namespace locoman::io {

inline constexpr int kGamepadSchemaVersion = 1;

/// \brief Strict: unknown, missing, mistyped or out-of-range keys, unknown axis or button names, malformed events
/// and buttons bound twice are ConfigErrors with file, line and key path. Primitive names are resolved later,
/// against the runtime's list (input::GamepadMapping::configure, a ConfigError at the binding's line).
[[nodiscard]] input::GamepadConfig loadGamepadConfig(const std::string& path);

}  // namespace locoman::io
