#pragma once
/// \file
/// \brief A task of the whole-body controller as an object: it declares its rows and its Jacobian's pattern once,
/// at configure time, and every tick fills its Jacobian, its error and its reference velocity from the kinematics
/// of the controlled state.
///
/// A task asks `J v = r` with `r = feed-forward + gain * error` (v the generalised velocity, model/robot_model.hpp
/// conventions: world-aligned base velocities, rows [linear; angular]). The controller weighs the rows of every
/// enabled task of a priority level in one QP (whole_body_controller.hpp).
///
/// Lifecycle: created by a TaskRegistry from TaskSettings, configure() once (allocates, throws
/// std::invalid_argument), then update() every tick (allocation-free, noexcept). Targets are set between ticks
/// through setTarget() (tasks whose space is a vector: CoM, positions, heights, joints) or setPoseTarget()
/// (frame tasks); holdCurrent() makes the current value the target.
///
/// Adding a task type: one file src/wbc/tasks/<name>_task.cpp that derives from Task and defines a
/// `TaskTypeInfo <name>TaskType()` (its type name, its configuration keys, its factory), plus one line in
/// src/wbc/tasks/task_types.def (and the file in the wbc module's sources). The configuration readers learn the
/// type's keys from the registry (task_registry.hpp).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/model/robot_model.hpp"

namespace locoman::wbc {

/// \brief The type-specific configuration values of one task, by key (kinds declared by the task's type in its
/// TaskTypeInfo: a frame or choice is a string, a joint list a list of strings, a number a double).
class TaskParameters {
 public:
  void setString(const std::string& key, std::string value);
  void setStrings(const std::string& key, std::vector<std::string> values);
  void setNumber(const std::string& key, double value);
  void erase(const std::string& key);

  [[nodiscard]] bool has(std::string_view key) const noexcept;
  [[nodiscard]] bool empty() const noexcept { return values_.empty(); }
  [[nodiscard]] std::vector<std::string> keys() const;
  /// \brief The value of a key; throws std::invalid_argument when it is absent or of another kind.
  [[nodiscard]] const std::string& string(std::string_view key) const;
  [[nodiscard]] const std::vector<std::string>& strings(std::string_view key) const;
  [[nodiscard]] double number(std::string_view key) const;
  /// \brief The value, or `fallback` when the key is absent (throws when it is of another kind).
  [[nodiscard]] std::string string(std::string_view key, const std::string& fallback) const;
  [[nodiscard]] double number(std::string_view key, double fallback) const;

  enum class Kind { kString, kStrings, kNumber };
  /// \brief The kind of a present key (throws std::invalid_argument when it is absent).
  [[nodiscard]] Kind kind(std::string_view key) const;

 private:
  struct Value {
    Kind kind = Kind::kString;
    std::string text;
    std::vector<std::string> list;
    double number = 0.0;
  };
  const Value& get(std::string_view key, Kind kind) const;
  std::map<std::string, Value, std::less<>> values_;
};

/// \brief The configuration of one task (read by the io module, checked by the task's type).
struct TaskSettings {
  std::string name;           ///< unique, e.g. "com", "swing_left", "head"
  std::string type = "com";   ///< a registered type: com, pose, position, orientation, height, posture, ...
  std::string frame;          ///< URDF frame of the frame tasks (empty for the types that take none)
  double gain = 10.0;         ///< 1/s: r = v_ff + gain * error (gain * dt must stay below 1)
  double weight = 1.0;        ///< relative weight inside its priority level (> 0)
  int priority = 0;           ///< 0 is the highest; tasks with equal priority are weighted in one QP
  bool enabled = true;        ///< initial on/off (switchable at run time)
  TaskParameters parameters;  ///< the type's own keys (e.g. relative_to, joints)
};

/// \brief Where a task's Jacobian can be non-zero, declared once at configure time.
struct JacobianPattern {
  enum class Kind {
    /// J is rows x nv; only the listed columns (sorted, unique) can be non-zero.
    kDense,
    /// J selects velocity components: row i is the unit row of column columns[i] (one per row, unique); the
    /// controller adds such a task to its QP's diagonal and never multiplies by J.
    kSelection,
  };
  Kind kind = Kind::kDense;
  std::vector<int> columns;
};

class Task {
 public:
  virtual ~Task();
  Task(const Task&) = delete;
  Task& operator=(const Task&) = delete;

  /// \brief Configure time: resolves the frames and joints the settings name, sizes the Jacobian, error and
  /// reference and declares the pattern. Allocates; throws std::invalid_argument with the task's name.
  void configure(const model::RobotModel& model, const TaskSettings& settings);

  [[nodiscard]] const TaskSettings& settings() const noexcept { return settings_; }
  [[nodiscard]] const std::string& name() const noexcept { return settings_.name; }
  [[nodiscard]] int rows() const noexcept { return rows_; }
  [[nodiscard]] const JacobianPattern& pattern() const noexcept { return pattern_; }

  /// \brief Every tick: fills jacobian(), error() and reference() from `kin`, the kinematics of the controlled
  /// configuration q (nq) already updated. Allocation-free.
  virtual void update(const model::RobotModel& model, const model::KinematicsData& kin,
                      const Eigen::Ref<const Eigen::VectorXd>& q) noexcept = 0;

  [[nodiscard]] const Eigen::MatrixXd& jacobian() const noexcept { return J_; }   ///< rows x nv
  [[nodiscard]] const Eigen::VectorXd& error() const noexcept { return e_; }      ///< rows, target - value
  [[nodiscard]] const Eigen::VectorXd& reference() const noexcept { return r_; }  ///< rows, ff + gain * error

  /// \brief A target in the task's own vector space (rows() values) and its feed-forward velocity (rows()).
  /// False, and nothing changed, when the task has no vector target or the sizes differ. Allocation-free.
  virtual bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                         const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept;
  /// \brief A frame target (world_T_frame; linear and angular velocity in world): a pose task takes all of it, a
  /// position task the translation, an orientation task the rotation. False for the other types.
  virtual bool setPoseTarget(const Eigen::Isometry3d& world_T_frame, const Eigen::Vector3d& linear_velocity,
                             const Eigen::Vector3d& angular_velocity) noexcept;
  /// \brief The target becomes the current value at `kin` (updated at q), with zero feed-forward: the error is
  /// zero there. Allocation-free.
  virtual void holdCurrent(const model::RobotModel& model, const model::KinematicsData& kin,
                           const Eigen::Ref<const Eigen::VectorXd>& q) noexcept = 0;

 protected:
  Task() = default;
  /// \brief The type's part of configure(): check and resolve `settings` against the model, declare the pattern
  /// and return the number of rows. J_, e_, r_ are then sized (zero) by configure(); a kSelection pattern's J_ is
  /// filled there once.
  virtual int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) = 0;
  [[nodiscard]] double gain() const noexcept { return settings_.gain; }

  Eigen::MatrixXd J_;
  Eigen::VectorXd e_, r_;

 private:
  TaskSettings settings_;
  int rows_ = 0;
  JacobianPattern pattern_;
};

/// \brief The orientation error log(world_R_target * world_R_frame') as a world rotation vector (rad).
[[nodiscard]] Eigen::Vector3d orientationError(const Eigen::Matrix3d& world_R_target,
                                               const Eigen::Matrix3d& world_R_frame) noexcept;

}  // namespace locoman::wbc
