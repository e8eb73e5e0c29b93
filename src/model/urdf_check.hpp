#pragma once
// Private: structural checks of a URDF file before DART sees it, so that errors name the file and line.
#include <string>

namespace locoman::model {

/// Throws ModelError for: a missing or unreadable file, malformed XML (with line), no <robot> root, links or
/// joints without names, duplicated names, a joint whose parent or child link does not exist, a link with two
/// parents, not exactly one root link, and joint types locoman's kinematics does not support (prismatic,
/// planar, floating). Returns the name of the root link.
std::string checkUrdfStructure(const std::string& path);

}  // namespace locoman::model
