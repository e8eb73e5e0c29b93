#pragma once
/// \file
/// \brief Reader of BVH motion files (hierarchy, channels, frames), forward kinematics of the
/// hierarchy, and the conversion to HumanSample.
///
/// BVH conventions used: every joint's local transform is a translation (OFFSET, plus the position
/// channels for joints that have them) followed by the rotation channels applied in the listed
/// order, R = R_c1 R_c2 R_c3 (intrinsic, as written in the file), angles in degrees. The world
/// frame is the file's (Y up for the files here); the conversion to HumanSample changes it to Z up
/// (see toHumanSamples).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/mocap/human_motion.hpp"

namespace locoman::mocap {

/// \brief A BVH channel.
enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

/// \brief One joint of the hierarchy (End Sites are joints without channels, named "<parent>_End").
struct BvhJoint {
  std::string name;
  int parent = -1;  ///< index in BvhMotion::joints, -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< file units, in the parent's frame
  std::vector<BvhChannel> channels;
  int first_channel = 0;  ///< column of its first channel in a frame
  bool end_site = false;
  int line = 0;  ///< line of its declaration
};

/// \brief A BVH file.
struct BvhMotion {
  std::vector<BvhJoint> joints;  ///< depth-first, parents before children
  int num_channels = 0;
  double frame_time = 0.0;  ///< s
  /// frames x num_channels, as in the file (degrees, file units).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> frames;
  [[nodiscard]] int numFrames() const noexcept { return static_cast<int>(frames.rows()); }
  /// \brief Index of a joint by name, -1 if absent.
  [[nodiscard]] int find(const std::string& name) const noexcept;
};

/// \brief Reads a BVH file.
/// \throws ParseError (file, line, expected, found) on a malformed hierarchy, unknown channel,
/// wrong channel counts, a frame line with the wrong number of values, non-numeric or non-finite
/// values, or a frame count different from the "Frames:" line.
[[nodiscard]] BvhMotion readBvh(const std::filesystem::path& file);

/// \brief Parses a BVH text held in memory (what readBvh does after its size check and read; the fuzz target's
/// entry point). `file` names the source in the errors.
[[nodiscard]] BvhMotion parseBvh(std::string_view text, const std::string& file);

/// \brief Forward kinematics of one frame, in the file's world frame and units.
struct BvhPose {
  std::vector<Eigen::Vector3d>
      euler;  ///< rad, per joint, the joint's rotation channels in file order
  std::vector<Eigen::Vector3d> position;        ///< world position of each joint's origin
  std::vector<Eigen::Matrix3d> rotation;        ///< world_R_joint
  std::vector<Eigen::Matrix3d> local_rotation;  ///< parent_R_joint
};

/// \brief Computes the pose of frame `frame` (0-based) into `out` (resized on first use).
void bvhForwardKinematics(const BvhMotion& motion, int frame, BvhPose& out);

/// \brief Options of the conversion to HumanSample.
struct BvhConversion {
  double unit_to_m = 0.01;  ///< file length unit in m (cm for the Xsens and Daz-style files,
                            ///< 0.05644 for CMU ASF units)
  bool y_up = true;         ///< the file is Y up (x_mvn = z_bvh, y_mvn = x_bvh, z_mvn = y_bvh)
  int first_frame = 0;      ///< frames before it are skipped (e.g. 1 to drop an added T-pose frame)
};

/// \brief Which BVH joint feeds each MVN segment and joint (-1: none), found by name.
struct BvhMvnMap {
  std::array<int, kNumSegments> segment{};  ///< BVH joint whose frame is the MVN segment's
  std::array<int, kNumJoints> joint{};      ///< BVH joint whose local rotation is the MVN joint's
  [[nodiscard]] int segmentsMapped() const noexcept;
  [[nodiscard]] int jointsMapped() const noexcept;
};

/// \brief Maps BVH joint names to MVN segments/joints. Known namings: the Xsens MVN BVH export
/// (Hips, Chest, Chest2..4, Neck, Head, Right/LeftCollar, ...Shoulder, ...Elbow, ...Wrist, ...Hip,
/// ...Knee, ...Ankle, ...Toe), CMU MotionBuilder-style (Hips, LowerBack, Spine, Spine1, Neck1,
/// Head, Left/RightShoulder, ...Arm, ...ForeArm,
/// ...Hand, ...UpLeg, ...Leg, ...Foot, ...ToeBase) and Daz/Poser-style (hip, abdomen, chest, neck,
/// head, r/lCollar, r/lShldr, r/lForeArm, r/lHand, r/lThigh, r/lShin, r/lFoot). Names are matched
/// case-sensitively.
[[nodiscard]] BvhMvnMap mapBvhToMvn(const BvhMotion& motion);

/// \brief Converts frames to HumanSample (t = (k - first_frame) * frame_time).
///
/// Fields filled:
/// - segment_position / segment_orientation: world pose of the BVH joint mapped to each MVN
/// segment, in m and
///   in the Z-up frame; orientation = C world_R_joint C^T with C the Y-up -> Z-up axis change, so
///   it is the identity in the BVH rest pose. has_segment_poses is set only if all 23 segments are
///   mapped (the Xsens export); for other skeletons the mapped ones are filled and the others stay
///   at zero / identity.
/// - joint_angles: for each MVN joint whose parent and child segments are both mapped, the rotation
/// between the
///   two mapped BVH joints' frames (parent^T child), expressed in joint axes x back, y up, z left
///   of the Z-up segment frame and decomposed as ZXY Euler angles (z flexion, x lateral bending /
///   abduction, y axial rotation). Checked on the shared take exported both as MVNX and as BVH: the
///   segment poses agree to 2 mm and 0.1 deg, the trunk joints (jL5S1..jT9T8) agree with MVN's
///   jointAngle to 2.5 deg and the neck and head to 5 deg, but the shoulders, elbows and wrists do
///   not (MVN measures them from anatomical zero poses, e.g. arms down and forearm pronated 90 deg,
///   that a BVH file does not carry). has_joint_angles therefore stays false: use the segment
///   orientations, or these values only for the trunk.
/// - com and foot contacts: not available in BVH (flags false).
[[nodiscard]] std::vector<HumanSample> toHumanSamples(const BvhMotion& motion,
                                                      const BvhConversion& conversion = {});

/// \brief Euler angles (x, y, z) of R = Rz(z) Rx(x) Ry(y) (MVN's ZXY sequence), rad.
[[nodiscard]] Eigen::Vector3d eulerZXY(const Eigen::Matrix3d& R) noexcept;

}  // namespace locoman::mocap
