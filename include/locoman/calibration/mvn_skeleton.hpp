#pragma once
/// \file
/// \brief Xsens MVN's kinematic model as the recordings show it, fitted from one recording: per MVN joint the child
/// segment's origin in the parent segment's frame, and the joint-angle convention
///     world_R_p^T world_R_c = A_p E(theta) A_c^T,   E = Rz(sz theta_z) Rx(sx theta_x) Ry(sy theta_y)
/// (MVN's ZXY Euler sequence on the three streamed components; A_p, A_c constant per joint: the pose stream's
/// segment frames are not the anatomical frames of the joint angles, e.g. the arm segments' frames are aligned
/// with the T-pose while the joint angles are zero in the N-pose). Forward kinematics of that model makes an MVN-
/// consistent synthetic operator (synthetic.hpp) whose joint angles, segment poses and the authors' joint map relate
/// as in real data.
///
/// The fit: offsets by Stage H (segment_lengths.hpp); A_p, A_c by Levenberg-Marquardt on SO(3) x SO(3) of
/// sum_k |R_k - A_p E_k A_c^T|_F^2, started from the 24 cube rotations for A_c (with the best A_p by orthogonal
/// Procrustes) for the two sign classes (+,+,+) and (-,-,-) (other sign patterns are these conjugated by 180
/// degree rotations, absorbed into A_p, A_c). On the shared recordings the fit reproduces the relative
/// orientations within 0.13 degrees RMS on the recording it is fitted from and on another one
/// (tests/unit/calibration/mvn_skeleton_test.cpp): MVN's ZXY convention holds.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "locoman/mocap/human_motion.hpp"

namespace locoman::calibration {

struct MvnJointModel {
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< m, child origin in the parent segment frame
  Eigen::Matrix3d A_parent = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d A_child = Eigen::Matrix3d::Identity();
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();  ///< signs of theta x, y, z in E
  double fit_rms = 0.0;                            ///< rad, RMS rotation angle of the fit's error
};

struct MvnSkeleton {
  std::array<MvnJointModel, mocap::kNumJoints> joints{};
  double ankle_height = 0.08;  ///< m, the feet's origins above the floor in the reference pose
  double height = 1.75;        ///< m, the stature (Head origin height in the reference pose / 0.87)

  /// \brief E(theta) of joint j.
  [[nodiscard]] Eigen::Matrix3d jointRotation(int j, const Eigen::Vector3d& theta) const;
  /// \brief Segment poses from the pelvis pose and the 22 joint angles (rad). Sets has_segment_poses and the
  /// joint angles (has_joint_angles); the CoM is left out.
  void forward(const Eigen::Vector3d& world_p_pelvis, const Eigen::Quaterniond& world_Q_pelvis,
               const std::array<Eigen::Vector3d, mocap::kNumJoints>& theta, mocap::HumanSample& out) const;
  /// \brief Every offset and the ankle height times k (a subject of height k x height).
  [[nodiscard]] MvnSkeleton scaled(double k) const;
};

/// \brief Fits the model from a recording with joint angles and segment poses on one time base (at most
/// `max_frames` samples, evenly spread). \throws std::invalid_argument when fewer than 20 samples have both.
[[nodiscard]] MvnSkeleton fitMvnSkeleton(const std::vector<mocap::HumanSample>& samples, int max_frames = 400);

/// \brief The RMS rotation angle (rad) between the model's relative rotation A_p E(theta) A_c^T and the
/// recording's world_R_p^T world_R_c for joint j over the samples with both streams.
[[nodiscard]] double jointModelError(const MvnSkeleton& skeleton, int joint,
                                     const std::vector<mocap::HumanSample>& samples);

}  // namespace locoman::calibration
