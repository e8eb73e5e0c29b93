#pragma once
/// \file
/// \brief The task types of the whole-body controller by name: each with its factory and its configuration keys.
///
/// Every task takes the common keys `type`, `gain`, `weight`, `priority` (optional, 0) and `enabled` (optional,
/// true); a type that needs a frame takes `frame`; its own keys are declared as ParameterSpecs, so the
/// configuration reader (io) reads and checks them (kind, known frame or joint, allowed choice) without knowing
/// the type. defaultTaskRegistry() holds the built-in types; a program with its own types copies it and add()s.

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/model/robot_model.hpp"
#include "locoman/wbc/task.hpp"

namespace locoman::wbc {

/// \brief What a type-specific key holds.
enum class ParameterKind {
  kFrame,      ///< a frame (URDF link) name of the robot
  kJointList,  ///< a non-empty list of distinct joint names of the robot
  kChoice,     ///< one of ParameterSpec::choices
  kNumber,     ///< a finite number
};
[[nodiscard]] const char* toString(ParameterKind kind) noexcept;

struct ParameterSpec {
  std::string key;
  ParameterKind kind = ParameterKind::kNumber;
  bool required = true;
  std::vector<std::string> choices;  ///< kChoice only; the first is the default of an optional choice
  std::string description;           ///< one line (units, meaning), shown in errors and documentation
};

struct TaskTypeInfo {
  std::string name;                  ///< the `type` value in configurations
  std::string summary;               ///< one line: what the task controls, its rows
  bool needs_frame = false;          ///< takes the common `frame` key (required then)
  /// The task spans every joint, so in a strict cascade it would freeze the levels below: it must be in the
  /// lowest priority level (posture).
  bool lowest_priority_only = false;
  std::vector<ParameterSpec> parameters;
  std::function<std::unique_ptr<Task>()> create;  ///< an unconfigured task of this type
};

/// \brief The keys every task takes, besides `frame` and its type's own.
[[nodiscard]] const std::vector<std::string>& commonTaskKeys() noexcept;

class TaskRegistry {
 public:
  /// \brief Adds a type; throws std::invalid_argument for an empty or used name, a missing factory, or a
  /// parameter that repeats a common key or another parameter.
  void add(TaskTypeInfo type);
  [[nodiscard]] const TaskTypeInfo* find(std::string_view name) const noexcept;
  /// \brief Throws std::invalid_argument "unknown task type 'x' (known types: com, pose, ...)".
  [[nodiscard]] const TaskTypeInfo& get(std::string_view name) const;
  [[nodiscard]] std::vector<std::string> names() const;
  [[nodiscard]] const std::vector<TaskTypeInfo>& types() const noexcept { return types_; }
  /// \brief The types that declare a parameter `key` (for error messages: "'relative_to' belongs to ...").
  [[nodiscard]] std::vector<std::string> typesWithParameter(std::string_view key) const;

  /// \brief Model-free checks of a task's settings against its type: known type, `frame` given exactly when the
  /// type takes one, required parameters present, no undeclared ones, each of its declared kind, choices allowed.
  /// Throws std::invalid_argument naming the task, the key, what was expected and what was found.
  void check(const TaskSettings& settings) const;
  /// \brief check(), then a task of the type configured against the model (unknown frames and joints are errors
  /// naming the closest name). Throws std::invalid_argument.
  [[nodiscard]] std::unique_ptr<Task> create(const TaskSettings& settings, const model::RobotModel& model) const;

 private:
  std::vector<TaskTypeInfo> types_;
};

/// \brief The built-in types: com, pose, position, orientation, height, posture, relative_position, joint.
[[nodiscard]] const TaskRegistry& defaultTaskRegistry();

}  // namespace locoman::wbc
