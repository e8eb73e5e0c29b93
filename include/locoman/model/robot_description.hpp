#pragma once
/// \file
/// \brief Everything a robot configuration says besides the URDF: frames by role, sole geometry, joint groups,
/// the home posture. Plain data, filled by locoman::io from problems/<robot>/robot.yaml.

#include <Eigen/Core>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "locoman/model/home_posture.hpp"
#include "locoman/model/robot_model.hpp"

namespace locoman::model {

/// \brief Frames by role (URDF link names).
struct RobotFrames {
  std::string left_sole;
  std::string right_sole;
  std::string left_hand;
  std::string right_hand;
  std::string head;
  std::string waist;
  std::string torso;
};

/// \brief The rectangular sole of a foot, in that foot's sole frame (x forward, y left, z up). Metres.
struct SoleGeometry {
  double length = 0.0;        ///< along x
  double width = 0.0;         ///< along y
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  ///< centre of the footprint in the left sole frame
  double face_below_frame = 0.0;  ///< the contact face lies this far below the sole frame origin
  /// \brief Centre for the given foot: the right foot mirrors y.
  [[nodiscard]] Eigen::Vector2d centreFor(bool left) const { return {centre.x(), left ? centre.y() : -centre.y()}; }
};

/// \brief A solved home posture and how it was made.
struct HomePosture {
  Eigen::VectorXd q;  ///< nq, locoman's configuration convention
  std::map<std::string, std::string> provenance;  ///< command, solver, status, residual, date, ...
};

struct RobotDescription {
  std::string source_file;     ///< the YAML this was read from
  std::string name;
  RobotModelSettings model;
  RobotFrames frames;
  std::map<std::string, std::vector<std::string>> joint_groups;
  SoleGeometry sole;
  HomePostureProblem home_problem;
  std::string home_posture_file;       ///< where the solved home posture is stored (absolute)
  std::optional<HomePosture> home;     ///< empty until solved
};

}  // namespace locoman::model
