#pragma once
/// \file
/// \brief The whole-body direct-collocation NLP of a MotionPlan, on the NLP side of the problem-description layer
/// (qp/nlp.hpp).
///
/// ## Variables
/// Per knot k = 0..N: x_k = [world_p_base (3, m), r (3): world_R_base = exp(r) R_ref, the optimised joints (rad)]
/// (frozen joints stay at the home posture); per knot and active contact point i: phi_ki = f_ki / (m g) (3,
/// world; the force on the robot divided by its weight). Stored as all knot configurations first, then the forces.
///
/// ## Constraints (each a ConstraintSet with an exact sparse Jacobian from the model's frame and CoM Jacobians)
/// - `newton_euler` (6 per knot): (c_{k+1} - 2 c_k + c_{k-1}) / (g h^2) + e_z - sum_i phi_ki = 0 (c'' = 0 at
///   both ends), sum_i (p_ki - c_k) x phi_ki / L = 0 (L = 0.1 m; the angular-momentum rate is neglected).
/// - `contact_pose` (6 per stance foot and knot): sole position = its target; sole z axis vertical (R02 = R12 = 0);
///   heading: R10 cos(psi) - R00 sin(psi) = 0; also at a swing's first and last knots (the foot unloaded but still
///   on its pose, so it leaves and lands between knots where it carries no load).
/// - `swing` (4 per free swing knot): flat and heading as above; clearance z >= z_ground + profile - tolerance.
/// - `seat`: each seat point stays where it sits while seated (a frame's first point in x, y, z, its second in z
///   and across the line between them); `seat_clearance`: after seat-off its z >= the seat.
/// - `friction` (4 per active point): |phi_x|, |phi_y| <= mu / sqrt(2) phi_z (linear); phi_z >= 0 (bound).
/// - `force_rate` (3 per point and consecutive knots in contact): |phi_{k+1} - phi_k| <= limit / (m g); a point's
///   first and last contact knots carry no force (bounds).
/// - `joint_velocity`: |x_{k+1,j} - x_{k,j}| <= h * fraction * URDF velocity (joints with a URDF limit).
/// - `boundary`: at rest at both ends, x_0 = x_1 = x_2 and x_{N-2} = x_{N-1} = x_N (rows; bounds when the start or
///   end configuration is fixed).
/// - `torque` (per knot, joints with a URDF effort): quasi-static tau_j = -a_j . ((C_j - M_j o_j) x g +
///   sum_{i below j} (p_i - o_j) x f_i) within fraction * effort (C_j, M_j: first moment and mass of the subtree of
///   joint j, a_j, o_j its axis and origin, all world), exact Jacobian in q and f.
/// - `start_com` (stand_up: CoM z at knot 0 <= the crouch height), `end_com` (foot_spread: final CoM xy over the
///   middle of the sole centres within a tolerance).
/// Joint position limits (URDF minus a margin) and fixed start / end configurations are variable bounds.
///
/// ## Costs (least squares, each integrated over time: residuals carry sqrt(h))
/// acceleration (second differences of x / h^2), posture (joints - home; legs weighted lower), force rate
/// (dphi / dt), force (phi), torso tilt (horizontal part of the chest's home up axis), swing tracking (sole position
/// - min-jerk reference), CoM height (stand-up motions: CoM z - min-jerk reference).

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/offline/motion.hpp"
#include "locoman/qp/nlp.hpp"

namespace locoman::offline {

/// \brief The world position of a contact point: `point` in `frame`.
struct PointDefinition {
  std::string name;
  trajectory::ContactGroup group = trajectory::ContactGroup::kLeftFoot;
  std::string frame;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

/// \brief Which constraint and cost blocks to build (tests build subsets; a reduced instance drops some DOF).
struct CollocationOptions {
  bool torque_limits = true;
  bool velocity_limits = true;
  bool force_rate_limits = true;
  /// Joints held at the home posture besides MotionSpec::frozen_joints (reduced instances: the arms).
  std::vector<std::string> extra_frozen_joints;
  /// Use only the knots [0, max_knots) of the plan (0: all). Boundary conditions at the cut are dropped.
  int max_knots = 0;
  /// At the last knot, the CoM's ground projection within `end_com_tolerance` of this point (a reduced instance's
  /// goal, e.g. part of the weight shift).
  std::optional<Eigen::Vector2d> end_com;
  double end_com_tolerance = 0.002;
};

class Collocation {
 public:
  /// \brief Builds the NLP (allocates; patterns frozen). Throws std::invalid_argument for inconsistent input.
  Collocation(const model::RobotModel& model, const model::RobotDescription& description, const MotionSpec& spec,
              const MotionPlan& plan, const CollocationOptions& options = {});
  ~Collocation();
  Collocation(const Collocation&) = delete;
  Collocation& operator=(const Collocation&) = delete;

  [[nodiscard]] qp::Nlp& nlp() noexcept;
  [[nodiscard]] int knots() const noexcept;
  [[nodiscard]] int knotVariables() const noexcept;  ///< per knot (6 + optimised joints)
  [[nodiscard]] const std::vector<PointDefinition>& points() const noexcept;
  /// \brief The optimised joints (configuration indices).
  [[nodiscard]] const std::vector<int>& optimisedJoints() const noexcept;

  /// \brief x from knot configurations (nq x K) and forces (3 P x K, N), for the initial guess.
  [[nodiscard]] Eigen::VectorXd pack(const Eigen::MatrixXd& q, const Eigen::MatrixXd& forces) const;
  /// \brief Knot configurations (nq x K) and forces (3 P x K, N; zero for inactive points) from x.
  void unpack(const Eigen::VectorXd& x, Eigen::MatrixXd& q, Eigen::MatrixXd& forces) const;
  /// \brief A static force split for configurations q (nq x K): m g shared by the active contacts, the feet
  /// by the CoM's position between them, equal among each body's points (3 P x K, N).
  [[nodiscard]] Eigen::MatrixXd staticForces(const Eigen::MatrixXd& q) const;

  /// \brief Internal (the constraint blocks in collocation.cpp share it).
  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// \brief The foot corners (4 per sole, the sole rectangle shrunk by `margin`, on the contact face) and the seat
/// points, in this order: l0..l3, r0..r3, s0...
[[nodiscard]] std::vector<PointDefinition> contactPoints(const model::RobotDescription& description, double margin,
                                                         const std::optional<SeatSpec>& seat);

}  // namespace locoman::offline
