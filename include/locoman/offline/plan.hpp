#pragma once
/// \file
/// \brief From a motion specification to a knot plan and an initial guess.
///
/// Keyframes (the crouch, the seated posture) and the initial guess come from the project's whole-body controller
/// run kinematically (wbc::WholeBodyController at h / 4, its configuration integrated, no dynamics): stance soles
/// as its contact constraints, min-jerk references for the CoM, the swing sole and the posture between keyframes.

#include <Eigen/Core>
#include <string>

#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/offline/motion.hpp"

namespace locoman::offline {

/// \brief The home posture with its soles flat on the ground (z = sole.face_below_frame).
[[nodiscard]] Eigen::VectorXd homeOnGround(const model::RobotModel& model, const model::RobotDescription& description);

/// \brief Expands the specification: phases, contacts and sole targets per knot, swings, boundary conditions, the
/// start keyframe. Throws locoman::Error when a keyframe cannot be reached (with what, where and by how much),
/// std::invalid_argument for durations that are not whole numbers of knots.
[[nodiscard]] MotionPlan makePlan(const MotionSpec& spec, const model::RobotModel& model,
                                  const model::RobotDescription& description);

/// \brief Knot configurations (nq x knots) of the whole-body controller run kinematically along min-jerk
/// references between the plan's keyframes.
[[nodiscard]] Eigen::MatrixXd initialGuess(const MotionSpec& spec, const MotionPlan& plan,
                                           const model::RobotModel& model,
                                           const model::RobotDescription& description);

}  // namespace locoman::offline
