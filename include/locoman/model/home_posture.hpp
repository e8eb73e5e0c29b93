#pragma once
/// \file
/// \brief The walking home posture, computed as a small NLP (NLopt SLSQP) instead of being typed in.
///
/// Variables: the base pose (position, and a rotation vector r with world_R_base = exp(r) world_R_base0) and
/// every joint. Constraints (equalities): both soles flat on the ground plane z = 0, parallel and facing +x,
/// at y = +-sole_distance/2 and x = 0; the centre of mass at (com_forward_offset, 0, com_height). Bounds: the
/// joint limits shrunk by `limit_margin`. Cost: sum_j w_j (q_j - q_ref,j)^2 + w_base |r|^2, with q_ref = the
/// standing posture (joints at 0 clamped into their limits) overridden by `reference`.

#include <Eigen/Core>
#include <map>
#include <string>

#include "locoman/model/robot_model.hpp"

namespace locoman::model {

struct HomePostureProblem {
  std::string left_sole = "l_sole";
  std::string right_sole = "r_sole";
  double com_height = 0.53;          ///< m above the sole frames
  double com_forward_offset = 0.0;   ///< m, along the feet (+x) from the sole frames
  double sole_distance = 0.14;       ///< m, lateral distance between the sole frames
  /// world_R_base at the start: iCub's root frame points x backward, so a yaw of pi (rad) about z.
  double base_yaw = 0.0;
  std::map<std::string, double> reference;  ///< rad, by joint: the reference posture (else 0 clamped to limits)
  double joint_weight = 1.0;
  double base_orientation_weight = 10.0;
  double limit_margin = 0.05;  ///< rad
  double tolerance = 1e-10;    ///< constraint tolerance (m, or unit-vector components)
  int max_evaluations = 2000;
};

struct HomePostureResult {
  Eigen::VectorXd q;                    ///< nq
  bool success = false;
  std::string status;                   ///< NLopt's result name
  int evaluations = 0;
  double objective = 0.0;
  double max_constraint_violation = 0.0;
  std::string solver = "nlopt LD_SLSQP";
};

/// \brief Solves the home-posture NLP. Throws UnknownNameError for unknown frames or reference joints.
[[nodiscard]] HomePostureResult solveHomePosture(const RobotModel& model, const HomePostureProblem& problem);

/// \brief The 15 equality residuals of the problem at q (m and unit-vector components), for checks.
[[nodiscard]] Eigen::VectorXd homePostureResiduals(const RobotModel& model, const HomePostureProblem& problem,
                                                   const Eigen::VectorXd& q);

}  // namespace locoman::model
