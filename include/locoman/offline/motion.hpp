#pragma once
/// \file
/// \brief Motion specifications (problems/<robot>/motions/*.yaml, read by locoman::io::loadMotionSpec) and their
/// expansion into a knot plan: phases, contacts per knot, the sole pose each contact holds, swings, boundary
/// conditions. Plain data; the collocation NLP (collocation.hpp) is built from a MotionPlan.
///
/// Motions (`motion:` key):
///   - `foot_spread`: from the home stance, double-support shift onto the other foot, single-support lift-move-place
///     of the `side` foot by `spread_distance` outward, double-support re-centre, hold.
///   - `return_home`: from a stance with the `side` foot spread by `spread_distance`, the same phases back to the
///     home stance, ending in the home posture.
///   - `stand_up`: from a static deep crouch (CoM `crouch_depth` below the home CoM height, both feet at the home
///     stance) to the home posture.
///   - `sit_to_stand`: from sitting on a box (seat contacts under the thighs) to the home posture; the seat contacts
///     are released at the start of the `rise` phase (seat-off).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "locoman/qp/nlp.hpp"
#include "locoman/trajectory/trajectory.hpp"

namespace locoman::offline {

enum class MotionKind { kFootSpread, kReturnHome, kStandUp, kSitToStand };
[[nodiscard]] const char* toString(MotionKind kind) noexcept;
/// \brief The phase names of each motion, in order (the keys of the specification's `phases` map).
[[nodiscard]] std::vector<std::string> phaseNames(MotionKind kind);

/// \brief A seat contact point: a point fixed in a robot frame (URDF link) that rests on the seat.
struct SeatPoint {
  std::string frame;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< in that frame, m
};

struct SeatSpec {
  trajectory::SeatBox box;          ///< world; its top face is the seat
  std::vector<SeatPoint> points;    ///< the seat contacts (each point rests on the top face while seated)
  std::map<std::string, double> posture;  ///< joint targets (rad) of the seated keyframe; the others stay at home
};

/// \brief Cost weights (dimensionless residuals, see collocation.hpp).
struct MotionWeights {
  double acceleration = 1e-3;   ///< |second differences of the knot variables|^2 / h^4, integrated
  double posture = 1e-1;        ///< |joints - home|^2 per joint group weight, integrated
  double posture_legs = 1e-2;   ///< group weight of the leg joints (arms and torso: 1)
  double force_rate = 1e-4;     ///< |df/dt / (m g)|^2 integrated
  double force = 1e-3;          ///< |f / (m g)|^2 integrated (spreads the load, bounds internal forces)
  double torso_tilt = 1.0;      ///< |horizontal part of the chest's up axis|^2 integrated
  double swing = 10.0;          ///< |swing sole - min-jerk reference|^2 integrated
  double com_height = 10.0;     ///< stand-up motions: |CoM z - min-jerk reference|^2 integrated
};

/// \brief A motion specification as read from YAML (all values SI, radians).
struct MotionSpec {
  std::string source_file;
  std::string name;
  std::string robot_file;            ///< resolved path of the robot specification
  MotionKind kind = MotionKind::kFootSpread;
  bool left = true;                  ///< foot_spread / return_home: the left foot moves (`side: left`)
  double spread_distance = 0.06;     ///< m, outward (foot_spread) or the spread returned from (return_home)
  double crouch_depth = 0.17;        ///< m, stand_up: CoM below the home CoM height at the start (>= 0.15)
  std::optional<SeatSpec> seat;      ///< sit_to_stand
  double knot_interval = 0.04;       ///< s
  std::vector<std::pair<std::string, double>> phases;  ///< (name, duration s) in order
  double swing_height = 0.03;        ///< m, apex of the clearance profile
  double swing_clearance_tolerance = 0.005;  ///< m below the profile allowed
  double friction = 0.3;             ///< mu of the pyramids (inscribed: |f_t,x|, |f_t,y| <= mu / sqrt(2) f_n)
  double contact_margin = 0.015;     ///< m, the corner forces act at the sole rectangle shrunk by this
  double min_normal_force = 2.5;     ///< N per corner in double support away from lift-off and touch-down
  double force_rate_limit = 40.0;    ///< N per knot and component
  double position_margin = 0.0524;   ///< rad kept from the URDF joint limits (3 degrees)
  double velocity_fraction = 0.5;    ///< of the URDF velocity limits
  double torque_fraction = 0.8;      ///< of the URDF effort limits (quasi-static torques)
  double com_tolerance = 0.005;      ///< m, final CoM over the middle of the feet (foot_spread)
  std::vector<std::string> frozen_joints;  ///< held at the home posture (not optimised)
  MotionWeights weights;
  qp::IpoptOptions solver;
};

/// \brief One swing: a foot out of contact on knots [first, last], lifted from lift_pose at first - 1 and
/// placed at land_pose at last + 1.
struct SwingPlan {
  int side = 0;  ///< 0 left, 1 right
  int first = 0, last = 0;
  Eigen::Isometry3d lift_pose = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d land_pose = Eigen::Isometry3d::Identity();
  double height = 0.03;
};

/// \brief The expanded problem: knots 0..N at t_k = k h.
struct MotionPlan {
  MotionKind kind = MotionKind::kFootSpread;
  std::string name;
  double h = 0.04;
  int knots = 0;                                   ///< N + 1
  std::vector<std::string> phase_names;
  std::vector<int> phase_of_knot;                  ///< knots
  std::vector<std::array<bool, 3>> contact;        ///< knots: left foot, right foot, seat
  std::vector<std::array<Eigen::Isometry3d, 2>> sole_target;  ///< knots: world_T_sole held in contact
  std::vector<SwingPlan> swings;
  /// Lift-off / touch-down knots per foot: a corner's force at the last contact knot before a swing and at the
  /// first one after is bounded by the force-rate limit.
  std::vector<std::array<bool, 2>> transition;     ///< knots: foot within min_force_window of a transition
  Eigen::VectorXd q_start;                         ///< nq: the start configuration (fixed unless start_free)
  bool start_free = false;                         ///< stand_up: q_0 is optimised (static, CoM low enough)
  double start_com_max_height = 0.0;               ///< stand_up: CoM z at knot 0 <= this
  Eigen::VectorXd q_end;                           ///< nq: the end configuration when end_fixed
  bool end_fixed = false;                          ///< q_N = q_end (return_home, stand_up, sit_to_stand)
  bool end_com_centred = false;                    ///< foot_spread: CoM xy over the middle of the sole centres
  Eigen::VectorXd q_home;                          ///< nq, the home posture on the ground (posture cost)
  std::vector<Eigen::Vector3d> seat_targets;       ///< world positions of the seat points while seated
  int seat_off_knot = -1;                          ///< first knot without seat contact
  double com_rise_start = 0.0, com_rise_end = 0.0; ///< stand-up motions: CoM z of the min-jerk reference
  int rise_first = 0, rise_last = 0;               ///< knots of the rise phase
  std::optional<SeatSpec> seat;
};

/// \brief min-jerk s(u) = 10u^3 - 15u^4 + 6u^5 on [0, 1] (clamped) and its derivative ds/du.
[[nodiscard]] double minJerk(double u) noexcept;
[[nodiscard]] double minJerkRate(double u) noexcept;
/// \brief The swing height profile 64 H s^3 (1-s)^3 (apex H at s = 1/2), s in [0, 1].
[[nodiscard]] double swingProfile(double height, double s) noexcept;

}  // namespace locoman::offline
