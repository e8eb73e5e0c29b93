#pragma once
// Private: the DART side of RobotModel, shared by locoman's own modules (dynamics, sim). Not installed.

#include <dart/dynamics/Skeleton.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "locoman/model/robot_model.hpp"

namespace locoman::model {

struct RobotModel::Impl {
  dart::dynamics::SkeletonPtr skeleton;            // the loaded URDF, floating base (FreeJoint)
  std::vector<std::string> frame_names;            // one per DART BodyNode (URDF link), in DART order
  std::unordered_map<std::string, int> frame_index;
  std::vector<int> dart_dof_of_joint;              // configuration joint index -> DART DOF index (>= 6)
  std::string base_link;
};

}  // namespace locoman::model
