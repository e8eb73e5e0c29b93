#pragma once
// Private to module experiment: the readers of configuration sections that more than one closed-loop configuration
// has (the low-level mode's stabiliser, support rule and CoM keys; the simulation's scene).

#include "io/yaml_reader.hpp"
#include "locoman/control/settings.hpp"
#include "locoman/sim/simulator.hpp"

namespace locoman::io::detail {

/// \brief The low-level stabiliser section (com_height, gravity, variable, constraint, regularisation, ...); returns
/// the footprint margin (`foot_margin`). Finishes the mapping.
double readLowLevelStabilizer(MapReader m, control::LowLevelSettings& s);
/// \brief The support section (source, lift_height, ...). Finishes the mapping.
void readSupport(MapReader m, control::SupportSettings& s);
/// \brief The com section (height_from_waist, height_offset, offset_limit; optional height_rate_limit, max_drop).
/// Finishes the mapping.
void readLowLevelCom(MapReader m, control::LowLevelSettings& s);
/// \brief The optional scene keys of a simulation section: objects (a list of {name, size [3], mass, position [3],
/// rpy [3] (optional), friction (optional)}), grasp_links, grasp_effort_scale, grasp_friction, grasp_weld.
void readScene(MapReader& m, sim::SimulatorSettings& s, const model::RobotModel& model);

}  // namespace locoman::io::detail
