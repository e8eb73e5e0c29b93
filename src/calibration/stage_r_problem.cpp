#include "calibration/stage_r_problem.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

namespace locoman::calibration {
namespace {

// r = [d_R + J dq - s d_H - b] / sigma over the first `dim` components. Parameter blocks: s (1), b (dim, when
// offsets), then one block of size 1 per joint offset in `columns`. sigma is read at each evaluation (the robust
// scale is re-estimated between solves).
class ChainCost final : public ceres::CostFunction {
 public:
  ChainCost(const Eigen::Vector3d& human, const Eigen::Vector3d& robot, const Eigen::MatrixXd* jacobian,
            std::vector<int> columns, int dim, bool offsets, const double* scale)
      : human_(human), robot_(robot), jacobian_(jacobian), columns_(std::move(columns)), dim_(dim),
        offsets_(offsets), scale_(scale) {
    set_num_residuals(dim);
    mutable_parameter_block_sizes()->push_back(1);
    if (offsets) mutable_parameter_block_sizes()->push_back(dim);
    for (size_t k = 0; k < columns_.size(); ++k) mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    const double inv = 1.0 / *scale_;
    const double s = p[0][0];
    const int first_dq = offsets_ ? 2 : 1;
    for (int k = 0; k < dim_; ++k) {
      double r = robot_[k] - s * human_[k];
      if (offsets_) r -= p[1][k];
      for (size_t m = 0; m < columns_.size(); ++m) r += (*jacobian_)(k, columns_[m]) * p[first_dq + static_cast<int>(m)][0];
      residuals[k] = inv * r;
    }
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      for (int k = 0; k < dim_; ++k) jacobians[0][k] = -inv * human_[k];
    }
    if (offsets_ && jacobians[1] != nullptr) {
      for (int k = 0; k < dim_ * dim_; ++k) jacobians[1][k] = 0.0;
      for (int k = 0; k < dim_; ++k) jacobians[1][k * dim_ + k] = -inv;
    }
    for (size_t m = 0; m < columns_.size(); ++m) {
      double* J = jacobians[first_dq + static_cast<int>(m)];
      if (J == nullptr) continue;
      for (int k = 0; k < dim_; ++k) J[k] = inv * (*jacobian_)(k, columns_[m]);
    }
    return true;
  }

 private:
  Eigen::Vector3d human_, robot_;
  const Eigen::MatrixXd* jacobian_;
  std::vector<int> columns_;
  int dim_;
  bool offsets_;
  const double* scale_;
};

// r = (x - mean) / sigma.
class PriorCost final : public ceres::CostFunction {
 public:
  PriorCost(int dim, double mean, double sigma) : dim_(dim), mean_(mean), inv_(1.0 / sigma) {
    set_num_residuals(dim);
    mutable_parameter_block_sizes()->push_back(dim);
  }
  bool Evaluate(double const* const* p, double* residuals, double** jacobians) const override {
    for (int k = 0; k < dim_; ++k) residuals[k] = inv_ * (p[0][k] - mean_);
    if (jacobians != nullptr && jacobians[0] != nullptr) {
      for (int k = 0; k < dim_ * dim_; ++k) jacobians[0][k] = 0.0;
      for (int k = 0; k < dim_; ++k) jacobians[0][k * dim_ + k] = inv_;
    }
    return true;
  }

 private:
  int dim_;
  double mean_;
  double inv_;
};

// The frame's weight (bootstrap multiplicity) times the robust loss (none: least squares).
class WeightedLoss final : public ceres::LossFunction {
 public:
  WeightedLoss(const ceres::LossFunction* inner, const double* weight) : inner_(inner), weight_(weight) {}
  void Evaluate(double sq, double rho[3]) const override {
    if (inner_ != nullptr) {
      inner_->Evaluate(sq, rho);
    } else {
      rho[0] = sq;
      rho[1] = 1.0;
      rho[2] = 0.0;
    }
    const double w = *weight_;
    rho[0] *= w;
    rho[1] *= w;
    rho[2] *= w;
  }

 private:
  const ceres::LossFunction* inner_;
  const double* weight_;
};

// rho'(s) of the inner loss.
double lossWeight(Loss loss, double a, double sq) {
  switch (loss) {
    case Loss::kCauchy:
      return 1.0 / (1.0 + sq / (a * a));
    case Loss::kHuber:
      return sq <= a * a ? 1.0 : a / std::sqrt(sq);
    case Loss::kLeastSquares:
      return 1.0;
  }
  return 1.0;
}

}  // namespace

struct StageRProblem::Impl {
  std::unique_ptr<ceres::LossFunction> inner1, inner3;  // for blocks of dimension 1 and 3
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  std::vector<std::unique_ptr<ceres::LossFunction>> losses;
  std::unique_ptr<ceres::Problem> full;
  std::unique_ptr<ceres::Problem> data;
  // Without joint offsets the chains are independent: each is solved on its own (a stubborn chain, e.g. one at a
  // bound, does not hold back the others' convergence test, and each linear solve is 4 x 4).
  std::array<std::unique_ptr<ceres::Problem>, kNumChains> chain;
  std::array<std::vector<ceres::ResidualBlockId>, kNumChains> full_blocks;
  std::vector<ceres::ResidualBlockId> data_blocks;
  std::vector<double*> blocks;           // [s (6), b (6, with offsets), dq] in covariance order
  std::vector<std::string> block_names;  // one per scalar
  std::vector<int> block_sizes;
};

StageRProblem::StageRProblem(const ChainSeries& series, const std::array<double, kNumChains>& static_ratio,
                             const CalibrationSettings& settings)
    : impl_(std::make_unique<Impl>()), series_(series), settings_(settings), static_ratio_(static_ratio) {
  const int N = series.frames();
  weight_.assign(static_cast<size_t>(N), 1.0);
  // The human-side noise enters the corrected score (correctionFactor()), not the cost.
  for (int c = 0; c < kNumChains; ++c) {
    noise_[static_cast<size_t>(c)] = settings.errors_in_variables ? series.human_noise[static_cast<size_t>(c)] : 0.0;
    robot_noise_[static_cast<size_t>(c)] = series.robot_noise[static_cast<size_t>(c)];
  }
  const int nj = static_cast<int>(series.joint_names.size());
  // Joint offsets: the joints whose column is non-zero in some chain and frame.
  if (settings.joint_offsets) {
    std::vector<int> map(static_cast<size_t>(nj), -1);
    for (int c = 0; c < kNumChains; ++c) {
      const auto& Js = series.jacobian[static_cast<size_t>(c)];
      std::vector<bool> used(static_cast<size_t>(nj), false);
      for (const auto& J : Js) {
        for (int j = 0; j < nj && j < J.cols(); ++j) {
          if (J.col(j).lpNorm<Eigen::Infinity>() > 0.0) used[static_cast<size_t>(j)] = true;
        }
      }
      for (int j = 0; j < nj; ++j) {
        if (!used[static_cast<size_t>(j)]) continue;
        if (map[static_cast<size_t>(j)] < 0) {
          map[static_cast<size_t>(j)] = static_cast<int>(dq_joint_.size());
          dq_joint_.push_back(j);
        }
      }
    }
    std::sort(dq_joint_.begin(), dq_joint_.end());
    for (size_t k = 0; k < dq_joint_.size(); ++k) map[static_cast<size_t>(dq_joint_[k])] = static_cast<int>(k);
    for (int c = 0; c < kNumChains; ++c) {
      const auto& Js = series.jacobian[static_cast<size_t>(c)];
      for (int j = 0; j < nj; ++j) {
        bool used = false;
        for (const auto& J : Js) used = used || J.col(j).lpNorm<Eigen::Infinity>() > 0.0;
        if (used) chain_dq_[static_cast<size_t>(c)].push_back(map[static_cast<size_t>(j)]);
      }
    }
    dq_.assign(dq_joint_.size(), 0.0);
  }
  // The loss scale is per residual component: a block of dimension d has scale loss_scale * sqrt(d) (a Gaussian
  // inlier's |r|^2 is about d).
  for (int d = 1; d <= 3; d += 2) {
    const double a = settings.loss_scale * std::sqrt(static_cast<double>(d));
    std::unique_ptr<ceres::LossFunction>& inner = d == 1 ? impl_->inner1 : impl_->inner3;
    switch (settings.loss) {
      case Loss::kCauchy:
        inner = std::make_unique<ceres::CauchyLoss>(a);
        break;
      case Loss::kHuber:
        inner = std::make_unique<ceres::HuberLoss>(a);
        break;
      case Loss::kLeastSquares:
        break;
    }
  }
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  impl_->full = std::make_unique<ceres::Problem>(po);
  impl_->data = std::make_unique<ceres::Problem>(po);
  ceres::Problem& full = *impl_->full;
  ceres::Problem& data = *impl_->data;
  const bool separable = !settings.joint_offsets;
  for (int c = 0; c < kNumChains; ++c) {
    if (separable) impl_->chain[static_cast<size_t>(c)] = std::make_unique<ceres::Problem>(po);
    ceres::Problem* own = separable ? impl_->chain[static_cast<size_t>(c)].get() : nullptr;
    const auto cc = static_cast<size_t>(c);
    const int d = dimension(kChains[cc]);
    std::vector<double*> params = {&s_[cc]};
    if (settings.offsets) params.push_back(b_[cc].data());
    std::vector<int> columns;
    for (const int k : chain_dq_[cc]) {
      params.push_back(&dq_[static_cast<size_t>(k)]);
      columns.push_back(dq_joint_[static_cast<size_t>(k)]);
    }
    for (int t = 0; t < N; ++t) {
      const auto tt = static_cast<size_t>(t);
      const Eigen::MatrixXd* J = settings.joint_offsets ? &series.jacobian[cc][tt] : nullptr;
      impl_->costs.push_back(std::make_unique<ChainCost>(series.human[cc][tt], series.robot[cc][tt], J, columns, d,
                                                         settings.offsets, &scale_[cc]));
      impl_->losses.push_back(std::make_unique<WeightedLoss>(d == 1 ? impl_->inner1.get() : impl_->inner3.get(), &weight_[tt]));
      impl_->full_blocks[cc].push_back(full.AddResidualBlock(impl_->costs.back().get(), impl_->losses.back().get(), params));
      impl_->data_blocks.push_back(data.AddResidualBlock(impl_->costs.back().get(), impl_->losses.back().get(), params));
      if (own != nullptr) own->AddResidualBlock(impl_->costs.back().get(), impl_->losses.back().get(), params);
    }
    impl_->costs.push_back(std::make_unique<PriorCost>(1, static_ratio[cc], settings.prior_sigma));
    full.AddResidualBlock(impl_->costs.back().get(), nullptr, &s_[cc]);
    full.SetParameterLowerBound(&s_[cc], 0, settings.lower);
    full.SetParameterUpperBound(&s_[cc], 0, settings.upper);
    if (own != nullptr) {
      own->AddResidualBlock(impl_->costs.back().get(), nullptr, &s_[cc]);
      own->SetParameterLowerBound(&s_[cc], 0, settings.lower);
      own->SetParameterUpperBound(&s_[cc], 0, settings.upper);
    }
    if (settings.offsets) {
      impl_->costs.push_back(std::make_unique<PriorCost>(d, 0.0, settings.offset_sigma));
      full.AddResidualBlock(impl_->costs.back().get(), nullptr, b_[cc].data());
      if (own != nullptr) own->AddResidualBlock(impl_->costs.back().get(), nullptr, b_[cc].data());
    }
  }
  for (size_t k = 0; k < dq_.size(); ++k) {
    impl_->costs.push_back(std::make_unique<PriorCost>(1, 0.0, settings.joint_offset_sigma));
    full.AddResidualBlock(impl_->costs.back().get(), nullptr, &dq_[k]);
  }
  // Covariance order and names.
  for (int c = 0; c < kNumChains; ++c) {
    impl_->blocks.push_back(&s_[static_cast<size_t>(c)]);
    impl_->block_sizes.push_back(1);
    impl_->block_names.push_back("s_" + std::string(kChainNames[static_cast<size_t>(c)]));
  }
  if (settings.offsets) {
    for (int c = 0; c < kNumChains; ++c) {
      const int d = dimension(kChains[static_cast<size_t>(c)]);
      impl_->blocks.push_back(b_[static_cast<size_t>(c)].data());
      impl_->block_sizes.push_back(d);
      for (int k = 0; k < d; ++k) {
        impl_->block_names.push_back("b_" + std::string(kChainNames[static_cast<size_t>(c)]) +
                                     (d == 1 ? std::string() : std::string(".") + "xyz"[k]));
      }
    }
  }
  for (size_t k = 0; k < dq_.size(); ++k) {
    impl_->blocks.push_back(&dq_[k]);
    impl_->block_sizes.push_back(1);
    impl_->block_names.push_back("dq_" + series.joint_names[static_cast<size_t>(dq_joint_[k])]);
  }
  setStart();
}

StageRProblem::~StageRProblem() = default;

void StageRProblem::setStart() {
  s_ = static_ratio_;
  for (auto& b : b_) b = {0.0, 0.0, 0.0};
  std::fill(dq_.begin(), dq_.end(), 0.0);
  scale_.fill(settings_.residual_sigma);
  std::fill(weight_.begin(), weight_.end(), 1.0);
}

ceres::Solver::Summary StageRProblem::solve(int max_iterations, double function_tolerance, double parameter_tolerance) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // Dense: at most 22 parameters without joint offsets (a Jacobian of 16 x frames rows); with the 32 joint offsets
  // the normal equations (54 x 54) are still small.
  o.linear_solver_type = dq_.empty() ? ceres::DENSE_QR : ceres::DENSE_NORMAL_CHOLESKY;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = function_tolerance;
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = parameter_tolerance;
  o.num_threads = 1;
  o.logging_type = ceres::SILENT;
  o.check_gradients = settings_.check_gradients;
  o.gradient_check_relative_precision = 1e-6;
  ceres::Solver::Summary summary;
  if (impl_->chain[0] == nullptr) {
    ceres::Solve(o, impl_->full.get(), &summary);
    return summary;
  }
  // Per chain; the summary reports the worst termination and the most iterations.
  for (int c = 0; c < kNumChains; ++c) {
    ceres::Solver::Summary sc;
    ceres::Solve(o, impl_->chain[static_cast<size_t>(c)].get(), &sc);
    const bool worse = c == 0 || (summary.termination_type == ceres::CONVERGENCE && sc.termination_type != ceres::CONVERGENCE);
    if (worse) {
      const size_t iterations = std::max(summary.iterations.size(), sc.iterations.size());
      summary = sc;
      summary.message = std::string(kChainNames[static_cast<size_t>(c)]) + ": " + sc.message;
      summary.iterations.resize(iterations);
    } else if (sc.iterations.size() > summary.iterations.size()) {
      summary.iterations.resize(sc.iterations.size());
    }
  }
  return summary;
}

void StageRProblem::estimateScales() {
  for (int c = 0; c < kNumChains; ++c) {
    const Chain ch = kChains[static_cast<size_t>(c)];
    std::vector<double> a;
    for (int t = 0; t < series_.frames(); ++t) {
      if (!(weight_[static_cast<size_t>(t)] > 0.0)) continue;
      const Eigen::VectorXd r = residual(ch, t);
      for (Eigen::Index k = 0; k < r.size(); ++k) a.push_back(std::abs(r[k]));
    }
    double med = settings_.residual_sigma / 1.4826;
    if (!a.empty()) {
      std::nth_element(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(a.size() / 2), a.end());
      med = a[a.size() / 2];
    }
    double v = 1.4826 * med * 1.4826 * med;
    if (settings_.scale_without_noise) {
      const auto cc = static_cast<size_t>(c);
      const double th = series_.human_noise[cc], ty = series_.robot_noise[cc];
      v -= ty * ty + s_[cc] * s_[cc] * th * th;
    }
    scale_[static_cast<size_t>(c)] = std::max(settings_.min_residual_sigma, std::sqrt(std::max(0.0, v)));
  }
}

std::vector<double> StageRProblem::parameters() const {
  std::vector<double> p(s_.begin(), s_.end());
  for (const auto& b : b_) p.insert(p.end(), b.begin(), b.end());
  p.insert(p.end(), dq_.begin(), dq_.end());
  return p;
}

void StageRProblem::setParameters(const std::vector<double>& p) {
  size_t k = 0;
  for (auto& s : s_) s = p[k++];
  for (auto& b : b_) {
    for (auto& v : b) v = p[k++];
  }
  for (auto& v : dq_) v = p[k++];
}

Eigen::VectorXd StageRProblem::offset(Chain c) const {
  const int d = dimension(c);
  Eigen::VectorXd o(d);
  for (int k = 0; k < d; ++k) o[k] = b_[static_cast<size_t>(index(c))][static_cast<size_t>(k)];
  return o;
}

Eigen::VectorXd StageRProblem::residual(Chain c, int t) const {
  const auto cc = static_cast<size_t>(index(c));
  const auto tt = static_cast<size_t>(t);
  const int d = dimension(c);
  Eigen::VectorXd r = series_.robot[cc][tt].head(d) - s_[cc] * series_.human[cc][tt].head(d);
  if (settings_.offsets) r -= offset(c);
  if (settings_.joint_offsets) {
    const Eigen::MatrixXd& J = series_.jacobian[cc][tt];
    for (const int k : chain_dq_[cc]) r += J.col(dq_joint_[static_cast<size_t>(k)]) * dq_[static_cast<size_t>(k)];
  }
  return r;
}

StageRProblem::Normal StageRProblem::normal(Chain c) const {
  const auto cc = static_cast<size_t>(index(c));
  const int d = dimension(c);
  const double sig2 = scale_[cc] * scale_[cc];
  const double a = settings_.loss_scale * std::sqrt(static_cast<double>(d));
  Normal n;
  double W = 0.0;
  Eigen::Vector3d hs = Eigen::Vector3d::Zero();
  for (int t = 0; t < series_.frames(); ++t) {
    const auto tt = static_cast<size_t>(t);
    const Eigen::VectorXd r = residual(c, t);
    const double w = weight_[tt] * lossWeight(settings_.loss, a, r.squaredNorm() / sig2);
    const Eigen::VectorXd h = series_.human[cc][tt].head(d);
    const Eigen::VectorXd y = r + s_[cc] * h;  // d_R + J dq - b
    n.yh += w * y.dot(h) / sig2;
    n.hh += w * h.squaredNorm() / sig2;
    n.noise += w * d * noise_[cc] * noise_[cc] / sig2;
    W += w / sig2;
    hs.head(d) += w * h / sig2;
  }
  const double p2 = settings_.prior_sigma * settings_.prior_sigma;
  n.yh += static_ratio_[cc] / p2;
  n.hh += 1.0 / p2;
  // With the offsets b profiled out (their normal block is (W + 1/sigma_b^2) I): the Schur complement of s.
  n.hh_profiled = n.hh;
  if (settings_.offsets) {
    n.hh_profiled -= hs.squaredNorm() / (W + 1.0 / (settings_.offset_sigma * settings_.offset_sigma));
  }
  return n;
}

double StageRProblem::closedForm(Chain c) const {
  const Normal n = normal(c);
  return n.yh / n.hh;
}

double StageRProblem::correctionFactor(Chain c) const {
  // The noise is in s's own normal term, not in its coupling to b (zero-mean): the profiled information loses it.
  const Normal n = normal(c);
  // Never more than halve the information: a noise estimate that large means the chain hardly moved.
  return n.hh_profiled / std::max(0.5 * n.hh_profiled, n.hh_profiled - n.noise);
}

StageRProblem::Sandwich StageRProblem::sandwich(Chain c, const Eigen::MatrixXd& bread, int lag) const {
  const auto cc = static_cast<size_t>(index(c));
  const int d = dimension(c);
  const int n = settings_.offsets ? 1 + d : 1;
  const double sig2 = scale_[cc] * scale_[cc];
  const double a = settings_.loss_scale * std::sqrt(static_cast<double>(d));
  const double s = s_[cc];
  const int N = series_.frames();
  Eigen::MatrixXd M_noise = Eigen::MatrixXd::Zero(n, n);
  std::vector<Eigen::VectorXd> g(static_cast<size_t>(N), Eigen::VectorXd::Zero(n));
  for (int t = 0; t < N; ++t) {
    const auto tt = static_cast<size_t>(t);
    const double m = weight_[tt];
    if (!(m > 0.0)) continue;
    const Eigen::VectorXd R = residual(c, t);  // m
    const Eigen::VectorXd h = series_.human[cc][tt].head(d);
    const double w = lossWeight(settings_.loss, a, R.squaredNorm() / sig2) / sig2;
    // Score of 0.5 rho: g = -w [h'R, R]; its perturbation by noise dh (tau_h) and dy (tau_y):
    // dg_s = -w [dh'(R - s h) + h'dy], dg_b = -w (dy - s dh).
    g[tt](0) = -m * w * h.dot(R);
    if (n > 1) g[tt].tail(d) = -m * w * R;
    const Eigen::VectorXd u = R - s * h;
    const bool have = tt < series_.human_cov[cc].size() && tt < series_.robot_cov[cc].size();
    const Eigen::MatrixXd Sh = have ? Eigen::MatrixXd(series_.human_cov[cc][tt].topLeftCorner(d, d)) : Eigen::MatrixXd::Zero(d, d);
    const Eigen::MatrixXd Sy = have ? Eigen::MatrixXd(series_.robot_cov[cc][tt].topLeftCorner(d, d)) : Eigen::MatrixXd::Zero(d, d);
    Eigen::MatrixXd V = Eigen::MatrixXd::Zero(n, n);
    V(0, 0) = u.dot(Sh * u) + h.dot(Sy * h);
    if (n > 1) {
      const Eigen::VectorXd cross = Sy * h - s * (Sh * u);
      V.block(0, 1, 1, d) = cross.transpose();
      V.block(1, 0, d, 1) = cross;
      V.block(1, 1, d, d) = Sy + s * s * Sh;
    }
    M_noise += (m * w) * (m * w) * V;  // a frame counted m times (bootstrap) carries its noise m times
  }
  Eigen::MatrixXd M_hac = Eigen::MatrixXd::Zero(n, n);
  for (int t = 0; t < N; ++t) M_hac += g[static_cast<size_t>(t)] * g[static_cast<size_t>(t)].transpose();
  for (int l = 1; l <= lag && l < N; ++l) {
    const double k = 1.0 - static_cast<double>(l) / (lag + 1);
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(n, n);
    for (int t = l; t < N; ++t) G += g[static_cast<size_t>(t)] * g[static_cast<size_t>(t - l)].transpose();
    M_hac += k * (G + G.transpose());
  }
  Sandwich out;
  out.var_noise = (bread * M_noise * bread)(0, 0);
  out.var_hac = (bread * M_hac * bread)(0, 0);
  return out;
}

double StageRProblem::chainCost(Chain c) {
  ceres::Problem::EvaluateOptions eo;
  eo.residual_blocks = impl_->full_blocks[static_cast<size_t>(index(c))];
  eo.apply_loss_function = true;
  double cost = 0.0;
  impl_->full->Evaluate(eo, &cost, nullptr, nullptr, nullptr);
  return cost;
}

int StageRProblem::chainParameterCount(Chain c) const {
  return 1 + (settings_.offsets ? dimension(c) : 0) + static_cast<int>(chain_dq_[static_cast<size_t>(index(c))].size());
}

std::vector<std::string> StageRProblem::jointOffsetNames() const {
  std::vector<std::string> n;
  for (const int j : dq_joint_) n.push_back(series_.joint_names[static_cast<size_t>(j)]);
  return n;
}

StageRProblem::Covariance StageRProblem::covariance(bool with_priors) {
  Covariance out;
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = 0;
  co.min_reciprocal_condition_number = settings_.min_reciprocal_condition;
  co.apply_loss_function = true;
  co.num_threads = 1;
  ceres::Covariance cov(co);
  std::vector<const double*> blocks(impl_->blocks.begin(), impl_->blocks.end());
  ceres::Problem* p = with_priors ? impl_->full.get() : impl_->data.get();
  int n = 0;
  for (const int s : impl_->block_sizes) n += s;
  int col = 0;
  for (size_t k = 0; k < impl_->block_sizes.size(); ++k) {
    if (k == static_cast<size_t>(kNumChains)) out.offsets_begin = col;
    if (settings_.offsets && k >= static_cast<size_t>(kNumChains) && k < static_cast<size_t>(2 * kNumChains)) {
      out.offset_index[k - kNumChains] = col;
    }
    col += impl_->block_sizes[k];
  }
  out.dq_begin = n - static_cast<int>(dq_.size());
  if (!cov.Compute(blocks, p)) return out;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(n, n);
  if (!cov.GetCovarianceMatrix(blocks, C.data())) return out;
  out.C = C;
  out.ok = C.allFinite();
  return out;
}

StageRProblem::NullSpace StageRProblem::dataNullSpace() {
  NullSpace out;
  if (covariance(false).ok) return out;
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = impl_->blocks;
  eo.residual_blocks = impl_->data_blocks;
  eo.apply_loss_function = true;
  ceres::CRSMatrix crs;
  impl_->data->Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  const int n = crs.num_cols;
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(n, n);
  for (int r = 0; r < crs.num_rows; ++r) {
    for (int a = crs.rows[static_cast<size_t>(r)]; a < crs.rows[static_cast<size_t>(r) + 1]; ++a) {
      for (int b = crs.rows[static_cast<size_t>(r)]; b < crs.rows[static_cast<size_t>(r) + 1]; ++b) {
        JtJ(crs.cols[static_cast<size_t>(a)], crs.cols[static_cast<size_t>(b)]) +=
            crs.values[static_cast<size_t>(a)] * crs.values[static_cast<size_t>(b)];
      }
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(JtJ);
  const Eigen::VectorXd lambda = es.eigenvalues().cwiseMax(0.0);
  const double lmax = lambda.maxCoeff();
  std::vector<int> null;
  for (int i = 0; i < n; ++i) {
    if (!(lambda[i] > settings_.min_reciprocal_condition * lmax)) null.push_back(i);
  }
  if (null.empty()) null.push_back(0);  // Ceres found it rank deficient: name the weakest direction
  std::ostringstream d;
  for (size_t k = 0; k < null.size(); ++k) {
    const Eigen::VectorXd v = es.eigenvectors().col(null[k]);
    d << (k > 0 ? "; " : "") << "[";
    bool first = true;
    for (int i = 0; i < n; ++i) {
      if (std::abs(v[i]) < 0.1) continue;
      d << (first ? "" : " ") << (v[i] >= 0 ? "+" : "") << std::fixed << std::setprecision(2) << v[i] << " "
        << impl_->block_names[static_cast<size_t>(i)];
      first = false;
      if (i < kNumChains) out.ratio_involved[static_cast<size_t>(i)] = true;
    }
    d << "]";
  }
  out.description = d.str();
  return out;
}

}  // namespace locoman::calibration
