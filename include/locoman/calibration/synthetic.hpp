#pragma once
/// \file
/// \brief A synthetic operator with known segment lengths for testing the calibration: an MVN-consistent skeleton
/// (mvn_skeleton.hpp, fitted from a real recording) scaled to a stature, moving through the calibration protocol
/// (N-pose, T-pose, free motion, N-pose) whose free motion is real recordings' joint angles and pelvis attitude plus
/// a multi-sine excitation, grounded (the lower foot's origin at the ankle height), with MVN-like corruption: noise
/// on positions, orientations and joint angles, outlier bursts, heading drift and dropouts (NaN samples and frozen
/// samples). Offline, for tests and benchmarks.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "locoman/calibration/chains.hpp"
#include "locoman/calibration/mvn_skeleton.hpp"
#include "locoman/mocap/human_motion.hpp"
#include "locoman/retarget/joint_map.hpp"

namespace locoman::calibration {

struct SyntheticSubject {
  double height = 1.75;              ///< m
  double left_forearm_extra = 0.0;   ///< m added to the left forearm (elbow -> wrist)
};

struct SyntheticMotion {
  double rate = 60.0;       ///< Hz
  double npose = 3.0;       ///< s of N-pose at the start and at the end
  double tpose = 3.0;       ///< s of T-pose after the first N-pose (0: none), reached and left in 1 s
  double duration = 60.0;   ///< s of free motion
  double excitation = 1.0;  ///< multi-sine amplitude factor (0: the sources' motion only)
  bool use_sources = true;  ///< add the sources' joint-angle and pelvis-attitude changes (else N-pose + excitation)
  /// Every joint angle's deviation from the N-pose times this (the pelvis attitude too): 0.05 gives motions of a
  /// few centimetres.
  double amplitude = 1.0;
  /// Chains whose joints stay at the N-pose throughout (head: the trunk and neck; arms: T4-shoulder, shoulder,
  /// elbow, wrist; legs: hip, knee, ankle, ball of foot; the pelvis height: none of its own).
  std::array<bool, kNumChains> frozen{};
  std::uint64_t seed = 1;   ///< multi-sine phases
  /// The reference (N-)pose's joint angles: the first source sample's (or zeros) when empty. Its mapped components
  /// can be set from the robot's home posture (referencePoseFromRobot): the operator then starts in the robot's
  /// home posture, as the authors asked their operators to.
  std::optional<std::array<Eigen::Vector3d, mocap::kNumJoints>> reference;
  /// Joint-angle components that move (the others stay at the reference pose); empty: all. mappedComponents()
  /// gives those of a joint map.
  std::optional<std::array<std::array<bool, 3>, mocap::kNumJoints>> moving;
  bool pelvis_attitude = true;  ///< the sources' pelvis attitude changes (else the pelvis stays upright)
};

/// \brief The joint-angle components a joint map uses.
[[nodiscard]] std::array<std::array<bool, 3>, mocap::kNumJoints> mappedComponents(const retarget::JointMap& map);

/// \brief `nominal` with every joint-map component set so that the map gives the robot's joints `q` (nj,
/// configuration order; a sum of n terms gets q / n on each, with the term's sign).
[[nodiscard]] std::array<Eigen::Vector3d, mocap::kNumJoints> referencePoseFromRobot(
    const retarget::JointMap& map, const std::vector<std::string>& joint_names, const Eigen::VectorXd& q,
    std::array<Eigen::Vector3d, mocap::kNumJoints> nominal);

struct SyntheticCorruption {
  double position_noise = 0.0;     ///< m, per axis and segment
  double orientation_noise = 0.0;  ///< rad, per axis and segment (a small rotation in the segment frame)
  double joint_angle_noise = 0.0;  ///< rad, per component
  double outlier_share = 0.0;      ///< share of the samples inside outlier bursts
  double outlier_magnitude = 0.10; ///< m: each burst moves every segment by a constant offset, uniform in +-this
  double outlier_burst = 0.2;      ///< s, length of a burst
  double heading_drift = 0.0;      ///< rad/s about the vertical (MVN's heading drift), sign as given
  int dropouts = 0;                ///< dropouts, alternately NaN samples and a frozen stream
  double dropout_duration = 1.0;   ///< s
  std::uint64_t seed = 1;
};

struct SyntheticRecording {
  std::vector<mocap::HumanSample> samples;  ///< corrupted
  /// The same motion without noise, outliers and drift; the dropouts' samples are missing here too (NaN), so that
  /// its fit sees the same poses (what a dropout changes in the pose distribution the bootstrap measures).
  std::vector<mocap::HumanSample> clean;
  MvnSkeleton skeleton;                     ///< the subject's true model (offsets = the true segment lengths)
  int outlier_samples = 0;
  int dropout_samples = 0;
};

/// \brief The subject's skeleton: `source` scaled to the stature, the left forearm lengthened.
[[nodiscard]] MvnSkeleton subjectSkeleton(const MvnSkeleton& source, const SyntheticSubject& subject);

/// \brief Makes the recording. `sources`: recordings whose joint-angle and pelvis-attitude changes (from their first
/// sample) the free motion replays in sequence on the reference pose (looped; 1 s blends; without `reference` the
/// first sample of the first source is the reference pose); may be empty with use_sources false. \throws std::invalid_argument for bad settings or an empty source list when needed.
[[nodiscard]] SyntheticRecording synthesize(const MvnSkeleton& skeleton, const SyntheticSubject& subject,
                                            const SyntheticMotion& motion, const SyntheticCorruption& corruption,
                                            const std::vector<std::vector<mocap::HumanSample>>& sources);

}  // namespace locoman::calibration
