#pragma once
// Private: Stage R's Ceres problem (see include/locoman/calibration/calibration.hpp for the formulation). One
// instance owns its parameters, frame weights (the bootstrap's block counts), chain scales, cost and loss
// functions, and two ceres::Problems over the same blocks: the full one (data + priors + bounds) and the
// data-only one (identifiability).

#include <ceres/ceres.h>

#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "locoman/calibration/calibration.hpp"

namespace locoman::calibration {

class StageRProblem {
 public:
  StageRProblem(const ChainSeries& series, const std::array<double, kNumChains>& static_ratio,
                const CalibrationSettings& settings);
  StageRProblem(const StageRProblem&) = delete;
  StageRProblem& operator=(const StageRProblem&) = delete;
  ~StageRProblem();

  /// Ratios at the static ratios, offsets 0, scales at residual_sigma, weights 1.
  void setStart();
  [[nodiscard]] ceres::Solver::Summary solve(int max_iterations, double function_tolerance,
                                             double parameter_tolerance = 1e-12);
  /// Each chain's scale from the residuals at the current parameters: 1.4826 MAD of the components.
  void estimateScales();
  void setScales(const std::array<double, kNumChains>& s) { scale_ = s; }
  [[nodiscard]] const std::array<double, kNumChains>& scales() const { return scale_; }
  void setWeights(const std::vector<double>& w) { weight_ = w; }
  [[nodiscard]] std::vector<double> parameters() const;
  void setParameters(const std::vector<double>& p);

  [[nodiscard]] double ratio(Chain c) const { return s_[static_cast<size_t>(index(c))]; }
  [[nodiscard]] Eigen::VectorXd offset(Chain c) const;
  [[nodiscard]] double scale(Chain c) const { return scale_[static_cast<size_t>(index(c))]; }
  [[nodiscard]] double whitening(Chain c) const { return scale_[static_cast<size_t>(index(c))]; }
  /// Unwhitened residual (m) of chain c at frame t.
  [[nodiscard]] Eigen::VectorXd residual(Chain c, int t) const;
  /// The closed form of s_c with the other parameters and the loss's weights at their current values (see
  /// calibration.hpp): the minimiser of the reweighted quadratic, independent of Ceres.
  [[nodiscard]] double closedForm(Chain c) const;
  /// Errors in variables (corrected score): in the reweighted normal equations of (s_c, b_c), s's own term
  /// sum w |h|^2 holds sum w d tau^2 of human-side noise; with b_c eliminated (the Schur complement I_s) the
  /// corrected ratio is s_c I_s / (I_s - sum w d tau^2). 1 without human-side noise.
  [[nodiscard]] double correctionFactor(Chain c) const;
  /// Sandwich variances of s_c (no joint offsets): bread = the chain's block of the unscaled posterior covariance
  /// over (s_c, b_c); middle (a) the score's covariance under white noise tau_h (human side) and tau_y (robot side)
  /// per component and frame, (b) Newey-West (Bartlett weights, `lag` frames) of the per-frame scores.
  struct Sandwich {
    double var_noise = 0.0;
    double var_hac = 0.0;
  };
  [[nodiscard]] Sandwich sandwich(Chain c, const Eigen::MatrixXd& bread, int lag) const;
  /// Cost (with the loss) of the chain's data blocks.
  [[nodiscard]] double chainCost(Chain c);
  [[nodiscard]] int chainParameterCount(Chain c) const;
  [[nodiscard]] std::vector<std::string> jointOffsetNames() const;
  [[nodiscard]] std::vector<double> jointOffsets() const { return dq_; }

  struct Covariance {
    bool ok = false;
    Eigen::MatrixXd C;  // over [s (6), b (16 or 0), dq]
    int offsets_begin = 6;
    std::array<int, kNumChains> offset_index{};  // first column of b_c
    int dq_begin = 0;
    [[nodiscard]] double ratio(size_t a, size_t b) const { return C(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)); }
    [[nodiscard]] double offsetVariance(size_t c, int k) const {
      const Eigen::Index i = offset_index[c] + k;
      return C(i, i);
    }
    [[nodiscard]] double jointOffsetVariance(size_t k) const {
      const Eigen::Index i = dq_begin + static_cast<Eigen::Index>(k);
      return C(i, i);
    }
  };
  /// ceres::Covariance (DENSE_SVD, null_space_rank 0) of the full problem (with_priors) or of the data only.
  [[nodiscard]] Covariance covariance(bool with_priors);

  struct NullSpace {
    std::string description;  // empty: full rank
    std::array<bool, kNumChains> ratio_involved{};
  };
  /// The data-only problem's rank: ceres::Covariance; when it fails, the null directions of the data-only Jacobian.
  [[nodiscard]] NullSpace dataNullSpace();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  const ChainSeries& series_;
  const CalibrationSettings& settings_;
  std::array<double, kNumChains> static_ratio_;
  std::array<double, kNumChains> s_{};
  std::array<std::array<double, 3>, kNumChains> b_{};
  std::vector<double> dq_;        // one per estimated joint offset
  std::vector<int> dq_joint_;     // its robot joint index
  std::array<std::vector<int>, kNumChains> chain_dq_;  // per chain: indices into dq_
  std::array<double, kNumChains> scale_{};
  std::array<double, kNumChains> noise_{};  // human-side frame noise (errors in variables), 0 when off
  std::array<double, kNumChains> robot_noise_{};  // robot-side frame noise
  struct Normal {
    double yh = 0.0, hh = 0.0, noise = 0.0;  // reweighted, whitened normal-equation terms of s_c (prior included)
    double hh_profiled = 0.0;                // hh with the offsets b eliminated (the information about s_c)
  };
  [[nodiscard]] Normal normal(Chain c) const;
  std::vector<double> weight_;
};

}  // namespace locoman::calibration
