#pragma once
/// \file
/// \brief A pre-optimised whole-body trajectory (trajectories/<robot>/<motion>/trajectory.csv): knots at a fixed
/// interval with the configuration, its velocity, the contact forces, CoM, ZMP, the soles' poses, contacts and
/// phase; the header (comment lines) says what the columns refer to. Read and written here; the online player
/// (player.hpp) and the independent checker read it, the optimiser writes it. This library links neither DART nor
/// Ipopt nor NLopt.
///
/// ## File layout (schema 1)
/// Comment lines `# key: value` first (in this order; all required):
///   `locoman_trajectory` (schema version), `motion`, `robot`, `urdf_sha256`, `spec_sha256`, `knot_interval` (s),
///   `friction` (the optimiser's mu), `left_sole_frame`, `right_sole_frame`, `joints` (configuration order, space
///   separated), `phases` (names by index, space separated), `contact_points` (count), then one line per point
///   `contact_point: <name> <group> <frame> <x> <y> <z>` (the point in that frame, m; group left_foot, right_foot
///   or seat), then `seat_box: none` or `seat_box: <cx> <cy> <cz> <sx> <sy> <sz>` (world centre and size, m; its
///   top face is the seat).
/// Then the CSV header row and one row per knot:
///   `t` (s), `phase` (index), `phase_name`, `left_contact`, `right_contact`, `seat_contact` (0/1),
///   `base_x, base_y, base_z, base_qx, base_qy, base_qz, base_qw` (world_T_base: m, unit quaternion x y z w),
///   `q_<joint>` per joint (rad),
///   `v_base_x, v_base_y, v_base_z` (m/s, world), `v_base_wx, v_base_wy, v_base_wz` (rad/s, world), `v_<joint>`,
///   `com_x, com_y, com_z` (m, world), `com_vx, com_vy, com_vz` (m/s),
///   `zmp_x, zmp_y` (m, world: the centre of pressure of the contact forces on the ground, z = 0; the seat's
///   forces are left out),
///   `left_sole_x, left_sole_y, left_sole_z, left_sole_qx, left_sole_qy, left_sole_qz, left_sole_qw` (world_T_sole),
///   the same for `right_sole_`,
///   `f_<point>_x, f_<point>_y, f_<point>_z` per contact point (N, world; the force the environment exerts on the
///   robot; 0 when the point is not in contact).
/// Velocities are the derivatives of the clamped cubic splines (zero end velocity) through the knot values
/// (ConfigurationSpline), so the file and the player agree at the knots.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <istream>
#include <optional>
#include <string>
#include <vector>

namespace locoman::trajectory {

inline constexpr int kSchemaVersion = 1;

/// \brief Which body a contact point belongs to.
enum class ContactGroup { kLeftFoot, kRightFoot, kSeat };
[[nodiscard]] const char* toString(ContactGroup group) noexcept;

struct ContactPoint {
  std::string name;        ///< unique, used in the force column names (e.g. "l0")
  ContactGroup group = ContactGroup::kLeftFoot;
  std::string frame;       ///< URDF frame the point is fixed in
  Eigen::Vector3d point = Eigen::Vector3d::Zero();  ///< in that frame, m
};

/// \brief The box the robot sits on (world, axis-aligned). Its top face (z = centre.z + size.z / 2) is the seat.
struct SeatBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d size = Eigen::Vector3d::Zero();
  [[nodiscard]] double top() const noexcept { return centre.z() + 0.5 * size.z(); }
};

struct TrajectoryHeader {
  std::string motion;
  std::string robot;
  std::string urdf_sha256;
  std::string spec_sha256;
  double knot_interval = 0.04;
  double friction = 0.3;
  std::string left_sole_frame;
  std::string right_sole_frame;
  std::vector<std::string> joints;
  std::vector<std::string> phases;
  std::vector<ContactPoint> contact_points;
  std::optional<SeatBox> seat_box;
};

/// \brief The knots, column-major by knot (one column per knot).
struct Trajectory {
  TrajectoryHeader header;
  Eigen::VectorXd t;                  ///< K, s
  std::vector<int> phase;             ///< K, index into header.phases
  std::vector<std::array<bool, 3>> contact;  ///< K: left foot, right foot, seat
  Eigen::MatrixXd q;                  ///< nq x K (nq = 7 + joints)
  Eigen::MatrixXd v;                  ///< nv x K
  Eigen::MatrixXd com;                ///< 3 x K
  Eigen::MatrixXd com_velocity;       ///< 3 x K
  Eigen::MatrixXd zmp;                ///< 2 x K
  Eigen::MatrixXd left_sole;          ///< 7 x K: position, quaternion x y z w
  Eigen::MatrixXd right_sole;         ///< 7 x K
  Eigen::MatrixXd forces;             ///< 3 P x K (P contact points, in header order)

  [[nodiscard]] int knots() const noexcept { return static_cast<int>(t.size()); }
  [[nodiscard]] int nq() const noexcept { return 7 + static_cast<int>(header.joints.size()); }
  [[nodiscard]] int nv() const noexcept { return 6 + static_cast<int>(header.joints.size()); }
  /// \brief Allocates every matrix for K knots (values zero).
  void resize(int knots);
  /// \brief Checks sizes, finiteness, unit quaternions, increasing uniform times, phase indices, contact point
  /// names. Returns an empty string when valid, else what is wrong and where (knot index).
  [[nodiscard]] std::string check() const;
};

/// \brief The CSV column names for a header (in file order).
[[nodiscard]] std::vector<std::string> columnNames(const TrajectoryHeader& header);

/// \brief Writes the file (throws locoman::Error when it cannot be written; std::invalid_argument when check()
/// fails).
void writeTrajectoryCsv(const std::string& path, const Trajectory& trajectory);
/// \brief Reads a file strictly: every header key, every column in its place, finite numbers, a known phase
/// index. Throws locoman::ParseError with the line.
[[nodiscard]] Trajectory readTrajectoryCsv(const std::string& path);

/// \brief Parses a trajectory file's text from a stream (readTrajectoryCsv after its size check; the fuzz target's
/// entry point). `path` names the source in the errors.
[[nodiscard]] Trajectory parseTrajectoryCsv(std::istream& in, const std::string& path);

}  // namespace locoman::trajectory
