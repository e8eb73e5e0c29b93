#pragma once
// Private: the in-memory entry point of io::readCommands (issue 20; src/io/commands.cpp): readCommands checks the
// file's size, opens it and calls this, so the fuzz target (fuzz/gait_commands_fuzz.cpp) runs the shipped code.
// `path` names the source in the errors.
#include <istream>
#include <string>

#include "locoman/gait/footstep_planner.hpp"

namespace locoman::io {

[[nodiscard]] gait::CommandSchedule parseCommands(std::istream& in, const std::string& path);

}  // namespace locoman::io
