#pragma once
/// \file
/// \brief The common human-motion sample that every mocap source (recordings, MVNX, BVH, the live MVN stream)
/// produces and that retargeting consumes. Units: s, m, rad. Frames: the mocap world (z up).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string_view>

namespace locoman::mocap {

/// \brief The 23 segments of the Xsens MVN biomechanical model, in MVN's standard order (the order of the
/// segments in the network stream and in the recordings' pos/ stream).
enum class Segment : int {
  kPelvis = 0, kL5, kL3, kT12, kT8, kNeck, kHead,
  kRightShoulder, kRightUpperArm, kRightForeArm, kRightHand,
  kLeftShoulder, kLeftUpperArm, kLeftForeArm, kLeftHand,
  kRightUpperLeg, kRightLowerLeg, kRightFoot, kRightToe,
  kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kLeftToe,
};
inline constexpr int kNumSegments = 23;

/// \brief The 22 MVN joints, in MVN's standard order (the order of the recordings' jointAngles/ stream).
enum class Joint : int {
  kL5S1 = 0, kL4L3, kL1T12, kT9T8, kT1C7, kC1Head,
  kRightT4Shoulder, kRightShoulder, kRightElbow, kRightWrist,
  kLeftT4Shoulder, kLeftShoulder, kLeftElbow, kLeftWrist,
  kRightHip, kRightKnee, kRightAnkle, kRightBallFoot,
  kLeftHip, kLeftKnee, kLeftAnkle, kLeftBallFoot,
};
inline constexpr int kNumJoints = 22;

/// \brief MVN names ("Pelvis", ..., "LeftToe"; "jL5S1", ..., "jLeftBallFoot").
inline constexpr std::array<std::string_view, kNumSegments> kSegmentNames = {
    "Pelvis", "L5", "L3", "T12", "T8", "Neck", "Head",
    "RightShoulder", "RightUpperArm", "RightForeArm", "RightHand",
    "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand",
    "RightUpperLeg", "RightLowerLeg", "RightFoot", "RightToe",
    "LeftUpperLeg", "LeftLowerLeg", "LeftFoot", "LeftToe"};
inline constexpr std::array<std::string_view, kNumJoints> kJointNames = {
    "jL5S1", "jL4L3", "jL1T12", "jT9T8", "jT1C7", "jC1Head",
    "jRightT4Shoulder", "jRightShoulder", "jRightElbow", "jRightWrist",
    "jLeftT4Shoulder", "jLeftShoulder", "jLeftElbow", "jLeftWrist",
    "jRightHip", "jRightKnee", "jRightAnkle", "jRightBallFoot",
    "jLeftHip", "jLeftKnee", "jLeftAnkle", "jLeftBallFoot"};

/// \brief The parent and child segment of each MVN joint (MVN's model; the network stream's type 20 identifies
/// joints by these connection points), in joint order.
struct JointSegments {
  Segment parent;
  Segment child;
};
inline constexpr std::array<JointSegments, kNumJoints> kJointSegments = {{
    {Segment::kPelvis, Segment::kL5},
    {Segment::kL5, Segment::kL3},
    {Segment::kL3, Segment::kT12},
    {Segment::kT12, Segment::kT8},
    {Segment::kT8, Segment::kNeck},
    {Segment::kNeck, Segment::kHead},
    {Segment::kT8, Segment::kRightShoulder},
    {Segment::kRightShoulder, Segment::kRightUpperArm},
    {Segment::kRightUpperArm, Segment::kRightForeArm},
    {Segment::kRightForeArm, Segment::kRightHand},
    {Segment::kT8, Segment::kLeftShoulder},
    {Segment::kLeftShoulder, Segment::kLeftUpperArm},
    {Segment::kLeftUpperArm, Segment::kLeftForeArm},
    {Segment::kLeftForeArm, Segment::kLeftHand},
    {Segment::kPelvis, Segment::kRightUpperLeg},
    {Segment::kRightUpperLeg, Segment::kRightLowerLeg},
    {Segment::kRightLowerLeg, Segment::kRightFoot},
    {Segment::kRightFoot, Segment::kRightToe},
    {Segment::kPelvis, Segment::kLeftUpperLeg},
    {Segment::kLeftUpperLeg, Segment::kLeftLowerLeg},
    {Segment::kLeftLowerLeg, Segment::kLeftFoot},
    {Segment::kLeftFoot, Segment::kLeftToe},
}};

/// \brief One sample of the human motion. A source fills what it has and says so in the has_* flags.
struct HumanSample {
  double t = 0.0;  ///< s, from the start of the stream (or the source's own clock)

  bool has_joint_angles = false;
  /// rad; per MVN joint the three Euler components as MVN streams them (x: abduction/lateral bending,
  /// y: internal rotation/axial twist, z: flexion/extension; ZXY order).
  std::array<Eigen::Vector3d, kNumJoints> joint_angles{};

  bool has_segment_poses = false;
  std::array<Eigen::Vector3d, kNumSegments> segment_position{};       ///< m, mocap world
  std::array<Eigen::Quaterniond, kNumSegments> segment_orientation{};  ///< unit, world_R_segment

  bool has_com = false;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();  ///< m, mocap world

  bool has_foot_contacts = false;
  bool left_foot_contact = false;
  bool right_foot_contact = false;
};

}  // namespace locoman::mocap
