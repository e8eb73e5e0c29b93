#pragma once
/// \file
/// \brief Stage H: the operator's segment lengths from a recording's segment positions and orientations (Ceres,
/// Huber loss), the human chain lengths, and the robot's chain lengths from its URDF; their quotient is the static
/// length ratio (the authors' definition, robot / human), the prior of Stage R (calibration.hpp).
///
/// Every MVN joint j connects a parent segment p to a child segment c; the child's origin is the joint centre and
/// is fixed in the parent's frame: p_c(t) = p_p(t) + world_R_p(t) o_j. Stage H estimates the 22 offsets o_j (3 each,
/// m, parent frame) by minimising sum_t rho(|p_c - p_p - R_p o_j|^2 / sigma^2) with Huber's rho, plus an optional
/// soft prior that the left and right offsets mirror each other (y -> -y in MVN's segment axes). Each o_j is a
/// weighted linear least-squares problem; the analytic Jacobian is -R_p / sigma.
///
/// On MVN data the offsets are constant by construction (MVN's own segment model): the residual RMS is an
/// integrity check (above `integrity_rms` the stream is not rigid: corrupted, mis-aligned, or not MVN). On BVH or
/// optical sources it is a real estimate.
///
/// Human chain lengths (m), the authors' definitions (doc/limbRatio.txt: waist-head, shoulder-wrist, hip-ankle,
/// world-waist height): head = |Pelvis->L5| / 2 + L5->L3->T12->T8->Neck->Head (from the waist, the midpoint of
/// Pelvis and L5); arm = shoulder -> elbow -> wrist (UpperArm -> ForeArm -> Hand origins); leg = hip -> knee -> ankle
/// (UpperLeg -> LowerLeg -> Foot origins); pelvis height = the waist's height above the floor (world z = 0, MVN's
/// floor) in the reference pose: the mean over the first `reference_window` seconds from `first` (the N-pose of the
/// protocol).

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "locoman/calibration/chains.hpp"
#include "locoman/mocap/human_motion.hpp"
#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"

namespace locoman::calibration {

struct SegmentLengthSettings {
  double position_sigma = 0.01;   ///< m: whitening of the offset residuals
  double huber = 2.0;             ///< Huber threshold on the whitened residual norm
  double symmetry_sigma = 0.01;   ///< m: soft left/right mirror prior on the offsets (0: none)
  double integrity_rms = 0.005;   ///< m: a joint's residual RMS above this flags a non-rigid stream
  int max_frames = 1000;          ///< frames used, evenly spread over the recording
  double reference_window = 0.5;  ///< s from the first sample: the reference pose (ankle and waist heights)
  /// Tests: Ceres compares the analytic Jacobians with numeric differences at every iteration (check_gradients;
  /// a mismatch ends the solve with FAILURE, `converged` false).
  bool check_gradients = false;
  /// \brief Throws std::invalid_argument naming the field.
  void validate() const;
};

/// \brief One MVN joint: the child segment's origin in the parent segment's frame.
struct JointOffset {
  mocap::Joint joint = mocap::Joint::kL5S1;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< m, parent segment frame
  double length = 0.0;                               ///< m, |offset|
  double length_sigma = 0.0;                         ///< m, residual RMS / sqrt(frames) (first-order)
  double residual_rms = 0.0;                         ///< m, RMS of |p_c - p_p - R_p o| over the frames
  double distance_spread = 0.0;  ///< m, standard deviation of |p_c - p_p| over the frames (0 on rigid data)
};

struct SegmentLengths {
  std::array<JointOffset, mocap::kNumJoints> joints{};
  std::array<double, kNumChains> chain_length{};  ///< m, human chains (see the file comment)
  double ankle_height_left = 0.0;                 ///< m, reference pose
  double ankle_height_right = 0.0;
  int frames_used = 0;
  double worst_residual_rms = 0.0;  ///< m
  bool rigid = true;                ///< every joint's residual RMS <= integrity_rms
  std::string message;              ///< why not rigid (joints and their RMS), empty when rigid
  int iterations = 0;
  double solve_seconds = 0.0;
  bool converged = true;       ///< every joint's solve ended in CONVERGENCE
  std::string solver_message;  ///< the first joint's Ceres message that did not, empty otherwise
};

/// \brief Stage H on the samples from index `first` (those with finite segment poses).
/// \throws std::invalid_argument when fewer than 10 samples have segment poses or the settings are bad.
[[nodiscard]] SegmentLengths estimateSegmentLengths(const std::vector<mocap::HumanSample>& samples,
                                                    const SegmentLengthSettings& settings, int first = 0);

/// \brief The robot's chain lengths (m). The five vector chains: the sum of the distances between consecutive
/// frames of `chain_frames[c]` at the zero configuration (the URDF's straight posture; iCub: arms down, legs
/// straight). The pelvis height: the waist frame's height above the lower sole at `q_home` (the posture the
/// retargeting adds its deltas to).
/// \throws UnknownNameError for an unknown frame; std::invalid_argument for a chain with fewer than 2 frames.
[[nodiscard]] std::array<double, kNumChains> robotChainLengths(
    const model::RobotModel& model, const model::RobotFrames& frames, const Eigen::VectorXd& q_home,
    const std::array<std::vector<std::string>, kNumChains - 1>& chain_frames);

}  // namespace locoman::calibration
