#pragma once
/// \file
/// \brief The independent checker of a pre-optimised trajectory: its own code path (no optimiser code), reading
/// only trajectory.csv, the URDF and the robot's sole geometry.
///
/// The continuous trajectory is the clamped cubic spline through the knots (trajectory/spline.hpp), sampled at
/// `sample_rate`; accelerations are central differences of its velocity (step 1e-5 s). At every sample:
/// - full rigid-body dynamics by DART's inverse dynamics (recursive Newton-Euler on the URDF's skeleton, angular
///   momentum included; joint damping and friction left out): the base rows are the contact wrench the environment
///   must supply;
/// - a small QP over the forces at the corners of the full sole rectangles (and the seat points) finds whether that
///   wrench is feasible with unilateral forces in friction pyramids (inscribed in the cone) at mu = friction_low,
///   and at friction_high with the joint torques of the full dynamics (tau = M a + h - J_c' f) within the URDF
///   effort limits;
/// - the ZMP of that wrench (full ZMP, on the ground z = 0) against the support polygon of the feet in contact
///   (margin), and against the file's ZMP column (the optimiser's model, angular-momentum rate neglected);
/// - joint position and velocity limits; stance-foot drift over each contact interval and the soles' height;
///   seat points on the box top while seated; self-collision distance (DART/FCL; pairs one or two joints apart and
///   pairs already closer than the threshold at the home posture excluded, the latter listed)
///   and the clearance of the bodies to the ground and the seat box, at `collision_rate`;
/// - the mass DART gives the model against the sum of the URDF's <inertial> masses (DART's default inertia for
///   massless links would make iCub 207 kg); the URDF's SHA-256 against the file's header.

#include <string>
#include <vector>

#include "locoman/model/robot_description.hpp"

namespace locoman::verify {

struct CheckSettings {
  double sample_rate = 1000.0;         ///< Hz, dynamics, limits, drift
  double collision_rate = 50.0;        ///< Hz, FCL distance queries
  double friction_low = 0.2;
  double friction_high = 0.3;
  double zmp_margin = 0.01;            ///< m, full ZMP inside the support polygon by at least this
  double zmp_model_difference = 0.01;  ///< m, |full ZMP - file ZMP| at most this
  double drift = 0.001;                ///< m, stance soles and seat points
  double drift_angle = 0.5 * 3.14159265358979323846 / 180.0;  ///< rad
  double self_collision = 0.005;       ///< m
  double clearance = 0.005;            ///< m, bodies (but the feet and, while seated, the thighs) to ground and box
  double mass_tolerance = 1e-6;        ///< relative, DART's mass against the URDF's inertial masses
  double torque_fraction = 1.0;        ///< of the URDF effort limits
  double velocity_fraction = 1.0;      ///< of the URDF velocity limits
};

/// \brief One criterion.
struct CheckItem {
  std::string name;
  double value = 0.0;
  double limit = 0.0;
  std::string relation;  ///< "<=" or ">="
  std::string unit;
  bool passed = false;
  std::string where;     ///< time and detail of the worst sample
};

struct CheckReport {
  std::string file;
  int samples = 0;
  double duration = 0.0;
  double mass = 0.0;            ///< kg, DART
  double urdf_mass = 0.0;       ///< kg, sum of the URDF's <inertial> masses
  std::vector<CheckItem> items;
  [[nodiscard]] bool passed() const noexcept;
  [[nodiscard]] const CheckItem* item(const std::string& name) const noexcept;
  [[nodiscard]] std::string text() const;      ///< one line per item, then the verdict
  [[nodiscard]] std::string failures() const;  ///< the failed items' lines
};

/// \brief Checks `csv` for the robot (its URDF and sole geometry). Throws ParseError for a malformed file,
/// ModelError for a URDF that does not load, std::invalid_argument for settings.
[[nodiscard]] CheckReport checkTrajectory(const std::string& csv, const model::RobotDescription& robot,
                                          const CheckSettings& settings);

}  // namespace locoman::verify
