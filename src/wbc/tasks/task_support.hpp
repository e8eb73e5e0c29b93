#pragma once
// Private helpers of the task types (src/wbc/tasks/*_task.cpp): names resolved against the model with a close
// match in the error, and the Jacobian columns a frame's kinematic chain can reach.

#include <initializer_list>
#include <string>
#include <vector>

#include "locoman/model/robot_model.hpp"
#include "locoman/wbc/task.hpp"

namespace locoman::wbc::detail {

/// \brief The frame's id; throws std::invalid_argument "unknown frame 'x' (did you mean 'y'?)" (`what`: the key).
[[nodiscard]] model::FrameId resolveFrame(const model::RobotModel& model, const std::string& name,
                                          const std::string& what = "frame");
/// \brief Configuration indices (0..nj-1, sorted) of the joints between the floating base and `frame`.
[[nodiscard]] std::vector<int> chainJoints(const model::RobotModel& model, model::FrameId frame);
/// \brief Sorted columns: the base columns given, then 6 + each joint index.
[[nodiscard]] std::vector<int> patternColumns(std::initializer_list<int> base, const std::vector<int>& joints);

/// \brief Reads a frame's 6 x nv world-aligned Jacobian and its pose (the work every frame task shares).
inline Eigen::Isometry3d frameJacobianAndPose(const model::RobotModel& model, const model::KinematicsData& kin,
                                              model::FrameId frame, Eigen::Ref<Eigen::MatrixXd> J6) noexcept {
  kin.frameJacobian(model, frame, J6);
  return kin.framePose(model, frame);
}

}  // namespace locoman::wbc::detail
