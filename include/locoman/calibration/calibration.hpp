#pragma once
/// \file
/// \brief Stage R: the per-chain limb-length ratios of the Cartesian retargeting, fitted with Ceres so that the
/// scaled human Cartesian deltas agree with the robot's forward kinematics of the joint-space retargeting over a
/// recording, with their uncertainty and an identifiability check. Offline code: it allocates and may throw.
///
/// ## Data (extractChainSeries)
/// The recording is replayed through the retargeter itself (retarget::Retargeter, the configured joint map, mode
/// and safety layer, ratios 1) from the latch sample `first_sample` (the N-pose; the retargeting latches the
/// operator's reference there), preceded by the mean of the samples of the first `latch_window` seconds as the
/// reference pose (a single sample's noise would be a constant error in every delta). Per sample: the unscaled
/// human deltas Delta d_H,c of each chain's own vector (Retargeter::humanDeltas(): root -> end, the roots per the
/// retargeting's chain_origin, see chains.hpp; retargeter axes: the heading frame of the latch) and the joint
/// targets q(t); the robot chain vectors d_R,c(q(t)) = FK root_c -> end_c with the base at the home posture,
/// Delta d_R,c = d_R,c(q(t)) - d_R,c(q(t0)) (the Cartesian target's trunk part cancels against the FK of the root). Samples without finite segment poses or joint angles, samples
/// identical to the previous one (a frozen stream) and samples breaking the body's rigidity (Stage H) are left
/// out, also from the reference pose's window. Both sides are the componentwise median over windows of
/// 1 / frame_rate s (robust decimation to ~10 Hz).

/// ## Problem
/// Parameters per chain c: the ratio s_c in [lower, upper], an offset b_c (3, or 1 for the pelvis height; prior 0,
/// sigma offset_sigma); optionally (joint_offsets) one constant offset per retargeted joint of the chains, dq_j
/// (prior 0, sigma joint_offset_sigma), entering linearly through the chain Jacobians at q(t). Residual per frame
/// and chain, whitened by the chain's scale sigma_c:
///     r_c(t) = [Delta d_R,c(t) + J_c(t) dq - s_c Delta d_H,c(t) - b_c] / sigma_c,
/// under a robust loss (Cauchy by default; Huber or plain least squares), and a prior (s_c - s_c^len) / prior_sigma
/// at the static length ratio of Stage H. Analytic Jacobians (-Delta d_H / sigma, -I / sigma, J_c / sigma).
/// sigma_c is estimated robustly: a first solve at `residual_sigma`, then sigma_c = 1.4826 MAD of the residual
/// components with the measured white noise taken out (scale_without_noise; at least `min_residual_sigma`), then
/// the final solve (Levenberg-Marquardt, dense QR; without joint
/// offsets each chain on its own). The loss's scale is loss_scale sqrt(dim) in whitened units.
/// Independent check: with the other parameters fixed, each ratio has the closed form
///     s_c = [sum_t w_t <Delta d_R + J dq - b, Delta d_H> / sigma_c^2 + s^len / prior_sigma^2]
///           / [sum_t w_t |Delta d_H|^2 / sigma_c^2 + 1 / prior_sigma^2],
/// w_t = rho'(|r_c(t)|^2) the loss's weight at the solution (1 for least squares). The reported ratio is the
/// solver's times the errors-in-variables factor (CalibrationSettings::errors_in_variables).
///
/// ## Uncertainty and identifiability
/// - sigma: ceres::Covariance (DENSE_SVD, null_space_rank 0: Compute() fails on rank deficiency instead of
///   returning a pseudo-inverse) of the full problem, scaled per chain by sqrt(max(1, chi2_c)), chi2_c = 2 F_c /
///   (m_c - n_c) the chain's reduced chi-square. Reported beside it (not used for the refusal): sigma_noise, a
///   sandwich whose middle is the per-frame score covariance under the measured white noise, and sigma_hac, a
///   Newey-West sandwich of the residual scores.
/// - sigma_bootstrap: moving-block bootstrap (blocks of `bootstrap_block` s: frames are autocorrelated),
///   `bootstrap_resamples` re-solves warm-started at the estimate.
/// - identifiability: the data-only problem (priors left out) through ceres::Covariance again; when it is rank
///   deficient the null directions of the data-only Jacobian (eigenvalues of J'J below
///   `min_reciprocal_condition` x the largest) are named. A ratio is `identified` unless: its motion (95th
///   percentile of |Delta d_H - median|) is under `min_motion`; it lies in a null direction of the data; its
///   posterior sigma exceeds `prior_dominated` x its prior sigma (the prior, not the data, decides it); it sits at
///   a bound (the covariance ignores bounds); or max(sigma, sigma_bootstrap) > `max_sigma` (refused). Each reason
///   is given.

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "locoman/calibration/chains.hpp"
#include "locoman/calibration/segment_lengths.hpp"
#include "locoman/mocap/human_motion.hpp"
#include "locoman/model/robot_description.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/retarget/retargeter.hpp"

namespace locoman::calibration {

enum class Loss { kCauchy, kHuber, kLeastSquares };
[[nodiscard]] const char* toString(Loss l) noexcept;
/// \brief "cauchy", "huber", "least_squares".
[[nodiscard]] bool parseLoss(const std::string& name, Loss& out) noexcept;

struct CalibrationSettings {
  // Data.
  double frame_rate = 10.0;   ///< Hz: frames after the window mean
  int first_sample = 0;       ///< latch sample (t0) index: the retargeting's reference
  double latch_window = 0.5;  ///< s from the latch sample averaged into the reference pose (0: that sample)
  double skip = 0.0;          ///< s after the latch left out of the fit
  // Problem.
  Loss loss = Loss::kCauchy;
  /// Per whitened residual component: a chain's block of dimension d has the scale loss_scale sqrt(d) (Cauchy a,
  /// Huber delta). 2.385 is Cauchy's 95 %-efficiency constant, 1.345 Huber's.
  double loss_scale = 2.385;
  double residual_sigma = 0.015;     ///< m, whitening of the first solve
  bool robust_scale = true;          ///< re-estimate each chain's sigma (1.4826 MAD) and solve again
  /// The robust scale without the measurement noise: sigma_c^2 = (1.4826 MAD)^2 - (tau_y^2 + s^2 tau_h^2), the
  /// white noise of both sides estimated from the data (ChainSeries::human_noise, robot_noise). Under a model that
  /// does not hold exactly (the two retargetings disagree) a robust ratio depends on the loss's scale; the noise
  /// would otherwise widen the scale and move the ratio towards the least-squares one.
  bool scale_without_noise = true;
  /// Errors in variables: noise tau_c on the scaled (human) side biases s_c towards 0 by about
  /// d tau^2 / mean |Delta d_H|^2 (attenuation); the corrected score removes that share of the reweighted normal
  /// equation at the solution (value = factor x the solver's ratio, see ChainEstimate::eiv_factor).
  bool errors_in_variables = true;
  double min_residual_sigma = 0.001; ///< m
  /// Samples whose joint residuals against Stage H's rigid offsets are, as an RMS over the joints, more than this
  /// times their typical size (each joint's median, at least integrity_rms) are left out (0: keep all); see
  /// extractChainSeries().
  double rigidity_factor = 2.5;
  double prior_sigma = 0.05;         ///< prior of each ratio at its static length ratio
  bool offsets = true;               ///< per-chain offsets b_c
  double offset_sigma = 0.02;        ///< m
  bool joint_offsets = false;        ///< per-joint offsets dq (linearised), an analysis option
  double joint_offset_sigma = 0.0523598775598299;  ///< rad (3 degrees)
  double lower = 0.2;                ///< bounds of the ratios
  double upper = 1.5;
  int max_iterations = 100;
  double function_tolerance = 1e-10;
  // Uncertainty and identifiability.
  double max_sigma = 0.02;             ///< a ratio with max(sigma, sigma_bootstrap) above this is refused
  double min_motion = 0.05;            ///< m: a chain moving less is refused
  double prior_dominated = 0.8;        ///< posterior sigma above this x the prior sigma: prior-dominated
  /// ceres::Covariance (DENSE_SVD): J'J with an eigenvalue ratio below this is rank deficient; the data-only
  /// problem's null directions are the eigenvectors below it.
  double min_reciprocal_condition = 1e-12;
  int bootstrap_resamples = 200;       ///< 0: no bootstrap (sigma_bootstrap = NaN)
  double bootstrap_block = 2.0;        ///< s
  std::uint64_t seed = 1;
  int threads = 2;                     ///< bootstrap worker threads
  /// Tests: Ceres compares Stage R's analytic Jacobians with numeric differences at every iteration
  /// (check_gradients; a mismatch ends the solve with FAILURE: `converged` false, the message says so).
  bool check_gradients = false;
  // Stage H and the robot's static chain lengths.
  SegmentLengthSettings segments;
  /// Robot frames whose consecutive distances at the zero configuration sum to each vector chain's length
  /// (head, left_arm, right_arm, left_leg, right_leg); see robotChainLengths().
  std::array<std::vector<std::string>, kNumChains - 1> robot_chain_frames;
  /// \brief Throws std::invalid_argument naming the field, the expected and the actual value.
  void validate() const;
};

/// \brief The robot side: model, frames, home posture (nq) and the retargeting whose joint space is calibrated.
struct CalibrationRobot {
  const model::RobotModel* model = nullptr;
  model::RobotFrames frames;
  Eigen::VectorXd q_home;
  retarget::RetargetSettings retarget;
};

/// \brief Stage R's data, one entry per frame (window).
struct ChainSeries {
  retarget::ChainOrigin chain_origin = retarget::ChainOrigin::kLimbRoot;  ///< the retargeting's: the vectors
  std::vector<double> t;  ///< s since the latch sample, mean of the window's sample times
  /// Delta d_H,c and Delta d_R,c (m); the pelvis height in component 0.
  std::array<std::vector<Eigen::Vector3d>, kNumChains> human;
  std::array<std::vector<Eigen::Vector3d>, kNumChains> robot;
  /// The chain Jacobians d(d_R,c)/dq of the retargeted joints (dim x nj), only with `joint_offsets`.
  std::array<std::vector<Eigen::MatrixXd>, kNumChains> jacobian;
  std::vector<std::string> joint_names;  ///< the robot's joints (configuration order), the Jacobians' columns
  /// The human side's noise per component (m): of one sample (robust spread of second differences of consecutive
  /// samples / sqrt(6): white noise, not the smooth motion) and of a frame (x sqrt(pi / (2 n)), n samples per
  /// frame). MVN's own output is smooth (~0.1 mm); optical or corrupted streams are not.
  std::array<double, kNumChains> human_noise_raw{};
  std::array<double, kNumChains> human_noise{};
  /// The robot side's noise per component (m, of a frame), the same estimate on Delta d_R: the joint-angle noise
  /// through the forward kinematics.
  std::array<double, kNumChains> robot_noise{};
  /// The same per frame as a covariance (m^2, first dimension() rows and columns): second differences of the
  /// samples within `noise_window` s around the frame, d2 d2' / 6 averaged, times pi / (2 n). The noise is not
  /// homogeneous: the joint-angle noise reaches the robot side through the chain Jacobian of the pose.
  std::array<std::vector<Eigen::Matrix3d>, kNumChains> human_cov;
  std::array<std::vector<Eigen::Matrix3d>, kNumChains> robot_cov;
  int samples_total = 0;    ///< samples in the recording
  int samples_used = 0;     ///< averaged into frames
  int samples_invalid = 0;  ///< non-finite or missing streams (dropouts)
  int samples_frozen = 0;   ///< identical to the previous sample (dropouts)
  int samples_nonrigid = 0; ///< segment poses breaking the body's rigidity (outliers of the pose stream)
  double rigidity_threshold = 0.0;  ///< the rigidity test's threshold (RMS of e_j / s_j; 0: no test)
  int samples_skipped = 0;  ///< before the latch or within `skip`
  [[nodiscard]] int frames() const noexcept { return static_cast<int>(t.size()); }
};

/// \brief Replays the recording through the retargeter (ratios 1) and the robot's forward kinematics. With
/// `rigid` (Stage H's offsets) and `rigidity_factor` > 0, a sample whose segment poses break the body's rigidity
/// (the RMS over the joints of e_j / s_j above rigidity_factor, e_j = |p_c - p_p - R_p o_j|, s_j = max(integrity_rms,
/// median of e_j over the recording)) is left out: its positions are not those of the body its joint angles describe (a corrupted or
/// mis-aligned pose stream).
/// \throws std::invalid_argument when the samples lack joint angles or segment positions (naming which), when
/// first_sample is out of range or no frame is left.
[[nodiscard]] ChainSeries extractChainSeries(const std::vector<mocap::HumanSample>& samples,
                                             const CalibrationRobot& robot, const CalibrationSettings& settings,
                                             const SegmentLengths* rigid = nullptr);

struct ChainEstimate {
  double value = 0.0;            ///< the ratio
  double sigma = 0.0;            ///< analytic, scaled by sqrt(max(1, chi2))
  double sigma_unscaled = 0.0;   ///< analytic, as ceres::Covariance returns it
  double sigma_chi2 = 0.0;       ///< ceres::Covariance scaled by sqrt(max(1, chi2))
  /// Sandwich with the measurement noise in the middle: bread ceres::Covariance (unscaled), middle the per-frame
  /// score's covariance under the estimated white noise of both sides (ChainSeries::human_noise, robot_noise): the
  /// spread of the ratio over recordings of the same poses with other noise.
  double sigma_noise = 0.0;
  /// Sandwich with a Newey-West (Bartlett, lag = bootstrap_block) middle from the per-frame scores (residual-based:
  /// counts the disagreement of the two retargetings as random, like the bootstrap).
  double sigma_hac = 0.0;
  double sigma_bootstrap = 0.0;  ///< NaN without the bootstrap
  double static_ratio = 0.0;     ///< robot / human chain length (Stage H), the prior mean
  /// The independent check: the closed form with the other parameters and the loss's weights at the solution
  /// (with human-side noise, the root of the 1-D stationarity condition, by bisection).
  double closed_form = 0.0;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();        ///< b_c (m), first dimension() entries
  Eigen::Vector3d offset_sigma = Eigen::Vector3d::Zero();  ///< m
  double residual_sigma = 0.0;   ///< m, the robot-side scale sigma_c (the residual's spread but the human noise)
  double human_noise = 0.0;      ///< m, the human side's frame noise tau_c (ChainSeries::human_noise)
  double eiv_factor = 1.0;       ///< the errors-in-variables correction applied to the solver's ratio
  double residual_rms = 0.0;     ///< m, RMS over the frames of |r_c| sigma_c
  double chi2 = 0.0;             ///< reduced chi-square of the chain
  double outlier_share = 0.0;    ///< frames with |r_c|^2 beyond the 99.9 % chi-square quantile
  double motion = 0.0;           ///< m, 95th percentile of |Delta d_H - median|
  double human_length = 0.0;     ///< m, Stage H
  double robot_length = 0.0;     ///< m
  bool identified = true;
  std::string reason;            ///< why not identified (empty otherwise)
  bool at_bound = false;
  bool rank_deficient = false;   ///< in a null direction of the data-only problem
  bool prior_dominated = false;
};

struct CalibrationResult {
  std::array<ChainEstimate, kNumChains> chains{};
  Eigen::Matrix<double, kNumChains, kNumChains> correlation;            ///< analytic
  Eigen::Matrix<double, kNumChains, kNumChains> bootstrap_correlation;  ///< NaN without the bootstrap
  SegmentLengths human;
  ChainSeries series;
  /// Residual norms per chain and frame (m), for the report; same frames as `series`.
  std::array<std::vector<double>, kNumChains> residual;
  std::vector<std::string> joint_offset_names;  ///< with joint_offsets: the estimated joints
  std::vector<double> joint_offsets;            ///< rad
  std::vector<double> joint_offset_sigmas;      ///< rad
  std::string data_null_space;  ///< the data-only null directions, empty when full rank
  bool covariance_ok = false;   ///< the posterior covariance was computed
  double outlier_share = 0.0;   ///< over all chains and frames
  int iterations = 0;           ///< of the final solve
  bool converged = false;
  std::string solver_message;
  int bootstrap_failures = 0;   ///< resamples whose solve failed (left out)
  double bootstrap_iterations = 0.0;  ///< mean solver iterations per resample
  Loss loss = Loss::kCauchy;
  double seconds_stage_h = 0.0, seconds_data = 0.0, seconds_solve = 0.0, seconds_covariance = 0.0,
         seconds_bootstrap = 0.0;
  [[nodiscard]] const ChainEstimate& operator[](Chain c) const { return chains[static_cast<size_t>(index(c))]; }
  /// \brief The ratios for the retargeting: identified values; others `fallback`'s.
  [[nodiscard]] retarget::LimbRatios ratios(const retarget::LimbRatios& fallback) const;
};

/// \brief Progress of calibrate(): one call per stage, with a one-line summary.
using Progress = std::function<void(const std::string& stage, const std::string& line)>;

/// \brief Stage H, then Stage R with its uncertainty and identifiability, on the samples of one recording.
/// \throws std::invalid_argument (bad settings, missing streams, too few frames; the message says what and where).
[[nodiscard]] CalibrationResult calibrate(const std::vector<mocap::HumanSample>& samples, const CalibrationRobot& robot,
                                          const CalibrationSettings& settings, const Progress& progress = {});

/// \brief Stage R alone on extracted series with given static ratios (no Stage H): what calibrate() runs after
/// Stage H. `static_ratio` are the prior means.
[[nodiscard]] CalibrationResult fitRatios(const ChainSeries& series, const std::array<double, kNumChains>& static_ratio,
                                          const CalibrationSettings& settings, const Progress& progress = {});

/// \brief Ordinary least squares of one chain (s, b) with the prior, solved directly by the normal equations
/// (Eigen): the independent reference for the least-squares Ceres solve (no bounds, no joint offsets).
struct LinearFit {
  double s = 0.0;
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
};
[[nodiscard]] LinearFit leastSquaresChain(const ChainSeries& series, Chain c, double static_ratio, double sigma,
                                          const CalibrationSettings& settings);

/// \brief How well the Cartesian targets agree with the joint targets of the retargeting over a recording: the
/// retargeter (the robot's configuration with `ratios`) replayed sample by sample; for every tracking tick the
/// distance between each Cartesian target (relative to the waist) and the forward kinematics of the joint
/// targets (base at the home posture). What a whole-body controller given both would have to reconcile.
struct TrackingError {
  /// m, per vector: head, left hand, right hand, left foot, right foot.
  std::array<double, 5> rms{};
  std::array<double, 5> max{};
  int ticks = 0;  ///< tracking ticks evaluated
  [[nodiscard]] double handsRms() const { return std::sqrt(0.5 * (rms[1] * rms[1] + rms[2] * rms[2])); }
};
[[nodiscard]] TrackingError trackingError(const std::vector<mocap::HumanSample>& samples, const CalibrationRobot& robot,
                                          const retarget::LimbRatios& ratios);

/// \brief FNV-1a 64 of a recording's bytes (a folder: its data.log files in name order; a file: itself), as
/// "fnv1a64:<16 hex digits>". \throws std::invalid_argument when nothing can be read.
[[nodiscard]] std::string recordingHash(const std::string& path);

/// \brief The source commit this library was built from (git describe --always --dirty at build time), or
/// "unknown".
[[nodiscard]] const char* buildCommit() noexcept;

}  // namespace locoman::calibration
