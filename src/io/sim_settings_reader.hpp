#pragma once
// Private to module io: the simulator keys that the closed-loop configurations (walk.yaml's `simulation`,
// retarget.yaml's `sim`) share, read and validated in one place, and their common `fall` mapping.

#include "io/yaml_reader.hpp"
#include "locoman/sim/simulator.hpp"
#include "locoman/sim/walking.hpp"

namespace locoman::io::detail {

/// \brief Reads time_step, friction, contact_force_threshold, servo, servo_position_gain, servo_velocity_lag,
/// servo_constraint_mixing, servo_engage_height, servo_full_effort_error, servo_time_constant and servo_saturation (optional) into `s`.
void readSimulatorKeys(MapReader& m, sim::SimulatorSettings& s);

/// \brief SimulatorSettings::validate(), its error rethrown as a ConfigError at the key the message names.
void validateSimulator(const MapReader& m, const sim::SimulatorSettings& s);

/// \brief Reads the `fall` mapping (min_base_height, max_base_tilt) and finishes it.
void readFallKeys(MapReader m, sim::FallSettings& fall);

}  // namespace locoman::io::detail
