#pragma once
/// \file
/// \brief The robot model: a URDF tree with a floating base, loaded through DART, and its kinematics.
///
/// ## Conventions (used everywhere in locoman)
/// - Configuration `q` (size `nq = 7 + nj`): `[world_p_base (3, m), world_Q_base (4, quaternion x y z w),
///   joint positions (nj, rad) in the order of RobotModelSettings::joints]`.
/// - Velocity `v` (size `nv = 6 + nj`): `[base linear velocity (3, m/s), base angular velocity (3, rad/s),
///   joint velocities (nj, rad/s)]`. Both base parts are expressed in the world frame; the linear part is the
///   velocity of the base frame's origin. So `q` integrates as `p += v_lin dt`, `R = exp(w dt) R`.
/// - Frame Jacobians are 6 x nv, world-aligned: rows `[linear velocity of the frame origin (3); angular velocity
///   (3)]`, both in world coordinates (Pinocchio's LOCAL_WORLD_ALIGNED).
/// - Poses are named `A_T_B` (pose of B in A).
///
/// ## Model / Data split
/// RobotModel is immutable after construction and may be shared between threads. KinematicsData holds the
/// preallocated results of one configuration; the functions computing it (`update`, `frameJacobian`,
/// `comJacobian`) allocate nothing and never throw.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace locoman::model {

/// \brief Index of a frame (any URDF link) in a RobotModel.
using FrameId = int;

/// \brief Limits given in configuration replace the URDF's for one joint. Units: rad, rad/s, N m.
struct JointLimitOverride {
  std::optional<double> lower;
  std::optional<double> upper;
  std::optional<double> velocity;
  std::optional<double> effort;
};

/// \brief How to build a RobotModel. Plain data: the io module fills it from YAML.
struct RobotModelSettings {
  std::string urdf_path;             ///< URDF file (absolute, or relative to the working directory)
  std::vector<std::string> joints;   ///< actuated joints in configuration order; every movable URDF joint
  std::map<std::string, JointLimitOverride> limit_overrides;  ///< by joint name
  /// URDF velocity/effort limits at or above this value are the model generator's placeholders for
  /// "no limit given" (icub-models writes 50000) and are read as +infinity.
  double placeholder_limit = 50000.0;
  /// Inertia given to links without `<inertial>` (DART would give them 1 kg each): mass in kg, and the
  /// moment of inertia `mass * I` is scaled to it.
  double massless_link_mass = 1e-9;
};

/// \brief Joint limits in configuration order. Infinite where the URDF gives none.
struct JointLimits {
  Eigen::VectorXd lower;     ///< rad
  Eigen::VectorXd upper;     ///< rad
  Eigen::VectorXd velocity;  ///< rad/s (symmetric)
  Eigen::VectorXd effort;    ///< N m (symmetric)
};

class KinematicsData;

/// \brief A floating-base robot loaded from a URDF.
class RobotModel {
 public:
  /// \brief Loads and checks the URDF. Throws ModelError (file, XML or tree problems) or UnknownNameError
  /// (a joint in `settings` that the URDF lacks or that is not movable).
  explicit RobotModel(const RobotModelSettings& settings);
  ~RobotModel();
  RobotModel(RobotModel&&) noexcept;
  RobotModel& operator=(RobotModel&&) noexcept;
  RobotModel(const RobotModel&) = delete;
  RobotModel& operator=(const RobotModel&) = delete;

  [[nodiscard]] int nq() const noexcept { return 7 + nj_; }
  [[nodiscard]] int nv() const noexcept { return 6 + nj_; }
  [[nodiscard]] int nj() const noexcept { return nj_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] const std::string& urdfPath() const noexcept { return urdf_path_; }
  [[nodiscard]] const std::string& baseLink() const noexcept;
  [[nodiscard]] const std::vector<std::string>& jointNames() const noexcept { return joint_names_; }
  /// \brief Index of a joint in configuration order (0..nj-1). Throws UnknownNameError.
  [[nodiscard]] int jointIndex(std::string_view name) const;
  [[nodiscard]] const JointLimits& limits() const noexcept { return limits_; }
  [[nodiscard]] double totalMass() const noexcept { return total_mass_; }

  [[nodiscard]] int numFrames() const noexcept;
  [[nodiscard]] bool hasFrame(std::string_view name) const noexcept;
  /// \brief Throws UnknownNameError naming the frame and a close match.
  [[nodiscard]] FrameId frameId(std::string_view name) const;
  [[nodiscard]] const std::string& frameName(FrameId id) const;

  /// \brief The configuration with the base at the world origin, identity orientation, joints at 0 clamped into
  /// their limits (like DART's initial configuration: iCub's elbows start at mid-range).
  [[nodiscard]] Eigen::VectorXd neutralConfiguration() const;
  /// \brief q with every joint at 0, limits ignored (the URDF's zero posture).
  [[nodiscard]] Eigen::VectorXd zeroConfiguration() const;

  /// \brief Preallocated data for the kinematics functions.
  [[nodiscard]] KinematicsData createData() const;

  /// \brief q (+) v dt on the configuration manifold (base: p += v dt, R = exp(w dt) R).
  void integrate(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v,
                 double dt, Eigen::Ref<Eigen::VectorXd> q_out) const noexcept;
  /// \brief The velocity v with integrate(q0, v, 1) = q1.
  void difference(const Eigen::Ref<const Eigen::VectorXd>& q0, const Eigen::Ref<const Eigen::VectorXd>& q1,
                  Eigen::Ref<Eigen::VectorXd> v_out) const noexcept;

  /// \brief Flattened kinematic tree. Internal to the kinematics algorithms; stable for tests.
  struct Tree {
    // One "segment" per movable joint plus segment 0, the floating base. Fixed joints are folded into offsets.
    std::vector<int> parent;                        ///< parent segment (-1 for the base)
    std::vector<int> joint;                         ///< configuration index of the joint (-1 for the base)
    std::vector<Eigen::Isometry3d> parent_T_joint;  ///< joint frame in the parent segment at q_j = 0
    std::vector<Eigen::Vector3d> axis;              ///< rotation axis in the joint frame (unit)
    std::vector<double> mass;                       ///< kg, all links rigidly attached to the segment
    std::vector<Eigen::Vector3d> com;               ///< centre of mass in the segment frame
    std::vector<int> frame_segment;                 ///< per frame: the segment it is attached to
    std::vector<Eigen::Isometry3d> segment_T_frame; ///< per frame: constant offset
  };
  [[nodiscard]] const Tree& tree() const noexcept { return tree_; }

  /// \brief Opaque access to the DART skeleton for locoman's own modules (sim, dynamics). Not part of the API.
  struct Impl;
  [[nodiscard]] const Impl& impl() const noexcept { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
  std::string name_;
  std::string urdf_path_;
  int nj_ = 0;
  std::vector<std::string> joint_names_;
  JointLimits limits_;
  double total_mass_ = 0.0;
  Tree tree_;
};

/// \brief Preallocated kinematics of one configuration.
class KinematicsData {
 public:
  KinematicsData() = default;
  explicit KinematicsData(const RobotModel& model);

  /// \brief Forward kinematics, centre of mass and its velocity. Allocation-free, never throws.
  /// \param q configuration (nq), \param v velocity (nv).
  void update(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
              const Eigen::Ref<const Eigen::VectorXd>& v) noexcept;

  /// \brief world_T_frame after update().
  [[nodiscard]] Eigen::Isometry3d framePose(const RobotModel& model, FrameId frame) const noexcept;
  /// \brief Writes the 6 x nv world-aligned Jacobian of `frame` into J (already sized 6 x nv).
  void frameJacobian(const RobotModel& model, FrameId frame, Eigen::Ref<Eigen::MatrixXd> J) const noexcept;
  /// \brief Writes the 3 x nv Jacobian of the centre of mass (world frame) into J (already sized 3 x nv).
  void comJacobian(const RobotModel& model, Eigen::Ref<Eigen::MatrixXd> J) const noexcept;

  [[nodiscard]] const Eigen::Vector3d& com() const noexcept { return com_; }          ///< world, m
  [[nodiscard]] const Eigen::Vector3d& comVelocity() const noexcept { return com_velocity_; }  ///< m/s
  [[nodiscard]] const Eigen::Isometry3d& segmentPose(int segment) const noexcept { return world_T_segment_[segment]; }

 private:
  std::vector<Eigen::Isometry3d> world_T_segment_;
  std::vector<Eigen::Vector3d> axis_world_;       // joint axis of each segment in world
  std::vector<Eigen::Vector3d> subtree_mc_;       // sum of m * c over the subtree (world)
  std::vector<double> subtree_mass_;
  Eigen::Vector3d com_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d com_velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace locoman::model
