// The `ipm` back-end: a primal-dual interior-point method (Mehrotra predictor-corrector) for
//     min 1/2 x'Px + q'x  s.t.  l <= Ax <= u,  xl <= x <= xu,
// on the quasi-definite KKT system
//     [ P + rho I + W_box   A'  ] [dx]   [r_x]
//     [ A                  -D   ] [dy] = [r_y]
// factorised by SuiteSparse LDL with an AMD ordering computed once at setup (symbolic analysis once, numeric
// refactorisation every iteration on the same pattern). Every finite side of a row or of the box carries a slack
// s > 0 and a multiplier z > 0; the two sides of a row are condensed into one KKT row (D = 1 / (z_u/s_u + z_l/s_l)),
// equality rows get D = delta (dual regularisation), the box is condensed into the diagonal. rho and delta are
// dynamic regularisations (proximal terms centred at the current iterate, Friedlander-Orban), raised when a pivot
// has the wrong sign; iterative refinement against the unregularised system corrects the directions.
// The data are equilibrated (modified Ruiz on [P A'; A 0], then a cost scaling); every tolerance is checked on the
// original, unscaled problem. Primal and dual infeasibility are detected from certificates built from the dual
// iterates and the primal directions. After setup, solve() allocates nothing.
#include <suitesparse/amd.h>
extern "C" {  // ldl.h has no C++ guards
#include <suitesparse/ldl.h>
}

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numeric>

#include "qp/solvers.hpp"

namespace locoman::qp {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kFractionToBoundary = 0.995;
constexpr double kRhoInit = 1e-6;    // primal proximal regularisation at the first iteration (scaled problem)
constexpr double kDeltaInit = 1e-4;  // dual proximal regularisation at the first iteration
constexpr double kExactReg = 1e-9;  // floor of rho and delta in the exact mode
constexpr double kRegLimit = 1e-14;  // lower limit of both  // lower limit of both  // lower limit of both
constexpr double kRegMax = 1e-2;
constexpr int kRuizIterations = 15;
constexpr int kRefinementSteps = 3;
constexpr double kStallStep = 1e-3;  // exact mode: two consecutive shorter steps switch to the proximal mode

// Side of a constraint: bit 1 lower finite, bit 2 upper finite; kEquality overrides.
constexpr unsigned char kLower = 1;
constexpr unsigned char kUpper = 2;
constexpr unsigned char kEquality = 4;

class IpmSolver final : public Solver {
 public:
  std::string_view name() const noexcept override { return "ipm"; }
  Status setup(const Problem& problem, const Settings& settings) override;
  Status solve(const Problem& problem) noexcept override;
  const Eigen::VectorXd& x() const noexcept override { return x_out_; }
  const Eigen::VectorXd& y() const noexcept override { return y_out_; }
  const Eigen::VectorXd& w() const noexcept override { return w_out_; }
  const Info& info() const noexcept override { return info_; }

 private:
  bool loadAndScale(const Problem& p) noexcept;
  void initialPoint() noexcept;
  bool factorise() noexcept;
  void scalings() noexcept;
  void regularisedResiduals() noexcept;
  void updateProximal(double mu_prev) noexcept;
  void centresAtIterate() noexcept;
  Status iterate(Clock::time_point t0, int& it, bool& stalled) noexcept;
  // Dual regularisation of the sides of inequalities: delta in the proximal mode, none in the exact mode.
  double sideDelta() const noexcept { return proximal_ ? delta_ : 0.0; }
  void solveKkt(Eigen::VectorXd& rhs_sol) noexcept;  // in place: rhs (nk) -> solution (nk)
  void kktMultiply(const Eigen::VectorXd& v, Eigen::VectorXd& out) noexcept;
  void residuals() noexcept;
  void direction(bool corrector, double sigma_mu) noexcept;
  double maxStep(const Eigen::VectorXd& v, const Eigen::VectorXd& dv, const unsigned char* mask, unsigned char bit,
                 int size) const noexcept;
  bool converged() noexcept;
  bool primalInfeasible() noexcept;
  bool dualInfeasible() noexcept;
  void writeOutput(Status status, int iterations) noexcept;
  void recover(bool corrector, double sigma_mu) noexcept;
  double dualResidualAfter(double ap, double ad) const noexcept;

  Settings settings_;
  Info info_;
  int n_ = 0, m_ = 0, nk_ = 0;
  bool has_box_ = false;
  bool setup_done_ = false;

  // Scaled data (same patterns as the problem's P and A).
  SparseMatrix P_, A_;
  Eigen::VectorXd q_, l_, u_, xl_, xu_;
  double c_ = 1.0;
  Eigen::VectorXd D_, E_;  // x = D x_s, rows scaled by E, cost by c
  Eigen::VectorXd work_n_, work_m_;
  std::vector<unsigned char> row_type_, box_type_;
  int num_sides_ = 0;
  bool is_lp_ = false;
  double objective_constant_ = 0.0;
  Eigen::VectorXd Adx_;

  // KKT in permuted upper-triangular CSC form.
  std::vector<int> Kp_, Ki_, perm_, iperm_;
  std::vector<double> Kx_, Kx_base_;
  std::vector<int> slot_p_, slot_a_, slot_diag_;
  std::vector<int> Lp_, parent_, lnz_, flag_, Li_, pattern_;
  std::vector<double> Lx_, Dl_, Yl_;
  double rho_ = 1e-8, delta_ = 1e-8;
  double reg_limit_ = 1e-10;
  bool iterating_ = false;
  bool proximal_ = false;  // proximal method of multipliers (else: exact Newton directions)  // factorise(): scalings from the iterates (else the start's fixed scalings)
  int no_primal_update_ = 0, no_dual_update_ = 0;
  double prev_prim_ = 0.0, prev_dual_ = 0.0;

  // Iterates (scaled space). Rows: y (equality multipliers), sl/zl (lower sides), su/zu (upper sides).
  Eigen::VectorXd x_, y_, sl_, zl_, su_, zu_, bsl_, bzl_, bsu_, bzu_;
  // Directions.
  Eigen::VectorXd dx_, dy_, dsl_, dzl_, dsu_, dzu_, dbsl_, dbzl_, dbsu_, dbzu_;
  Eigen::VectorXd aff_dsl_, aff_dzl_, aff_dsu_, aff_dzu_, aff_dbsl_, aff_dbzl_, aff_dbsu_, aff_dbzu_;
  // Residuals (scaled): rd (n), re (m, equality rows), side residuals.
  Eigen::VectorXd rd_, re_, rsl_, rsu_, rbsl_, rbsu_;
  // Proximal centres (x, equality multipliers, side multipliers) and the residuals of the proximal subproblem.
  Eigen::VectorXd xi_, lam_, nul_, nuu_, bnul_, bnuu_;
  Eigen::VectorXd rxr_, rer_, rslr_, rsur_, rbslr_, rbsur_;
  Eigen::VectorXd Px_, Ax_, Aty_, Pdx_, Atdv_;
  Eigen::VectorXd Drow_, Wbox_, vbox_, rhs_, sol_, res_, tmp_nk_, tmp_nk2_;
  Eigen::VectorXd x_out_, y_out_, w_out_;
  double mu_ = 0.0;
  // Unscaled residuals of the current iterate.
  double prim_res_ = 0.0, dual_res_ = 0.0, gap_ = 0.0, obj_ = 0.0, compl_ = 0.0;
  double xrd_ = 0.0, yrp_ = 0.0;  // |x'rd| and |multipliers' primal residuals| (unscaled)
  double prim_scale_ = 0.0, dual_scale_ = 0.0, gap_scale_ = 0.0;
};

// ---------------------------------------------------------------------------------------------------------------
// Setup: structure only.

Status IpmSolver::setup(const Problem& problem, const Settings& settings) {
  const auto t0 = Clock::now();
  info_ = Info{};
  setup_done_ = false;
  try {
    settings.validate();
  } catch (const std::exception&) {
    info_.status = Status::kInvalidInput;
    return info_.status;
  }
  if (!problem.check().empty()) {
    info_.status = Status::kInvalidInput;
    return info_.status;
  }
  settings_ = settings;
  n_ = problem.n;
  m_ = problem.m;
  nk_ = n_ + m_;
  has_box_ = problem.hasBox();
  P_ = problem.P;
  A_ = problem.A;
  q_.resize(n_);
  l_.resize(m_);
  u_.resize(m_);
  xl_.resize(n_);
  xu_.resize(n_);
  D_.resize(n_);
  E_.resize(m_);
  work_n_.resize(n_);
  work_m_.resize(m_);
  row_type_.assign(m_, 0);
  box_type_.assign(n_, 0);

  // KKT upper triangle (unpermuted) as triplets tagged with their source.
  struct K {
    int i, j;
    int source;  // >= 0: P nonzero k; -1 - k: A nonzero k; kDiag: diagonal
  };
  constexpr int kDiag = 1 << 30;
  std::vector<K> entries;
  entries.reserve(P_.nonZeros() + A_.nonZeros() + nk_);
  for (int j = 0; j < n_; ++j) {
    for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) entries.push_back({P_.innerIndexPtr()[k], j, k});
  }
  for (int j = 0; j < n_; ++j) {
    for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) {
      entries.push_back({j, n_ + A_.innerIndexPtr()[k], -1 - k});
    }
  }
  for (int d = 0; d < nk_; ++d) entries.push_back({d, d, kDiag + d});

  // AMD ordering on the pattern (upper triangle given; AMD uses A + A').
  {
    std::vector<int> cp(nk_ + 1, 0), ci;
    std::vector<std::vector<int>> cols(nk_);
    for (const auto& e : entries) cols[e.j].push_back(e.i);
    for (int j = 0; j < nk_; ++j) {
      std::sort(cols[j].begin(), cols[j].end());
      cols[j].erase(std::unique(cols[j].begin(), cols[j].end()), cols[j].end());
      cp[j + 1] = cp[j] + static_cast<int>(cols[j].size());
    }
    ci.reserve(cp[nk_]);
    for (const auto& c : cols) ci.insert(ci.end(), c.begin(), c.end());
    perm_.assign(nk_, 0);
    double control[AMD_CONTROL], amd_info[AMD_INFO];
    amd_defaults(control);
    const int rc = nk_ > 0 ? amd_order(nk_, cp.data(), ci.data(), perm_.data(), control, amd_info) : AMD_OK;
    if (rc != AMD_OK && rc != AMD_OK_BUT_JUMBLED) {
      info_.status = Status::kNumericalError;
      return info_.status;
    }
    iperm_.assign(nk_, 0);
    for (int k = 0; k < nk_; ++k) iperm_[perm_[k]] = k;
  }

  // Permuted upper triangle, merged duplicates, and the slot of every source entry.
  {
    std::vector<std::vector<std::pair<int, int>>> cols(nk_);  // (row, entry index)
    for (int e = 0; e < static_cast<int>(entries.size()); ++e) {
      const int pi = iperm_[entries[e].i];
      const int pj = iperm_[entries[e].j];
      cols[std::max(pi, pj)].emplace_back(std::min(pi, pj), e);
    }
    Kp_.assign(nk_ + 1, 0);
    Ki_.clear();
    slot_p_.assign(P_.nonZeros(), -1);
    slot_a_.assign(A_.nonZeros(), -1);
    slot_diag_.assign(nk_, -1);
    for (int j = 0; j < nk_; ++j) {
      auto& c = cols[j];
      std::sort(c.begin(), c.end());
      for (size_t t = 0; t < c.size(); ++t) {
        if (t == 0 || c[t].first != c[t - 1].first) Ki_.push_back(c[t].first);
        const int slot = static_cast<int>(Ki_.size()) - 1;
        const int src = entries[c[t].second].source;
        if (src >= kDiag) {
          slot_diag_[src - kDiag] = slot;
        } else if (src >= 0) {
          slot_p_[src] = slot;
        } else {
          slot_a_[-1 - src] = slot;
        }
      }
      Kp_[j + 1] = static_cast<int>(Ki_.size());
    }
    Kx_.assign(Ki_.size(), 0.0);
    Kx_base_.assign(Ki_.size(), 0.0);
  }

  // Symbolic factorisation.
  Lp_.assign(nk_ + 1, 0);
  parent_.assign(nk_, 0);
  lnz_.assign(nk_, 0);
  flag_.assign(nk_, 0);
  pattern_.assign(nk_, 0);
  Dl_.assign(nk_, 0.0);
  Yl_.assign(nk_, 0.0);
  if (nk_ > 0) ldl_symbolic(nk_, Kp_.data(), Ki_.data(), Lp_.data(), parent_.data(), lnz_.data(), flag_.data(), nullptr, nullptr);
  Li_.assign(std::max(1, Lp_[nk_]), 0);
  Lx_.assign(std::max(1, Lp_[nk_]), 0.0);

  auto vec = [](Eigen::VectorXd& v, int size) { v = Eigen::VectorXd::Zero(size); };
  for (auto* v : {&x_, &dx_, &rd_, &Px_, &Aty_, &Wbox_, &vbox_, &x_out_, &xi_, &bnul_, &bnuu_, &rxr_, &rbslr_, &Pdx_, &Atdv_,
                  &rbsur_}) {
    vec(*v, n_);
  }
  for (auto* v : {&bsl_, &bzl_, &bsu_, &bzu_, &dbsl_, &dbzl_, &dbsu_, &dbzu_, &aff_dbsl_, &aff_dbzl_, &aff_dbsu_,
                  &aff_dbzu_, &rbsl_, &rbsu_}) {
    vec(*v, n_);
  }
  for (auto* v : {&y_, &sl_, &zl_, &su_, &zu_, &dy_, &dsl_, &dzl_, &dsu_, &dzu_, &aff_dsl_, &aff_dzl_, &aff_dsu_,
                  &aff_dzu_, &re_, &rsl_, &rsu_, &Ax_, &Drow_, &y_out_, &Adx_, &lam_, &nul_, &nuu_, &rer_, &rslr_,
                  &rsur_}) {
    vec(*v, m_);
  }
  for (auto* v : {&rhs_, &sol_, &res_, &tmp_nk_, &tmp_nk2_}) vec(*v, nk_);
  w_out_ = has_box_ ? Eigen::VectorXd::Zero(n_) : Eigen::VectorXd();
  setup_done_ = true;
  info_.setup_time = std::chrono::duration<double>(Clock::now() - t0).count();
  info_.status = Status::kSolved;
  return info_.status;
}

// ---------------------------------------------------------------------------------------------------------------
// Values: copy, classify the constraints, equilibrate.

bool IpmSolver::loadAndScale(const Problem& p) noexcept {
  if (p.n != n_ || p.m != m_ || p.P.nonZeros() != P_.nonZeros() || p.A.nonZeros() != A_.nonZeros() ||
      p.hasBox() != has_box_ || p.q.size() != n_ || p.l.size() != m_ || p.u.size() != m_) {
    return false;
  }
  const double* pv = p.P.valuePtr();
  const double* av = p.A.valuePtr();
  double* Pv = P_.valuePtr();
  double* Av = A_.valuePtr();
  bool lp = true;
  for (int k = 0; k < P_.nonZeros(); ++k) {
    if (!std::isfinite(pv[k])) return false;
    Pv[k] = pv[k];
    if (pv[k] != 0.0) lp = false;
  }
  is_lp_ = lp;
  for (int k = 0; k < A_.nonZeros(); ++k) {
    if (!std::isfinite(av[k])) return false;
    Av[k] = av[k];
  }
  if (!p.q.allFinite() || !std::isfinite(p.c)) return false;
  q_ = p.q;
  objective_constant_ = p.c;
  num_sides_ = 0;
  for (int i = 0; i < m_; ++i) {
    const double lo = p.l[i], hi = p.u[i];
    if (std::isnan(lo) || std::isnan(hi) || lo > hi || lo == kInf || hi == -kInf) return false;
    l_[i] = lo;
    u_[i] = hi;
    unsigned char t = 0;
    if (lo == hi) {
      t = kEquality;
    } else {
      if (lo > -kInf) t |= kLower;
      if (hi < kInf) t |= kUpper;
    }
    row_type_[i] = t;
    num_sides_ += (t & kLower ? 1 : 0) + (t & kUpper ? 1 : 0);
  }
  for (int j = 0; j < n_; ++j) {
    unsigned char t = 0;
    if (has_box_) {
      const double lo = p.xl[j], hi = p.xu[j];
      if (std::isnan(lo) || std::isnan(hi) || lo > hi || lo == kInf || hi == -kInf) return false;
      xl_[j] = lo;
      xu_[j] = hi;
      if (lo > -kInf) t |= kLower;
      if (hi < kInf) t |= kUpper;
      if (lo == hi) t = kEquality;  // a fixed variable: an equality with a free multiplier, no slack
    } else {
      xl_[j] = -kInf;
      xu_[j] = kInf;
    }
    box_type_[j] = t;
    num_sides_ += (t & kLower ? 1 : 0) + (t & kUpper ? 1 : 0);
  }

  // Modified Ruiz equilibration of [P A'; A 0] (as OSQP), then cost scaling.
  D_.setOnes();
  E_.setOnes();
  c_ = 1.0;
  for (int it = 0; it < kRuizIterations; ++it) {
    work_n_.setZero();
    work_m_.setZero();
    for (int j = 0; j < n_; ++j) {
      for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
        const int i = P_.innerIndexPtr()[k];
        const double a = std::abs(Pv[k]);
        work_n_[j] = std::max(work_n_[j], a);
        work_n_[i] = std::max(work_n_[i], a);
      }
      for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) {
        const int i = A_.innerIndexPtr()[k];
        const double a = std::abs(Av[k]);
        work_n_[j] = std::max(work_n_[j], a);
        work_m_[i] = std::max(work_m_[i], a);
      }
    }
    double change = 0.0;
    for (int j = 0; j < n_; ++j) {
      const double v = work_n_[j] < 1e-4 ? 1.0 : 1.0 / std::sqrt(std::min(work_n_[j], 1e4));
      work_n_[j] = v;
      change = std::max(change, std::abs(1.0 - v));
    }
    for (int i = 0; i < m_; ++i) {
      const double v = work_m_[i] < 1e-4 ? 1.0 : 1.0 / std::sqrt(std::min(work_m_[i], 1e4));
      work_m_[i] = v;
      change = std::max(change, std::abs(1.0 - v));
    }
    for (int j = 0; j < n_; ++j) {
      for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
        Pv[k] *= work_n_[P_.innerIndexPtr()[k]] * work_n_[j];
      }
      for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) {
        Av[k] *= work_m_[A_.innerIndexPtr()[k]] * work_n_[j];
      }
    }
    D_.array() *= work_n_.array();
    E_.array() *= work_m_.array();
    if (change < 1e-3) break;
  }
  // Cost scaling: make the largest of the mean column norm of P and ||q||_inf about 1.
  {
    double pnorm = 0.0;
    work_n_.setZero();
    for (int j = 0; j < n_; ++j) {
      for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
        const double a = std::abs(Pv[k]);
        work_n_[j] = std::max(work_n_[j], a);
        work_n_[P_.innerIndexPtr()[k]] = std::max(work_n_[P_.innerIndexPtr()[k]], a);
      }
    }
    if (n_ > 0) pnorm = work_n_.mean();
    const double qnorm = n_ > 0 ? (D_.array() * q_.array()).abs().maxCoeff() : 0.0;
    double s = std::max(pnorm, qnorm);
    if (s < 1e-4) s = 1.0;
    c_ = 1.0 / std::min(s, 1e4);
  }
  for (int k = 0; k < P_.nonZeros(); ++k) Pv[k] *= c_;
  q_.array() = c_ * D_.array() * q_.array();
  for (int i = 0; i < m_; ++i) {
    if (l_[i] > -kInf) l_[i] *= E_[i];
    if (u_[i] < kInf) u_[i] *= E_[i];
  }
  for (int j = 0; j < n_; ++j) {
    if (xl_[j] > -kInf) xl_[j] /= D_[j];
    if (xu_[j] < kInf) xu_[j] /= D_[j];
  }
  // The constant part of the KKT values: P and A (free rows contribute nothing).
  std::fill(Kx_base_.begin(), Kx_base_.end(), 0.0);
  for (int k = 0; k < P_.nonZeros(); ++k) Kx_base_[slot_p_[k]] += Pv[k];
  for (int k = 0; k < A_.nonZeros(); ++k) {
    if (row_type_[A_.innerIndexPtr()[k]] != 0) Kx_base_[slot_a_[k]] += Av[k];
  }
  return true;
}

// ---------------------------------------------------------------------------------------------------------------
// Linear algebra.

bool IpmSolver::factorise() noexcept {
  for (int attempt = 0; attempt < 8; ++attempt) {
    if (iterating_) {
      scalings();
    } else {
      for (int i = 0; i < m_; ++i) {
        if (row_type_[i] == kEquality) Drow_[i] = delta_;
      }
    }
    std::copy(Kx_base_.begin(), Kx_base_.end(), Kx_.begin());
    for (int j = 0; j < n_; ++j) Kx_[slot_diag_[j]] += rho_ + Wbox_[j];
    for (int i = 0; i < m_; ++i) Kx_[slot_diag_[n_ + i]] -= Drow_[i];
    const int rank = nk_ > 0 ? ldl_numeric(nk_, Kp_.data(), Ki_.data(), Kx_.data(), Lp_.data(), parent_.data(),
                                           lnz_.data(), Li_.data(), Lx_.data(), Dl_.data(), Yl_.data(),
                                           pattern_.data(), flag_.data(), nullptr, nullptr)
                             : 0;
    bool ok = rank == nk_;
    if (ok) {
      for (int k = 0; k < nk_; ++k) {
        const bool primal = perm_[k] < n_;
        if (!std::isfinite(Dl_[k]) || (primal ? Dl_[k] <= 0.0 : Dl_[k] >= 0.0)) {
          ok = false;
          break;
        }
      }
    }
    if (ok) return true;
    // Wrong inertia or a zero pivot: raise the regularisation and refactorise.
    rho_ = std::min(kRegMax, std::max(rho_ * 100.0, 1e-8));
    delta_ = std::min(kRegMax, std::max(delta_ * 100.0, 1e-8));
    reg_limit_ = std::min(10.0 * reg_limit_, 1e-8);
  }
  return false;
}

// KKT scalings of the current iterate: box sides condensed into the (1,1) block, the sides of a row into one
// (2,2) entry. Each side contributes 1 / (s/z + delta): the dual proximal term keeps the entry bounded by 1/delta.
void IpmSolver::scalings() noexcept {
  const double ds = sideDelta();
  for (int j = 0; j < n_; ++j) {
    const unsigned char t = box_type_[j];
    double W = 0.0;
    if (t == kEquality) W = 1.0 / delta_;
    if (t & kUpper) W += 1.0 / (bsu_[j] / bzu_[j] + ds);
    if (t & kLower) W += 1.0 / (bsl_[j] / bzl_[j] + ds);
    Wbox_[j] = W;
  }
  for (int i = 0; i < m_; ++i) {
    const unsigned char t = row_type_[i];
    if (t == kEquality) {
      Drow_[i] = delta_;
    } else if (t == 0) {
      Drow_[i] = 1.0;
    } else {
      double W = 0.0;
      if (t & kUpper) W += 1.0 / (su_[i] / zu_[i] + ds);
      if (t & kLower) W += 1.0 / (sl_[i] / zl_[i] + ds);
      Drow_[i] = std::min(1.0 / W, 1e20);
    }
  }
}

void IpmSolver::kktMultiply(const Eigen::VectorXd& v, Eigen::VectorXd& out) noexcept {
  // v and out in permuted order; K stored as permuted upper triangle (the factorised, regularised matrix).
  out.setZero();
  for (int j = 0; j < nk_; ++j) {
    for (int k = Kp_[j]; k < Kp_[j + 1]; ++k) {
      const int i = Ki_[k];
      out[i] += Kx_[k] * v[j];
      if (i != j) out[j] += Kx_[k] * v[i];
    }
  }
}

void IpmSolver::solveKkt(Eigen::VectorXd& b) noexcept {
  // Permute the right-hand side, solve, refine against the factorised (regularised) matrix, permute back.
  for (int k = 0; k < nk_; ++k) tmp_nk_[k] = b[perm_[k]];  // permuted rhs
  sol_ = tmp_nk_;
  if (nk_ > 0) {
    ldl_lsolve(nk_, sol_.data(), Lp_.data(), Li_.data(), Lx_.data());
    ldl_dsolve(nk_, sol_.data(), Dl_.data());
    ldl_ltsolve(nk_, sol_.data(), Lp_.data(), Li_.data(), Lx_.data());
  }
  const double bnorm = tmp_nk_.lpNorm<Eigen::Infinity>();
  double last = kInf;
  for (int r = 0; r < kRefinementSteps; ++r) {
    kktMultiply(sol_, res_);
    res_ = tmp_nk_ - res_;
    const double rn = res_.lpNorm<Eigen::Infinity>();
    if (!(rn < last) || rn <= 1e-14 * (1.0 + bnorm)) break;
    last = rn;
    ldl_lsolve(nk_, res_.data(), Lp_.data(), Li_.data(), Lx_.data());
    ldl_dsolve(nk_, res_.data(), Dl_.data());
    ldl_ltsolve(nk_, res_.data(), Lp_.data(), Li_.data(), Lx_.data());
    sol_ += res_;
  }
  for (int k = 0; k < nk_; ++k) b[perm_[k]] = sol_[k];
}

// ---------------------------------------------------------------------------------------------------------------
// Iterates.

void IpmSolver::initialPoint() noexcept {
  // Least-squares start: min 1/2 x'Px + q'x + 1/2 sum over sides (c'x - target)^2, equalities nearly enforced.
  iterating_ = false;
  rho_ = 1e-8;
  delta_ = 1e-8;
  rhs_.setZero();
  for (int j = 0; j < n_; ++j) {
    const unsigned char t = box_type_[j];
    Wbox_[j] = 0.0;
    if (t == kEquality) {
      Wbox_[j] = 1.0 / delta_;
      rhs_[j] += xl_[j] / delta_;
    }
    if (t & kLower) {
      Wbox_[j] += 1.0;
      rhs_[j] += xl_[j];
    }
    if (t & kUpper) {
      Wbox_[j] += 1.0;
      rhs_[j] += xu_[j];
    }
    rhs_[j] -= q_[j];
  }
  for (int i = 0; i < m_; ++i) {
    const unsigned char t = row_type_[i];
    if (t == kEquality) {
      Drow_[i] = delta_;
      rhs_[n_ + i] = l_[i];
    } else if (t == 0) {
      Drow_[i] = 1.0;
      rhs_[n_ + i] = 0.0;
    } else {
      Drow_[i] = 1.0;
      rhs_[n_ + i] = (t == (kLower | kUpper)) ? 0.5 * (l_[i] + u_[i]) : (t & kLower ? l_[i] : u_[i]);
    }
  }
  if (!factorise()) {
    x_.setZero();
    y_.setZero();
  } else {
    solveKkt(rhs_);
    x_ = rhs_.head(n_);
    for (int i = 0; i < m_; ++i) y_[i] = row_type_[i] == kEquality ? rhs_[n_ + i] : 0.0;
  }
  // Slacks from x, multipliers 1, then Mehrotra's shift into the interior.
  for (int i = 0; i < m_; ++i) Ax_[i] = 0.0;
  for (int j = 0; j < n_; ++j) {
    for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) {
      Ax_[A_.innerIndexPtr()[k]] += A_.valuePtr()[k] * x_[j];
    }
  }
  double smin = kInf, zmin = 1.0;
  for (int i = 0; i < m_; ++i) {
    sl_[i] = (row_type_[i] & kLower) ? Ax_[i] - l_[i] : 1.0;
    su_[i] = (row_type_[i] & kUpper) ? u_[i] - Ax_[i] : 1.0;
    zl_[i] = (row_type_[i] & kLower) ? 1.0 : 0.0;
    zu_[i] = (row_type_[i] & kUpper) ? 1.0 : 0.0;
    if (row_type_[i] & kLower) smin = std::min(smin, sl_[i]);
    if (row_type_[i] & kUpper) smin = std::min(smin, su_[i]);
  }
  for (int j = 0; j < n_; ++j) {
    bsl_[j] = (box_type_[j] & kLower) ? x_[j] - xl_[j] : 1.0;
    bsu_[j] = (box_type_[j] & kUpper) ? xu_[j] - x_[j] : 1.0;
    bzl_[j] = (box_type_[j] & kLower) ? 1.0 : 0.0;
    bzu_[j] = (box_type_[j] & kUpper) ? 1.0 : 0.0;
    if (box_type_[j] & kLower) smin = std::min(smin, bsl_[j]);
    if (box_type_[j] & kUpper) smin = std::min(smin, bsu_[j]);
  }
  if (num_sides_ == 0) return;
  const double shift_s = std::max(0.0, -1.5 * smin);
  const double shift_z = std::max(0.0, -1.5 * zmin);
  double sz = 0.0, ssum = 0.0, zsum = 0.0;
  auto accumulate = [&](double s, double z) {
    sz += (s + shift_s) * (z + shift_z);
    ssum += s + shift_s;
    zsum += z + shift_z;
  };
  for (int i = 0; i < m_; ++i) {
    if (row_type_[i] & kLower) accumulate(sl_[i], zl_[i]);
    if (row_type_[i] & kUpper) accumulate(su_[i], zu_[i]);
  }
  for (int j = 0; j < n_; ++j) {
    if (box_type_[j] & kLower) accumulate(bsl_[j], bzl_[j]);
    if (box_type_[j] & kUpper) accumulate(bsu_[j], bzu_[j]);
  }
  const double ds = shift_s + 0.5 * sz / zsum;
  const double dz = shift_z + 0.5 * sz / ssum;
  auto shift = [&](double& s, double& z) {
    s = std::max(s + ds, 1e-2);
    z = std::max(z + dz, 1e-2);
  };
  for (int i = 0; i < m_; ++i) {
    if (row_type_[i] & kLower) shift(sl_[i], zl_[i]);
    if (row_type_[i] & kUpper) shift(su_[i], zu_[i]);
  }
  for (int j = 0; j < n_; ++j) {
    if (box_type_[j] & kLower) shift(bsl_[j], bzl_[j]);
    if (box_type_[j] & kUpper) shift(bsu_[j], bzu_[j]);
  }
}

void IpmSolver::residuals() noexcept {
  const double* Pv = P_.valuePtr();
  const double* Av = A_.valuePtr();
  Px_.setZero();
  Ax_.setZero();
  for (int j = 0; j < n_; ++j) {
    for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
      const int i = P_.innerIndexPtr()[k];
      Px_[i] += Pv[k] * x_[j];
      if (i != j) Px_[j] += Pv[k] * x_[i];
    }
    for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) Ax_[A_.innerIndexPtr()[k]] += Av[k] * x_[j];
  }
  // Full row multipliers into work_m_, box multipliers into work_n_.
  for (int i = 0; i < m_; ++i) work_m_[i] = row_type_[i] == kEquality ? y_[i] : zu_[i] - zl_[i];
  for (int j = 0; j < n_; ++j) work_n_[j] = bzu_[j] - bzl_[j];
  for (int j = 0; j < n_; ++j) {
    double s = 0.0;
    for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) s += Av[k] * work_m_[A_.innerIndexPtr()[k]];
    Aty_[j] = s;
  }
  rd_ = Px_ + q_ + Aty_ + work_n_;
  double sz = 0.0;
  for (int i = 0; i < m_; ++i) {
    re_[i] = row_type_[i] == kEquality ? Ax_[i] - l_[i] : 0.0;
    rsl_[i] = (row_type_[i] & kLower) ? sl_[i] - Ax_[i] + l_[i] : 0.0;
    rsu_[i] = (row_type_[i] & kUpper) ? su_[i] + Ax_[i] - u_[i] : 0.0;
    if (row_type_[i] & kLower) sz += sl_[i] * zl_[i];
    if (row_type_[i] & kUpper) sz += su_[i] * zu_[i];
  }
  for (int j = 0; j < n_; ++j) {
    rbsl_[j] = (box_type_[j] & kLower) ? bsl_[j] - x_[j] + xl_[j] : (box_type_[j] == kEquality ? x_[j] - xl_[j] : 0.0);
    rbsu_[j] = (box_type_[j] & kUpper) ? bsu_[j] + x_[j] - xu_[j] : 0.0;
    if (box_type_[j] & kLower) sz += bsl_[j] * bzl_[j];
    if (box_type_[j] & kUpper) sz += bsu_[j] * bzu_[j];
  }
  mu_ = num_sides_ > 0 ? sz / num_sides_ : 0.0;
  compl_ = sz / c_;  // unscaled s'z

  // Unscaled measures. Primal: rows (Ax)_i / E_i against l, u; box D_j x_j against xl, xu.
  double prim = 0.0, ax_norm = 0.0, bound_norm = 0.0;
  for (int i = 0; i < m_; ++i) {
    const double ax = Ax_[i] / E_[i];
    ax_norm = std::max(ax_norm, std::abs(ax));
    const unsigned char t = row_type_[i];
    if (t == kEquality) {
      prim = std::max(prim, std::abs(ax - l_[i] / E_[i]));
      bound_norm = std::max(bound_norm, std::abs(l_[i] / E_[i]));
    } else {
      if (t & kLower) prim = std::max(prim, l_[i] / E_[i] - ax);
      if (t & kUpper) prim = std::max(prim, ax - u_[i] / E_[i]);
    }
  }
  double x_norm = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double xj = D_[j] * x_[j];
    x_norm = std::max(x_norm, std::abs(xj));
    if (box_type_[j] == kEquality) prim = std::max(prim, std::abs(xj - D_[j] * xl_[j]));
    if (box_type_[j] & kLower) prim = std::max(prim, D_[j] * xl_[j] - xj);
    if (box_type_[j] & kUpper) prim = std::max(prim, xj - D_[j] * xu_[j]);
  }
  prim_res_ = prim;
  prim_scale_ = std::max({ax_norm, bound_norm, has_box_ ? x_norm : 0.0});
  // Dual: (1/c) D^-1 rd.
  double dual = 0.0, px = 0.0, qn = 0.0, aty = 0.0, wn = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double s = 1.0 / (c_ * D_[j]);
    dual = std::max(dual, std::abs(rd_[j]) * s);
    px = std::max(px, std::abs(Px_[j]) * s);
    qn = std::max(qn, std::abs(q_[j]) * s);
    aty = std::max(aty, std::abs(Aty_[j]) * s);
    wn = std::max(wn, std::abs(work_n_[j]) * s);
  }
  dual_res_ = dual;
  dual_scale_ = std::max({px, qn, aty, wn});
  // Objectives (unscaled): f = (1/2 x'Px + q'x)/c, g = (-1/2 x'Px - b'y - sum beta z)/c.
  const double xPx = x_.dot(Px_);
  const double f = (0.5 * xPx + q_.dot(x_)) / c_;
  double support = 0.0;
  for (int i = 0; i < m_; ++i) {
    if (row_type_[i] == kEquality) support += l_[i] * y_[i];
    if (row_type_[i] & kLower) support -= l_[i] * zl_[i];
    if (row_type_[i] & kUpper) support += u_[i] * zu_[i];
  }
  for (int j = 0; j < n_; ++j) {
    if (box_type_[j] == kEquality) support += xl_[j] * bzu_[j];
    if (box_type_[j] & kLower) support -= xl_[j] * bzl_[j];
    if (box_type_[j] & kUpper) support += xu_[j] * bzu_[j];
  }
  const double g = (-0.5 * xPx - support) / c_;
  obj_ = f;
  gap_ = std::abs(f - g);
  // f - g = x'rd + s'z - (multipliers)'(primal residuals): the parts separately, so that they cannot cancel.
  xrd_ = std::abs(x_.dot(rd_)) / c_;
  double yrp = 0.0;
  for (int i = 0; i < m_; ++i) {
    if (row_type_[i] == kEquality) yrp += y_[i] * re_[i];
    yrp += zl_[i] * rsl_[i] + zu_[i] * rsu_[i];
  }
  for (int j = 0; j < n_; ++j) {
    if (box_type_[j] == kEquality) {
      yrp += bzu_[j] * rbsl_[j];
    } else {
      yrp += bzl_[j] * rbsl_[j] + bzu_[j] * rbsu_[j];
    }
  }
  yrp_ = std::abs(yrp) / c_;
  // Relative to the objective values themselves, constant included (what a user compares).
  gap_scale_ = std::max(std::abs(f + objective_constant_), std::abs(g + objective_constant_));
}

bool IpmSolver::converged() noexcept {
  // The gap test uses both |f - g| and the complementarity s'z: with a small but nonzero dual residual over many
  // variables, f - g can be small while the iterate is still far from optimal (LISWET6).
  const double gap_tol = settings_.eps_gap_abs + settings_.eps_gap_rel * gap_scale_;
  return prim_res_ <= settings_.eps_abs + settings_.eps_rel * prim_scale_ &&
         dual_res_ <= settings_.eps_abs + settings_.eps_rel * dual_scale_ && gap_ <= gap_tol && compl_ <= gap_tol &&
         (std::getenv("NOXRD") || (xrd_ + yrp_ + compl_ <= gap_tol));
}

bool IpmSolver::primalInfeasible() noexcept {
  // Certificate: multipliers (y, w) with A'y + w = 0 and a negative support function, relative to their size.
  double ynorm = 0.0;
  for (int i = 0; i < m_; ++i) ynorm = std::max(ynorm, std::abs(work_m_[i] * E_[i]));
  for (int j = 0; j < n_; ++j) ynorm = std::max(ynorm, std::abs(work_n_[j] / D_[j]));
  if (!(ynorm > 0.0)) return false;
  double residual = 0.0;
  for (int j = 0; j < n_; ++j) residual = std::max(residual, std::abs((Aty_[j] + work_n_[j]) / D_[j]));
  double support = 0.0;
  for (int i = 0; i < m_; ++i) {
    const double e = E_[i];
    if (row_type_[i] == kEquality) support += (l_[i] / e) * (y_[i] * e);
    if (row_type_[i] & kLower) support -= (l_[i] / e) * (zl_[i] * e);
    if (row_type_[i] & kUpper) support += (u_[i] / e) * (zu_[i] * e);
  }
  for (int j = 0; j < n_; ++j) {
    if (box_type_[j] == kEquality) support += xl_[j] * bzu_[j];
    if (box_type_[j] & kLower) support -= xl_[j] * bzl_[j];
    if (box_type_[j] & kUpper) support += xu_[j] * bzu_[j];
  }
  const double eps = settings_.eps_infeasible;
  return residual <= eps * ynorm && support < -eps * ynorm;
}

bool IpmSolver::dualInfeasible() noexcept {
  // Certificate: a direction dx with P dx = 0, q'dx < 0, A dx in the recession cone of the constraints.
  double dxn = 0.0;
  for (int j = 0; j < n_; ++j) dxn = std::max(dxn, std::abs(D_[j] * dx_[j]));
  if (!(dxn > 0.0)) return false;
  const double eps = settings_.eps_infeasible;
  double qdx = 0.0;
  for (int j = 0; j < n_; ++j) qdx += q_[j] * dx_[j];
  qdx /= c_;
  if (!(qdx < -eps * dxn)) return false;
  const double* Pv = P_.valuePtr();
  const double* Av = A_.valuePtr();
  work_n_.setZero();
  work_m_.setZero();
  for (int j = 0; j < n_; ++j) {
    for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
      const int i = P_.innerIndexPtr()[k];
      work_n_[i] += Pv[k] * dx_[j];
      if (i != j) work_n_[j] += Pv[k] * dx_[i];
    }
    for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) work_m_[A_.innerIndexPtr()[k]] += Av[k] * dx_[j];
  }
  for (int j = 0; j < n_; ++j) {
    if (std::abs(work_n_[j] / (c_ * D_[j])) > eps * dxn) return false;
    const double d = D_[j] * dx_[j];
    if (box_type_[j] == kEquality && std::abs(d) > eps * dxn) return false;
    if ((box_type_[j] & kLower) && d < -eps * dxn) return false;
    if ((box_type_[j] & kUpper) && d > eps * dxn) return false;
  }
  for (int i = 0; i < m_; ++i) {
    const double a = work_m_[i] / E_[i];
    if (row_type_[i] == kEquality && std::abs(a) > eps * dxn) return false;
    if ((row_type_[i] & kLower) && a < -eps * dxn) return false;
    if ((row_type_[i] & kUpper) && a > eps * dxn) return false;
  }
  return true;
}

// Residuals of the proximal subproblem at the current iterate (scaled): the stationarity residual gains
// rho (x - xi), every primal row (equality, side of an inequality, side of the box) gains -delta (multiplier - centre).
void IpmSolver::regularisedResiduals() noexcept {
  rxr_ = rd_ + rho_ * (x_ - xi_);
  for (int i = 0; i < m_; ++i) {
    const unsigned char t = row_type_[i];
    rer_[i] = t == kEquality ? re_[i] - delta_ * (y_[i] - lam_[i]) : 0.0;
    rslr_[i] = (t & kLower) ? rsl_[i] - delta_ * (zl_[i] - nul_[i]) : 0.0;
    rsur_[i] = (t & kUpper) ? rsu_[i] - delta_ * (zu_[i] - nuu_[i]) : 0.0;
  }
  for (int j = 0; j < n_; ++j) {
    const unsigned char t = box_type_[j];
    if (t == kEquality) {  // x_j - xl_j - delta (w_j - centre) with the free multiplier w_j in bzu_
      rbslr_[j] = rbsl_[j] - delta_ * (bzu_[j] - bnuu_[j]);
      rbsur_[j] = 0.0;
      continue;
    }
    rbslr_[j] = (t & kLower) ? rbsl_[j] - delta_ * (bzl_[j] - bnul_[j]) : 0.0;
    rbsur_[j] = (t & kUpper) ? rbsu_[j] - delta_ * (bzu_[j] - bnuu_[j]) : 0.0;
  }
}

// Right-hand side of the Newton system of the proximal subproblem. Complementarity target: s z = sigma_mu (the
// corrector adds the affine second-order term). For one side with c'x + s = beta form and its regularised
// residual r_s: c'dx + ds - delta dz = -r_s, z ds + s dz = -r_c, hence dz = (c'dx - t) / (d + delta) with
// t = -r_s + r_c / z, d = s / z. Rows: upper side c = a, lower side c = -a. Scalings come from scalings().
void IpmSolver::direction(bool corrector, double sigma_mu) noexcept {
  const double ds = sideDelta();
  rhs_.head(n_) = -rxr_;
  for (int j = 0; j < n_; ++j) {
    double v = 0.0;
    if (box_type_[j] == kEquality) v = -rbslr_[j] / delta_;  // dx_j - delta dw_j = -r
    if (box_type_[j] & kUpper) {
      const double rc = bsu_[j] * bzu_[j] + (corrector ? aff_dbsu_[j] * aff_dbzu_[j] - sigma_mu : 0.0);
      v += (-rbsur_[j] + rc / bzu_[j]) / (bsu_[j] / bzu_[j] + ds);
    }
    if (box_type_[j] & kLower) {
      const double rc = bsl_[j] * bzl_[j] + (corrector ? aff_dbsl_[j] * aff_dbzl_[j] - sigma_mu : 0.0);
      v -= (-rbslr_[j] + rc / bzl_[j]) / (bsl_[j] / bzl_[j] + ds);
    }
    vbox_[j] = v;
    rhs_[j] += v;
  }
  for (int i = 0; i < m_; ++i) {
    const unsigned char type = row_type_[i];
    if (type == kEquality) {
      rhs_[n_ + i] = -rer_[i];
      continue;
    }
    if (type == 0) {
      rhs_[n_ + i] = 0.0;
      continue;
    }
    double v = 0.0;
    if (type & kUpper) {
      const double rc = su_[i] * zu_[i] + (corrector ? aff_dsu_[i] * aff_dzu_[i] - sigma_mu : 0.0);
      v += (-rsur_[i] + rc / zu_[i]) / (su_[i] / zu_[i] + ds);
    }
    if (type & kLower) {
      const double rc = sl_[i] * zl_[i] + (corrector ? aff_dsl_[i] * aff_dzl_[i] - sigma_mu : 0.0);
      v -= (-rslr_[i] + rc / zl_[i]) / (sl_[i] / zl_[i] + ds);
    }
    rhs_[n_ + i] = v * Drow_[i];
  }
}

double IpmSolver::maxStep(const Eigen::VectorXd& v, const Eigen::VectorXd& dv, const unsigned char* mask,
                          unsigned char bit, int size) const noexcept {
  double a = 1.0;
  for (int k = 0; k < size; ++k) {
    if ((mask[k] & bit) && dv[k] < 0.0) a = std::min(a, -v[k] / dv[k]);
  }
  return a;
}

void IpmSolver::writeOutput(Status status, int iterations) noexcept {
  for (int j = 0; j < n_; ++j) x_out_[j] = D_[j] * x_[j];
  for (int i = 0; i < m_; ++i) {
    const double yi = row_type_[i] == kEquality ? y_[i] : zu_[i] - zl_[i];
    y_out_[i] = E_[i] * yi / c_;
  }
  if (has_box_) {
    for (int j = 0; j < n_; ++j) w_out_[j] = (bzu_[j] - bzl_[j]) / (c_ * D_[j]);
  }
  info_.status = status;
  info_.iterations = iterations;
  info_.objective = obj_ + objective_constant_;
  info_.primal_residual = prim_res_;
  info_.dual_residual = dual_res_;
  info_.duality_gap = gap_;
}


// After the KKT solve (solution in rhs_): the slack and multiplier steps of every side. The multiplier steps are
// taken from the KKT unknowns themselves (dy of each row; dw from the stationarity row), not from c'dx / (d + delta)
// alone: near the solution d = s / z tends to 0 and dividing by it would amplify the rounding errors of dx. Every
// step satisfies the regularised Newton equations exactly (up to the KKT solve's accuracy).
void IpmSolver::recover(bool corrector, double sigma_mu) noexcept {
  dx_ = rhs_.head(n_);
  const double* Av = A_.valuePtr();
  const double* Pv = P_.valuePtr();
  Adx_.setZero();
  Pdx_.setZero();
  Atdv_.setZero();
  for (int i = 0; i < m_; ++i) work_m_[i] = row_type_[i] != 0 ? rhs_[n_ + i] : 0.0;
  for (int j = 0; j < n_; ++j) {
    for (int k = A_.outerIndexPtr()[j]; k < A_.outerIndexPtr()[j + 1]; ++k) {
      const int i = A_.innerIndexPtr()[k];
      Adx_[i] += Av[k] * dx_[j];
      Atdv_[j] += Av[k] * work_m_[i];
    }
    for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
      const int i = P_.innerIndexPtr()[k];
      Pdx_[i] += Pv[k] * dx_[j];
      if (i != j) Pdx_[j] += Pv[k] * dx_[i];
    }
  }
  // (P + rho I) dx + A' dy in the proximal mode; the exact mode refines against the matrix without rho.
  work_n_ = Pdx_ + Atdv_;
  if (proximal_) work_n_ += rho_ * dx_;
  const double delta = sideDelta();
  auto rcOf = [&](double s, double z, double aff_ds, double aff_dz) {
    return s * z + (corrector ? aff_ds * aff_dz - sigma_mu : 0.0);
  };
  // dz of one side from c'dx (used only for the better-conditioned side of a two-sided constraint).
  auto dzOf = [&](double cdx, double s, double z, double r_s, double rc) {
    return (cdx - (-r_s + rc / z)) / (s / z + delta);
  };
  // Splits the total multiplier step dtot = dz_u - dz_l of a constraint between its sides.
  auto split = [&](unsigned char t, double total, double cdx, double su, double zu, double rsu, double rcu, double sl,
                   double zl, double rsl, double rcl, double& dzu, double& dzl) {
    if ((t & kUpper) && (t & kLower)) {
      if (su / zu >= sl / zl) {
        dzu = dzOf(cdx, su, zu, rsu, rcu);
        dzl = dzu - total;
      } else {
        dzl = dzOf(-cdx, sl, zl, rsl, rcl);
        dzu = total + dzl;
      }
    } else if (t & kUpper) {
      dzu = total;
      dzl = 0.0;
    } else if (t & kLower) {
      dzl = -total;
      dzu = 0.0;
    } else {
      dzu = dzl = 0.0;
    }
  };
  for (int i = 0; i < m_; ++i) {
    const unsigned char t = row_type_[i];
    if (t == kEquality || t == 0) {
      dy_[i] = t == kEquality ? rhs_[n_ + i] : 0.0;
      dsu_[i] = dzu_[i] = dsl_[i] = dzl_[i] = 0.0;
      continue;
    }
    dy_[i] = 0.0;
    const double rcu = (t & kUpper) ? rcOf(su_[i], zu_[i], aff_dsu_[i], aff_dzu_[i]) : 0.0;
    const double rcl = (t & kLower) ? rcOf(sl_[i], zl_[i], aff_dsl_[i], aff_dzl_[i]) : 0.0;
    split(t, rhs_[n_ + i], Adx_[i], su_[i], zu_[i], rsur_[i], rcu, sl_[i], zl_[i], rslr_[i], rcl, dzu_[i], dzl_[i]);
    dsu_[i] = (t & kUpper) ? (-rcu - su_[i] * dzu_[i]) / zu_[i] : 0.0;
    dsl_[i] = (t & kLower) ? (-rcl - sl_[i] * dzl_[i]) / zl_[i] : 0.0;
  }
  for (int j = 0; j < n_; ++j) {
    const unsigned char t = box_type_[j];
    if (t == 0) {
      dbsu_[j] = dbzu_[j] = dbsl_[j] = dbzl_[j] = 0.0;
      continue;
    }
    const double dw = -rxr_[j] - work_n_[j];  // stationarity: (P + rho I) dx + A'dy + dw = -rx
    if (t == kEquality) {  // the free multiplier of a fixed variable lives in bzu_
      dbzu_[j] = dw;
      dbsu_[j] = dbsl_[j] = dbzl_[j] = 0.0;
      continue;
    }
    const double rcu = (t & kUpper) ? rcOf(bsu_[j], bzu_[j], aff_dbsu_[j], aff_dbzu_[j]) : 0.0;
    const double rcl = (t & kLower) ? rcOf(bsl_[j], bzl_[j], aff_dbsl_[j], aff_dbzl_[j]) : 0.0;
    split(t, dw, dx_[j], bsu_[j], bzu_[j], rbsur_[j], rcu, bsl_[j], bzl_[j], rbslr_[j], rcl, dbzu_[j], dbzl_[j]);
    dbsu_[j] = (t & kUpper) ? (-rcu - bsu_[j] * dbzu_[j]) / bzu_[j] : 0.0;
    dbsl_[j] = (t & kLower) ? (-rcl - bsl_[j] * dbzl_[j]) / bzl_[j] : 0.0;
  }
}

// Unscaled dual residual ||P x + q + A'y + w||_inf after a step of length ap in x and ad in the multipliers: it is
// linear in both, rd + ap P dx + ad (A' dy + dw), so it is exact without forming the new iterate.
double IpmSolver::dualResidualAfter(double ap, double ad) const noexcept {
  double r = 0.0;
  for (int j = 0; j < n_; ++j) {
    const double v = rd_[j] + ap * Pdx_[j] + ad * (Atdv_[j] + dbzu_[j] - dbzl_[j]);
    r = std::max(r, std::abs(v) / (c_ * D_[j]));
  }
  return r;
}

// Proximal-point bookkeeping after a step (PIQP): a centre moves to the iterate when the matching unregularised
// residual decreased by 5% (or is already within tolerance); the regularisations shrink with the relative decrease
// of mu, faster when the centre moved.
void IpmSolver::updateProximal(double mu_prev) noexcept {
  if (!proximal_) {  // exact mode: centres at the iterate, regularisation relaxed to its floor
    centresAtIterate();
    rho_ = std::max(kExactReg, rho_ * 0.1);
    delta_ = std::max(kExactReg, delta_ * 0.1);
    return;
  }
  const double mu_rate = mu_prev > 0.0 ? std::max(0.0, (mu_prev - mu_) / mu_prev) : 0.0;
  const bool dual_ok = dual_res_ <= settings_.eps_abs + settings_.eps_rel * dual_scale_;
  const bool prim_ok = prim_res_ <= settings_.eps_abs + settings_.eps_rel * prim_scale_;
  const double rate_p = num_sides_ > 0 ? mu_rate : 0.9;
  if (dual_res_ < 0.95 * prev_dual_ || dual_ok) {
    xi_ = x_;
    rho_ = std::max(reg_limit_, (1.0 - rate_p) * rho_);
  } else {
    ++no_primal_update_;
    rho_ = std::max(reg_limit_, (1.0 - 0.666 * rate_p) * rho_);
  }
  if (prim_res_ < 0.95 * prev_prim_ || prim_ok) {
    lam_ = y_;
    nul_ = zl_;
    nuu_ = zu_;
    bnul_ = bzl_;
    bnuu_ = bzu_;
    delta_ = std::max(reg_limit_, (1.0 - rate_p) * delta_);
  } else {
    ++no_dual_update_;
    delta_ = std::max(reg_limit_, (1.0 - 0.666 * rate_p) * delta_);
  }
  prev_prim_ = prim_res_;
  prev_dual_ = dual_res_;
}

// The predictor-corrector iterations from the current start; it counts iterations over both phases. In the exact
// mode, two consecutive steps shorter than kStallStep (or a failed factorisation) end the phase as stalled.
Status IpmSolver::iterate(Clock::time_point t0, int& it, bool& stalled) noexcept {
  stalled = false;
  Status status = Status::kMaxIterations;
  const int first = it;
  int short_steps = 0;
  double mu_prev = 0.0;
  const unsigned char* rt = row_type_.data();
  const unsigned char* bt = box_type_.data();
  for (;; ++it) {
    residuals();
    if (settings_.verbose) {
      std::printf("ipm %3d  obj %+.8e  prim %.2e  dual %.2e  gap %.2e  mu %.2e  rho %.0e  delta %.0e  x'rd %.1e  "
                  "y'rp %.1e  s'z %.1e\n",
                  it, obj_, prim_res_, dual_res_, gap_, mu_, rho_, delta_, xrd_, yrp_, compl_);
    }
    if (!std::isfinite(prim_res_) || !std::isfinite(dual_res_) || !std::isfinite(mu_)) {
      status = Status::kNumericalError;
      stalled = !proximal_;
      break;
    }
    if (converged()) {
      status = Status::kSolved;
      break;
    }
    if (it > first && primalInfeasible()) {
      status = Status::kPrimalInfeasible;
      break;
    }
    if (it >= settings_.max_iterations) break;
    if (std::chrono::duration<double>(Clock::now() - t0).count() > settings_.time_limit) {
      status = Status::kTimeLimit;
      break;
    }
    if (it > first) {
      updateProximal(mu_prev);
    } else {
      prev_prim_ = prim_res_;
      prev_dual_ = dual_res_;
    }
    // Predictor.
    if (!factorise()) {
      if (settings_.verbose) std::printf("ipm: factorisation failed (rho %.1e, delta %.1e)\n", rho_, delta_);
      status = Status::kNumericalError;
      stalled = !proximal_;
      break;
    }
    regularisedResiduals();  // after factorise(): it may have raised rho and delta
    direction(false, 0.0);
    solveKkt(rhs_);
    recover(false, 0.0);
    if (it > first && dualInfeasible()) {
      status = Status::kDualInfeasible;
      break;
    }
    double ap = std::min({maxStep(sl_, dsl_, rt, kLower, m_), maxStep(su_, dsu_, rt, kUpper, m_),
                          maxStep(bsl_, dbsl_, bt, kLower, n_), maxStep(bsu_, dbsu_, bt, kUpper, n_)});
    double ad = std::min({maxStep(zl_, dzl_, rt, kLower, m_), maxStep(zu_, dzu_, rt, kUpper, m_),
                          maxStep(bzl_, dbzl_, bt, kLower, n_), maxStep(bzu_, dbzu_, bt, kUpper, n_)});
    double sigma_mu = 0.0;
    if (num_sides_ > 0) {
      double sz = 0.0;
      for (int i = 0; i < m_; ++i) {
        if (rt[i] & kLower) sz += (sl_[i] + ap * dsl_[i]) * (zl_[i] + ad * dzl_[i]);
        if (rt[i] & kUpper) sz += (su_[i] + ap * dsu_[i]) * (zu_[i] + ad * dzu_[i]);
      }
      for (int j = 0; j < n_; ++j) {
        if (bt[j] & kLower) sz += (bsl_[j] + ap * dbsl_[j]) * (bzl_[j] + ad * dbzl_[j]);
        if (bt[j] & kUpper) sz += (bsu_[j] + ap * dbsu_[j]) * (bzu_[j] + ad * dbzu_[j]);
      }
      const double mu_aff = sz / num_sides_;
      const double sigma = std::max(std::getenv("SIGMIN") ? std::atof(std::getenv("SIGMIN")) : 0.0, std::pow(std::min(1.0, mu_aff / mu_), 3));
      sigma_mu = sigma * mu_;
      // Corrector with the same factorisation.
      aff_dsl_ = dsl_;
      aff_dzl_ = dzl_;
      aff_dsu_ = dsu_;
      aff_dzu_ = dzu_;
      aff_dbsl_ = dbsl_;
      aff_dbzl_ = dbzl_;
      aff_dbsu_ = dbsu_;
      aff_dbzu_ = dbzu_;
      direction(true, sigma_mu);
      solveKkt(rhs_);
      recover(true, sigma_mu);
      ap = std::min({maxStep(sl_, dsl_, rt, kLower, m_), maxStep(su_, dsu_, rt, kUpper, m_),
                     maxStep(bsl_, dbsl_, bt, kLower, n_), maxStep(bsu_, dbsu_, bt, kUpper, n_)});
      ad = std::min({maxStep(zl_, dzl_, rt, kLower, m_), maxStep(zu_, dzu_, rt, kUpper, m_),
                     maxStep(bzl_, dbzl_, bt, kLower, n_), maxStep(bzu_, dbzu_, bt, kUpper, n_)});
    }
    const double tau = kFractionToBoundary;
    ap = std::min(1.0, tau * ap);
    ad = std::min(1.0, tau * ad);
    if (!is_lp_ && ap != ad) {
      // Separate step lengths in a QP couple through P dx: keep them only when the dual residual does not suffer.
      const double a = std::min(ap, ad);
      bool keep = proximal_;
      const int rule = std::getenv("SEPRULE") ? std::atoi(std::getenv("SEPRULE")) : 0;
      if (keep && rule > 0) {
        const double r_sep = dualResidualAfter(ap, ad);
        const double r_joint = dualResidualAfter(a, a);
        if (rule == 1) keep = r_sep <= r_joint;
        if (rule == 2) keep = r_sep <= std::max(r_joint, (1.0 - 0.1 * a) * dual_res_);
        if (rule == 3) keep = r_sep <= std::max(r_joint, 0.1 * (settings_.eps_abs + settings_.eps_rel * dual_scale_));
        if (rule == 4) keep = false;
      }
      if (!keep) ap = ad = a;
    }
    if (!proximal_) {
      short_steps = std::min(ap, ad) < kStallStep ? short_steps + 1 : 0;
      if (short_steps >= 2) {
        if (settings_.verbose) std::printf("ipm: exact mode stalled (steps %.1e, %.1e)\n", ap, ad);
        status = Status::kNumericalError;
        stalled = true;
        ++it;
        break;
      }
    }
    if (settings_.verbose) {
      Eigen::Index jmax = 0;
      const double dxmax = n_ > 0 ? dx_.cwiseAbs().maxCoeff(&jmax) : 0.0;
      std::printf("      step primal %.3e dual %.3e sigma_mu %.2e |dx| %.2e at %d (box %d, x %.2e)\n", ap, ad, sigma_mu,
                  dxmax, static_cast<int>(jmax), n_ > 0 ? box_type_[jmax] : 0, n_ > 0 ? x_[jmax] : 0.0);
    }
    mu_prev = mu_;
    x_ += ap * dx_;
    sl_ += ap * dsl_;
    su_ += ap * dsu_;
    bsl_ += ap * dbsl_;
    bsu_ += ap * dbsu_;
    y_ += ad * dy_;
    zl_ += ad * dzl_;
    zu_ += ad * dzu_;
    bzl_ += ad * dbzl_;
    bzu_ += ad * dbzu_;
  }
  return status;
}

void IpmSolver::centresAtIterate() noexcept {
  xi_ = x_;
  lam_ = y_;
  nul_ = zl_;
  nuu_ = zu_;
  bnul_ = bzl_;
  bnuu_ = bzu_;
}

Status IpmSolver::solve(const Problem& problem) noexcept {
  const auto t0 = Clock::now();
  if (!setup_done_ || !loadAndScale(problem)) {
    info_ = Info{};
    info_.status = Status::kInvalidInput;
    return info_.status;
  }
  int it = 0;
  bool stalled = false;
  Status status = Status::kMaxIterations;
  for (int phase = 0; phase < 2; ++phase) {
    proximal_ = phase == 1;
    initialPoint();
    iterating_ = true;
    if (proximal_) {
      rho_ = kRhoInit;
      delta_ = kDeltaInit;
    }
    reg_limit_ = kRegLimit;
    no_primal_update_ = no_dual_update_ = 0;
    centresAtIterate();
    if (settings_.verbose) std::printf("ipm: %s mode\n", proximal_ ? "proximal" : "exact");
    status = iterate(t0, it, stalled);
    if (!stalled || it >= settings_.max_iterations) break;
  }
  if (status == Status::kMaxIterations || status == Status::kTimeLimit) {
    const double k = 1e3;
    if (prim_res_ <= k * (settings_.eps_abs + settings_.eps_rel * prim_scale_) &&
        dual_res_ <= k * (settings_.eps_abs + settings_.eps_rel * dual_scale_) &&
        gap_ <= k * (settings_.eps_gap_abs + settings_.eps_gap_rel * gap_scale_) &&
        compl_ <= k * (settings_.eps_gap_abs + settings_.eps_gap_rel * gap_scale_)) {
      status = Status::kSolvedInaccurate;
    }
  }
  writeOutput(status, std::min(it, settings_.max_iterations));
  info_.solve_time = std::chrono::duration<double>(Clock::now() - t0).count();
  return status;
}

}  // namespace

std::unique_ptr<Solver> makeIpmSolver() { return std::make_unique<IpmSolver>(); }

}  // namespace locoman::qp
