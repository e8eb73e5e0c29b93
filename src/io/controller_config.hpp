#pragma once
// Private to module io: the one schema of the whole-body controller and its tasks, shared by every configuration
// that runs it (walk.yaml, retarget.yaml: their `controller` mapping). The task types' own keys come from the
// wbc::TaskRegistry, so a new task type needs no change here.
//
//   controller:
//     dt: 0.01                      # s
//     contact_gain: 10.0            # 1/s
//     regularization: 1.0e-6
//     hierarchy_tolerance: 1.0e-6
//     joint_limit_margin: 0.02      # rad
//     default_velocity_limit: 3.0   # rad/s
//     default_effort_limit: 40.0    # N m
//     torque_activation: 0.85
//     max_torque_rows: 6
//     contact_moment_arm: 0.01      # optional, m
//     solver: active_set
//     tasks:                        # name: {type, frame (frame types), gain, weight, priority (optional, 0),
//       com: {type: com, gain: 10.0, weight: 10.0}        #   enabled (optional, true), the type's own keys}
//       box: {type: relative_position, frame: r_hand_dh_frame, relative_to: l_hand_dh_frame, gain: 5.0, weight: 1.0}

#include <string>

#include "io/yaml_reader.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/wbc/task_registry.hpp"
#include "locoman/wbc/whole_body_controller.hpp"

namespace locoman::io::detail {

/// \brief Reads and finishes a `controller` mapping; frames and joints are checked against `model`, each task by
/// its type (registry), every error a ConfigError at the file, line and key. The foot frames and gravity are left
/// at their defaults: the caller sets them from the robot and the gait.
[[nodiscard]] wbc::ControllerSettings readControllerSettings(
    MapReader m, const model::RobotModel& model, const wbc::TaskRegistry& registry = wbc::defaultTaskRegistry());

/// \brief The settings in the same schema (the effective configuration), every line indented by `indent`.
[[nodiscard]] std::string controllerSettingsYaml(const wbc::ControllerSettings& s, const std::string& indent);

}  // namespace locoman::io::detail
