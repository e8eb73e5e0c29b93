// The `ipm` back-end: a primal-dual interior-point method (Mehrotra predictor-corrector plus
// Gondzio's multiple centrality correctors) for
//     min 1/2 x'Px + q'x  s.t.  l <= Ax <= u,  xl <= x <= xu,
// on the quasi-definite KKT system
//     [ P + rho I + W_box   A'  ] [dx]   [r_x]
//     [ A                  -D   ] [dy] = [r_y]
// factorised by SparseLdl (sparse_ldl.hpp: AMD ordering, symbolic analysis and the choice of a
// simplicial or a supernodal kernel once at setup, numeric refactorisation every iteration on the
// same pattern). The full system is kept rather than a reduced one (inequality rows eliminated into
// the (1,1) block): that is cheaper only where A has few columns or chains of rows (DUALC*, KSIP,
// LISWET, STADAT: half the size) and much dearer where A has long rows (QSHIP04L 800x the
// factorisation flops, PRIMAL*), and it would divide the multiplier steps by s/z (see
// docs/qp_ipm.md). Every finite side of a row or
// of the box carries a slack s > 0 and a multiplier z > 0. The sides of a row are condensed into
// one KKT row, D = 1 / sum_sides 1/(s/z + d_s); equality rows get D = delta; the box sides are
// condensed into the diagonal, W_box = sum_sides 1/(s/z + d_s); a fixed variable (xl = xu) is an
// equality with 1/delta on the diagonal. The multiplier steps are recovered from the KKT unknowns
// (dy of each row, dw from the stationarity row), not by dividing by s/z, which tends to 0.
//
// Two modes, d_s being the dual regularisation of the inequality sides:
// - exact: d_s = 0, rho = delta relax to 1e-9, iterative refinement against the factorised matrix,
//   near the end against the unregularised one. The directions are (nearly) exact Newton directions: fast and accurate on well-posed
//   problems, and needed where the dual is badly conditioned (LISWET: any d_s slows it down).
// - regularised: the primal-dual regularisation of Friedlander & Orban (2012), a proximal point
//   step centred at the current iterate: +rho on the primal diagonal, -delta on every dual row
//   (d_s = delta included), and the direction is that of the regularised system. The multiplier
//   steps stay bounded by residual / delta even where the active rows are dependent or no
//   strictly feasible point exists (LP-derived problems such as QSC205 and QRECIPE, or a'x <= b
//   and a'x >= b given as two rows), where exact directions blow up and the steps collapse. rho
//   and delta start at 1e-6 and 1e-4 and shrink with the relative decrease of mu (the rule of
//   PIQP, Schwan et al. 2023) down to 1e-13.
// solve() runs the exact mode first. When it stalls (two consecutive steps shorter than 5e-4, more
// than two factorisations that needed a raised regularisation, a failed factorisation or
// non-finite iterates) the regularised mode goes on from the stalled iterate (a fresh start only
// after non-finite iterates; going on took 15 % fewer iterations than restarting on the
// implicit-equality problems of the unit tests, all solved either way); max_iterations bounds the
// iterations of both modes together. LP-derived problems (inequalities
// and at least 75% of the columns without a P entry, as QSHELL, QGROW22 or QSCFXM2) start in the
// regularised mode directly, and fall back to the exact mode only on a numerical failure: on such
// problems the exact mode stalls often (dependent active rows) and the switch (then a restart from
// a fresh point) doubled their iterations.
//
// In both modes a factorisation counts as failed, and rho and delta are raised by 10 before
// refactorising, when a pivot has the wrong sign or when the KKT solve leaves a relative residual
// above 1e-5. Mehrotra's corrector is followed by up to three centrality correctors (Colombo &
// Gondzio 2008), each kept only if it lengthens the step. A corrector costs one KKT solve, so the
// exact mode uses them only where the factorisation costs at least 20 solves (flops of the
// numeric factorisation over 2 nnz(L) + nnz(K)): where it is cheap (LISWET, STADAT, YAO), the
// solves of the correctors cost more than the iterations they save. The regularised mode uses them
// where the factorisation costs at least 10 solves, and in the iterations whose corrected step is
// shorter than 0.3: on the cheap factorisations of most LP-derived problems (QSTANDAT, QSEBA,
// QSCAGR25) the solves cost more than the iterations they save (8 % less time on the
// regularised-mode problems of the set than with correctors everywhere), but where the steps are
// short they halve the iterations (QCAPRI 79 -> 44, QSHARE1B 40 -> 26). A QP takes one step length
// for the primal and dual variables (an LP two).
//
// KKT solves refine against the factorised matrix until the residual is below 1e-14 relative to
// the right-hand side in the regularised mode and for the start; in the exact mode below 1e-9,
// tightened to 1e-4 mu near the end (down to 1e-14), and from there (mu < 1e-5) against the unregularised matrix
// (rho left out of the columns, delta out of the equality rows; the factorised one is the preconditioner), so that
// the last directions are the Newton directions, not those of the regularised system: the primal regularisation
// had left a floor of about rho |dx| in the dual residual (HS268 14 iterations against PIQP's 8, now 10; over the 80
// problems 1272/1435/1743 -> 1270/1426/1728 at 1e-4/1e-6/1e-8, none more). Against the unregularised matrix from
// the first iteration the counts were 1269/1424/1673 (QFFFFF80 163 -> 109 at 1e-8), but its refinement converges
// slowly while mu is large (STADAT2 +3.9 % instructions at 1e-6, LISWET1 +1.0 %; -2.7 % and +0.2 % this way). The
// looser tolerance changes almost no
// iteration count on the set but skips most refinement steps (LISWET fails from 1e-7 on), the
// tighter one near the end keeps the last steps accurate (QPILOTNO stalls without it). The
// regularised mode refines to 1e-10, and to 1e-14 for the rest of the solve from the first step
// that raises mu: most problems need no more (half the solves of 1e-14 throughout), QBEACONF
// fails below 1e-13 without that switch. In the exact mode, when the predictor's solve met the
// tolerance without refinement, the corrector solves on the same factorisation skip the residual
// check. The last residual of a solve gives A dx and P dx + A'dy to the recovery of the steps
// (the off-diagonal part of K times the solution), so that a checked solve costs no products.
//
// The start is a regularised least-squares point shifted into the interior (Mehrotra). The data are
// equilibrated (modified Ruiz on [P A'; A 0], then a cost scaling that only scales down); every
// tolerance is checked on the original, unscaled problem: primal and dual residuals, the gap |f - g| and, so that the
// objective and not only the residuals is accurate, the sum of the parts of the gap,
// sum |x_j rd_j| + sum |z_i r_i| + s'z, against half the gap tolerance. Primal and dual
// infeasibility are detected from certificates built from the dual iterates and the primal
// directions. In the exact mode P x, A x and A'y are not recomputed each iteration but updated from the
// accepted step (A dx and P_off dx + A'dy are the off-diagonal part of K times the KKT solution, which the
// last solve formed), recomputed by products every 10 iterations and before any verdict (solved,
// infeasible, the last iteration), so that the rounding drift of the updates cannot fake convergence.
// After setup, solve() allocates nothing.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "qp/solvers.hpp"
#include "qp/sparse_ldl.hpp"

namespace locoman::qp {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kFractionToBoundary = 0.995;
constexpr int kRuizIterations = 15;
constexpr int kRefinementSteps = 3;
// Refinement tolerances (residual relative to the right-hand side), see the header comment.
constexpr double kRefineTolTight = 1e-14;
constexpr double kRefineTolExact = 1e-9;
constexpr double kRefineTolMu = 1e-4;
constexpr double kRefineTolReg = 1e-10;
// LP-derived problems: at least this fraction of the columns have no P entry.
constexpr double kLinearColumnFraction = 0.75;
// Regularisation (scaled problem). Exact mode: rho and delta start at 1e-8 and relax to kExactReg.
// Regularised mode: they start at kRhoInit / kDeltaInit and shrink with mu down to kRegLimit.
// Failed factorisations raise both (at most to kRegMax).
constexpr double kExactReg = 1e-9;
constexpr double kRhoInit = 1e-6;
constexpr double kDeltaInit = 1e-4;
constexpr double kRegLimit = 1e-13;
constexpr double kRegMax = 1e-2;
// A failed factorisation raises rho and delta by this factor (not the floor kRegLimit: a raised floor kept the
// regularisation, and with it a floor of the dual residual of about rho |dx|, high for the rest of the solve:
// QBEACONF failed, QSHARE1B took 68 iterations with 100 and a raised floor; 13 and 19 with 10).
constexpr double kRaiseFactor = 10.0;
// A KKT solve whose relative residual exceeds kMaxSolveError fails its factorisation; at most
// kSolveAttempts factorisations per iteration.
constexpr double kMaxSolveError = 1e-5;
constexpr int kSolveAttempts = 4;
// Exact mode stalled: two consecutive steps shorter than kStallStep, or more than kMaxExactRetries
// factorisations that needed a raised regularisation.
constexpr double kStallStep = 5e-4;
constexpr int kMaxExactRetries = 2;
// Gondzio's multiple centrality correctors (Colombo & Gondzio 2008): up to kMaxCorrectors per
// iteration; each aims at a step longer by kMccStep, is kept if it gains kMccGain * kMccStep, and
// pulls the complementarity products into [kMccLow, kMccHigh] * sigma mu.
constexpr int kMaxCorrectors = 3;
// Exact mode: centrality correctors only when the factorisation costs at least this many solves.
constexpr double kMinCorrectorCostRatio = 20.0;
// Regularised mode: where the factorisation costs at least this many solves, or where the corrected
// step is shorter than kMccShortStepReg.
constexpr double kMinCorrectorCostRatioReg = 10.0;
constexpr double kMccShortStepReg = 0.3;
constexpr double kMccStep = 0.1;
constexpr double kMccGain = 0.1;
constexpr double kMccLow = 0.1;
constexpr double kMccHigh = 10.0;
// P x, A x and A'y are updated from the steps and recomputed by products every kExactProductsPeriod iterations (and
// before any verdict: solved, infeasible, the iteration limit).
constexpr int kExactProductsPeriod = 10;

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
  void raiseRegularisation() noexcept;
  void updateRegularisation(double mu_prev) noexcept;
  void stepLengths(double& ap, double& ad) const noexcept;
  double muAfter(double ap, double ad) const noexcept;
  void centralityCorrectors(double sigma_mu, double& ap, double& ad) noexcept;
  void swapSaved() noexcept {
    dx_.swap(sav_dx_);
    dy_.swap(sav_dy_);
    dsl_.swap(sav_dsl_);
    dzl_.swap(sav_dzl_);
    dsu_.swap(sav_dsu_);
    dzu_.swap(sav_dzu_);
    dbsl_.swap(sav_dbsl_);
    dbzl_.swap(sav_dbzl_);
    dbsu_.swap(sav_dbsu_);
    dbzu_.swap(sav_dbzu_);
    kv_.swap(sav_kv_);  // the products of the direction, for the update of P x, A x and A'y
  }
  Status iterate(Clock::time_point t0, int& it, bool& stalled) noexcept;
  // Dual regularisation of the sides of inequalities: delta in the regularised mode, none in the
  // exact mode.
  double sideDelta() const noexcept { return regularised_ ? delta_ : 0.0; }
  // In place: rhs (nk) -> solution (nk). The predictor's solve (first on a new factorisation)
  // always checks its residual; see the header comment.
  double solveKkt(Eigen::VectorXd& rhs_sol, bool predictor = false) noexcept;
  // res = b - K v (K the factorised matrix), the off-diagonal part of K v into kv_; returns |res|_inf.
  double kktResidual(const Eigen::VectorXd& v, const Eigen::VectorXd& b, Eigen::VectorXd& res) noexcept;
  // The off-diagonal part of K v only, into kv_ (the first pass of kktResidual()).
  void kktOffDiagonal(const Eigen::VectorXd& v) noexcept;
  // exact: P x, A x and A'y by products (else, when valid, as updated by the last step; see iterate()).
  void residuals(bool exact) noexcept;
  // P x, A x and A'y += the accepted step's products (A dx and P dx + A'dy from the KKT solve's kv_).
  void updateProducts(double ap, double ad) noexcept;
  void direction(bool corrector, double sigma_mu) noexcept;
  bool converged() noexcept;
  bool primalInfeasible() noexcept;
  bool dualInfeasible() noexcept;
  void writeOutput(Status status, int iterations) noexcept;
  void recover(bool corrector, double sigma_mu) noexcept;
  // Complementarity residual r_c of one side: s z, plus in the corrector the affine second-order
  // term, minus the centring target and the centrality correctors' target.
  static double complementarity(double s, double z, double aff_ds, double aff_dz, double cor,
                                bool corrector, double sigma_mu) noexcept {
    return s * z + (corrector ? aff_ds * aff_dz - sigma_mu - cor : 0.0);
  }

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
  // For the unscaled measures of residuals(), without divisions: 1/E, 1/(c D), l/E, u/E, D xl, D xu.
  Eigen::VectorXd inv_E_, inv_cD_, l_un_, u_un_, xl_un_, xu_un_;
  Eigen::VectorXd work_n_, work_m_;
  Eigen::VectorXd ruiz_n_, ruiz_m_;  // loadAndScale(): the column and row maxima of the equilibration
  std::vector<unsigned char> row_type_, box_type_;
  int num_sides_ = 0;
  bool is_lp_ = false;
  bool linear_columns_ = false;  // LP-derived: at least kLinearColumnFraction of the columns P-free
  double objective_constant_ = 0.0;
  // Off-diagonal part of the last K v of kktResidual(), [P_off v_x + A' v_y; A v_x], valid for the solution the last
  // solveKkt() returned when kv_valid_ (recover() takes A dx and P dx + A' dy from it); the diagonal of K and of P.
  // kdiag_: the diagonal of the matrix that the KKT solves refine against: that of the factorised K, except in the
  // exact mode once mu < 1e-5, where it leaves out the regularisation (rho on the columns, delta on the equality rows), see
  // solveKkt().
  Eigen::VectorXd kv_, kdiag_, pdiag_;
  bool kv_valid_ = false;
  Eigen::VectorXd sav_kv_;  // kv_ of the saved direction (centrality correctors)
  // Px_, Ax_, Aty_ hold the products of the current iterate (products_valid_), computed by a pass over P and A
  // (products_exact_) or updated from the steps since (updates_since_exact_ of them). Free rows have no entries in K,
  // so their A x is not in kv_: with free rows the products are always recomputed.
  bool products_valid_ = false, products_exact_ = false;
  int updates_since_exact_ = 0;
  int num_free_rows_ = 0;
  // Some variable has a finite bound (else the box passes are skipped: a problem may carry bounds that are all
  // infinite, as the LISWET files).
  bool box_sides_ = false;
  // Regularised mode: the solves refine to kRefineTolTight (else kRefineTolReg), see the header comment.
  bool tight_refinement_ = false;
  bool cor_dirty_ = false;  // cor_* hold targets of centrality correctors

  // KKT upper triangle in CSC form (original ordering; the factorisation permutes), and its factorisation.
  std::vector<int> Kp_, Ki_;
  std::vector<double> Kx_, Kx_base_;
  std::vector<int> slot_p_, slot_a_, slot_diag_;
  SparseLdl ldl_;
  double rho_ = 1e-8, delta_ = 1e-8;
  bool kx_loaded_ = false;  // Kx_ holds the off-diagonal values of this solve (factorise() updates the diagonal)
  // factorise(): scalings from the iterates (else the fixed scalings of the start).
  bool iterating_ = false;
  bool regularised_ = false;  // regularised mode (else: exact mode), see the header comment
  // Factorisations that needed a raised regularisation, in the current mode.
  int retried_factorisations_ = 0;
  // Flops of the numeric factorisation over those of one KKT solve with its residual (setup).
  double factor_cost_ratio_ = 0.0;
  // The predictor's solve on the current factorisation met the tolerance without refinement.
  bool solve_trusted_ = false;

  // Iterates (scaled space). Rows: y (equality multipliers), sl/zl (lower sides), su/zu (upper
  // sides).
  Eigen::VectorXd x_, y_, sl_, zl_, su_, zu_, bsl_, bzl_, bsu_, bzu_;
  // Directions.
  Eigen::VectorXd dx_, dy_, dsl_, dzl_, dsu_, dzu_, dbsl_, dbzl_, dbsu_, dbzu_;
  Eigen::VectorXd aff_dsl_, aff_dzl_, aff_dsu_, aff_dzu_, aff_dbsl_, aff_dbzl_, aff_dbsu_,
      aff_dbzu_;
  // Centrality correctors: extra complementarity targets of each side, and a copy of the accepted
  // direction.
  Eigen::VectorXd cor_sl_, cor_su_, cor_bsl_, cor_bsu_;
  Eigen::VectorXd sav_dx_, sav_dy_, sav_dsl_, sav_dzl_, sav_dsu_, sav_dzu_, sav_dbsl_, sav_dbzl_,
      sav_dbsu_, sav_dbzu_;
  // Residuals (scaled): rd (n), re (m, equality rows), side residuals.
  Eigen::VectorXd rd_, re_, rsl_, rsu_, rbsl_, rbsu_;
  Eigen::VectorXd Px_, Ax_, Aty_;
  Eigen::VectorXd Drow_, Wbox_, rhs_, sol_, res_, tmp_nk_;
  Eigen::VectorXd x_out_, y_out_, w_out_;
  double mu_ = 0.0;
  // Unscaled residuals of the current iterate.
  double prim_res_ = 0.0, dual_res_ = 0.0, gap_ = 0.0, obj_ = 0.0, compl_ = 0.0;
  double xrd_ = 0.0,
         yrp_ = 0.0;  // sum |x_j rd_j| and sum |multiplier * primal residual| (unscaled)
  double prim_scale_ = 0.0, dual_scale_ = 0.0, gap_scale_ = 0.0;
  double support_ = 0.0;  // the support function of the multipliers (scaled; residuals())
  // Constant parts of the residuals' scales (loadAndScale()): max |q_j| / (c D_j), max |l_i| / E_i of the equalities.
  double q_norm_ = 0.0, eq_bound_norm_ = 0.0;
};

// ------------------------------------------------------------------------------------------------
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
  ruiz_n_.resize(n_);
  ruiz_m_.resize(m_);
  row_type_.assign(m_, 0);
  box_type_.assign(n_, 0);

  // KKT upper triangle in CSC, rows ascending, duplicates merged, and the slot of every source entry: column j < n
  // holds P's column j and the diagonal, column n + i row i of A (its columns ascending) and the diagonal.
  {
    const int* Pp = P_.outerIndexPtr();
    const int* Pi = P_.innerIndexPtr();
    const int* Ap = A_.outerIndexPtr();
    const int* Ai = A_.innerIndexPtr();
    // Rows of A: for each row, the entries (column, nonzero index) in increasing column order.
    std::vector<int> rp(m_ + 1, 0), rk(A_.nonZeros());
    for (int k = 0; k < A_.nonZeros(); ++k) ++rp[Ai[k] + 1];
    for (int i = 0; i < m_; ++i) rp[i + 1] += rp[i];
    {
      std::vector<int> next(rp.begin(), rp.end() - 1);
      for (int j = 0; j < n_; ++j) {
        for (int k = Ap[j]; k < Ap[j + 1]; ++k) rk[next[Ai[k]]++] = k;
      }
    }
    std::vector<int> col_j(A_.nonZeros());  // column of each A nonzero
    for (int j = 0; j < n_; ++j) {
      for (int k = Ap[j]; k < Ap[j + 1]; ++k) col_j[k] = j;
    }
    Kp_.assign(nk_ + 1, 0);
    Ki_.clear();
    Ki_.reserve(P_.nonZeros() + A_.nonZeros() + nk_);
    slot_p_.assign(P_.nonZeros(), -1);
    slot_a_.assign(A_.nonZeros(), -1);
    slot_diag_.assign(nk_, -1);
    std::vector<std::pair<int, int>> col;  // (row, source) of one column; source >= 0: P nonzero, < 0: A nonzero
    auto emit = [&](int j) {
      // Rows are ascending already for problems built by the QPS reader or the builder; sort otherwise.
      bool sorted = true;
      for (size_t t = 1; t < col.size() && sorted; ++t) sorted = col[t].first > col[t - 1].first;
      if (!sorted) std::stable_sort(col.begin(), col.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      for (size_t t = 0; t < col.size(); ++t) {
        if (t == 0 || col[t].first != col[t - 1].first) Ki_.push_back(col[t].first);
        const int slot = static_cast<int>(Ki_.size()) - 1;
        if (col[t].second >= 0) {
          slot_p_[col[t].second] = slot;
        } else {
          slot_a_[-1 - col[t].second] = slot;
        }
      }
      if (Ki_.empty() || static_cast<int>(Ki_.size()) == Kp_[j] || Ki_.back() != j) Ki_.push_back(j);
      slot_diag_[j] = static_cast<int>(Ki_.size()) - 1;
      Kp_[j + 1] = static_cast<int>(Ki_.size());
    };
    for (int j = 0; j < n_; ++j) {
      col.clear();
      for (int k = Pp[j]; k < Pp[j + 1]; ++k) col.emplace_back(Pi[k], k);
      emit(j);
    }
    for (int i = 0; i < m_; ++i) {
      col.clear();
      for (int t = rp[i]; t < rp[i + 1]; ++t) col.emplace_back(col_j[rk[t]], -1 - rk[t]);
      emit(n_ + i);
    }
    Kx_.assign(Ki_.size(), 0.0);
    Kx_base_.assign(Ki_.size(), 0.0);
  }

  // Ordering, symbolic analysis and the choice of the numeric kernel, once.
  {
    std::vector<signed char> sign(nk_, 1);
    for (int i = 0; i < m_; ++i) sign[n_ + i] = -1;
    if (!ldl_.analyse(nk_, Kp_.data(), Ki_.data(), sign.data())) {
      info_.status = Status::kNumericalError;
      return info_.status;
    }
    factor_cost_ratio_ =
        ldl_.flops() / (2.0 * static_cast<double>(ldl_.factorNonZeros()) + Kp_[nk_] + 1.0);
  }

  auto vec = [](Eigen::VectorXd& v, int size) { v = Eigen::VectorXd::Zero(size); };
  for (auto* v : {&x_, &dx_, &rd_, &Px_, &Aty_, &Wbox_, &x_out_, &cor_bsl_, &cor_bsu_, &sav_dx_,
                  &sav_dbsl_, &sav_dbzl_, &sav_dbsu_, &sav_dbzu_}) {
    vec(*v, n_);
  }
  for (auto* v : {&bsl_, &bzl_, &bsu_, &bzu_, &dbsl_, &dbzl_, &dbsu_, &dbzu_, &aff_dbsl_,
                  &aff_dbzl_, &aff_dbsu_, &aff_dbzu_, &rbsl_, &rbsu_}) {
    vec(*v, n_);
  }
  for (auto* v : {&y_,      &sl_,     &zl_,     &su_,      &zu_,      &dy_,      &dsl_,
                  &dzl_,    &dsu_,    &dzu_,    &aff_dsl_, &aff_dzl_, &aff_dsu_, &aff_dzu_,
                  &re_,     &rsl_,    &rsu_,    &Ax_,      &Drow_,    &y_out_,
                  &cor_sl_, &cor_su_, &sav_dy_, &sav_dsl_, &sav_dzl_, &sav_dsu_, &sav_dzu_}) {
    vec(*v, m_);
  }
  for (auto* v : {&rhs_, &sol_, &res_, &tmp_nk_, &kv_, &sav_kv_, &kdiag_}) vec(*v, nk_);
  vec(pdiag_, n_);
  for (auto* v : {&inv_cD_, &xl_un_, &xu_un_}) vec(*v, n_);
  for (auto* v : {&inv_E_, &l_un_, &u_un_}) vec(*v, m_);
  w_out_ = has_box_ ? Eigen::VectorXd::Zero(n_) : Eigen::VectorXd();
  setup_done_ = true;
  info_.setup_time = std::chrono::duration<double>(Clock::now() - t0).count();
  info_.status = Status::kSolved;
  return info_.status;
}

// ------------------------------------------------------------------------------------------------
// Values: copy, classify the constraints, equilibrate.

bool IpmSolver::loadAndScale(const Problem& p) noexcept {
  if (p.n != n_ || p.m != m_ || p.P.nonZeros() != P_.nonZeros() ||
      p.A.nonZeros() != A_.nonZeros() || p.hasBox() != has_box_ || p.q.size() != n_ ||
      p.l.size() != m_ || p.u.size() != m_) {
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
  num_free_rows_ = 0;
  box_sides_ = false;
  products_valid_ = false;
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
    if (t == 0) ++num_free_rows_;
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
      if (lo == hi)
        t = kEquality;  // a fixed variable: an equality with a free multiplier, no slack
    } else {
      xl_[j] = -kInf;
      xu_[j] = kInf;
    }
    box_type_[j] = t;
    if (t != 0) box_sides_ = true;
    num_sides_ += (t & kLower ? 1 : 0) + (t & kUpper ? 1 : 0);
  }

  // LP-derived (the regularised mode first): inequalities, and most columns without a P entry.
  {
    work_n_.setZero();
    for (int j = 0; j < n_; ++j) {
      for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
        if (Pv[k] != 0.0) work_n_[j] = work_n_[P_.innerIndexPtr()[k]] = 1.0;
      }
    }
    linear_columns_ = num_sides_ > 0 && n_ - work_n_.sum() >= kLinearColumnFraction * n_;
  }

  // Modified Ruiz equilibration of [P A'; A 0] (as OSQP), then cost scaling. The scaling pass of one iteration also
  // takes the column and row maxima for the next (one pass over P and A per iteration instead of two; the same
  // values, since the maximum of a set does not depend on the order).
  D_.setOnes();
  E_.setOnes();
  c_ = 1.0;
  {
    const int* Pp = P_.outerIndexPtr();
    const int* Pi = P_.innerIndexPtr();
    const int* Ap = A_.outerIndexPtr();
    const int* Ai = A_.innerIndexPtr();
    double* cmax = ruiz_n_.data();  // max |entry| of each column of [P A'; A 0] (the first n) and row (the last m)
    double* rmax = ruiz_m_.data();
    double* cs = work_n_.data();  // this iteration's scale factors
    double* rs = work_m_.data();
    ruiz_n_.setZero();
    ruiz_m_.setZero();
    for (int j = 0; j < n_; ++j) {
      for (int k = Pp[j]; k < Pp[j + 1]; ++k) {
        const int i = Pi[k];
        const double a = std::abs(Pv[k]);
        cmax[j] = std::max(cmax[j], a);
        cmax[i] = std::max(cmax[i], a);
      }
      for (int k = Ap[j]; k < Ap[j + 1]; ++k) {
        const int i = Ai[k];
        const double a = std::abs(Av[k]);
        cmax[j] = std::max(cmax[j], a);
        rmax[i] = std::max(rmax[i], a);
      }
    }
    for (int it = 0; it < kRuizIterations; ++it) {
      double change = 0.0;
      for (int j = 0; j < n_; ++j) {
        const double v = cmax[j] < 1e-4 ? 1.0 : 1.0 / std::sqrt(std::min(cmax[j], 1e4));
        cs[j] = v;
        change = std::max(change, std::abs(1.0 - v));
        cmax[j] = 0.0;
      }
      for (int i = 0; i < m_; ++i) {
        const double v = rmax[i] < 1e-4 ? 1.0 : 1.0 / std::sqrt(std::min(rmax[i], 1e4));
        rs[i] = v;
        change = std::max(change, std::abs(1.0 - v));
        rmax[i] = 0.0;
      }
      for (int j = 0; j < n_; ++j) {
        for (int k = Pp[j]; k < Pp[j + 1]; ++k) {
          const int i = Pi[k];
          Pv[k] *= cs[i] * cs[j];
          const double a = std::abs(Pv[k]);
          cmax[j] = std::max(cmax[j], a);
          cmax[i] = std::max(cmax[i], a);
        }
        for (int k = Ap[j]; k < Ap[j + 1]; ++k) {
          const int i = Ai[k];
          Av[k] *= rs[i] * cs[j];
          const double a = std::abs(Av[k]);
          cmax[j] = std::max(cmax[j], a);
          rmax[i] = std::max(rmax[i], a);
        }
      }
      D_.array() *= work_n_.array();
      E_.array() *= work_m_.array();
      if (change < 1e-3) break;
    }
  }
  // Cost scaling: make the largest of the mean column norm of P and ||q||_inf about 1 where it is larger; a
  // small cost is not scaled up (STADAT2 and STADAT3, scaled up by 360 and 740, took 55 and 66 iterations, now 15).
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
    c_ = std::min(1.0, 1.0 / std::min(s, 1e4));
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
  eq_bound_norm_ = 0.0;
  for (int i = 0; i < m_; ++i) {
    inv_E_[i] = 1.0 / E_[i];
    l_un_[i] = l_[i] / E_[i];
    u_un_[i] = u_[i] / E_[i];
    if (row_type_[i] == kEquality) eq_bound_norm_ = std::max(eq_bound_norm_, std::abs(l_un_[i]));
  }
  q_norm_ = 0.0;
  for (int j = 0; j < n_; ++j) {
    inv_cD_[j] = 1.0 / (c_ * D_[j]);
    xl_un_[j] = D_[j] * xl_[j];
    xu_un_[j] = D_[j] * xu_[j];
    q_norm_ = std::max(q_norm_, std::abs(q_[j]) * inv_cD_[j]);
  }
  // The steps of absent sides stay 0 (recover() does not write them): zero every direction once per solve, since
  // the constraint types may differ from the last solve's.
  for (auto* v : {&dsl_, &dzl_, &dsu_, &dzu_, &aff_dsl_, &aff_dzl_, &aff_dsu_, &aff_dzu_, &sav_dsl_, &sav_dzl_,
                  &sav_dsu_, &sav_dzu_, &dbsl_, &dbzl_, &dbsu_, &dbzu_, &aff_dbsl_, &aff_dbzl_, &aff_dbsu_, &aff_dbzu_,
                  &sav_dbsl_, &sav_dbzl_, &sav_dbsu_, &sav_dbzu_, &dy_, &sav_dy_}) {
    v->setZero();
  }
  // The constant part of the KKT values: P and A (free rows contribute nothing).
  std::fill(Kx_base_.begin(), Kx_base_.end(), 0.0);
  for (int k = 0; k < P_.nonZeros(); ++k) Kx_base_[slot_p_[k]] += Pv[k];
  for (int k = 0; k < A_.nonZeros(); ++k) {
    if (row_type_[A_.innerIndexPtr()[k]] != 0) Kx_base_[slot_a_[k]] += Av[k];
  }
  for (int j = 0; j < n_; ++j) pdiag_[j] = Kx_base_[slot_diag_[j]];
  kx_loaded_ = false;  // new values: factorise() copies all of Kx_base_ once
  return true;
}

// ------------------------------------------------------------------------------------------------
// Linear algebra.

bool IpmSolver::factorise() noexcept {
  solve_trusted_ = false;  // a new factorisation: its first solve checks its residual
  for (int attempt = 0; attempt < 8; ++attempt) {
    if (iterating_) {
      scalings();
    } else {
      for (int i = 0; i < m_; ++i) {
        if (row_type_[i] == kEquality) Drow_[i] = delta_;
      }
    }
    // Only the diagonal of K changes between factorisations: the off-diagonal values are copied once per
    // solve, and the factorisation is told which entries changed.
    const bool full = !kx_loaded_;
    if (full) std::copy(Kx_base_.begin(), Kx_base_.end(), Kx_.begin());
    kx_loaded_ = true;
    // The exact mode refines against the unregularised matrix once its tolerance tightens with mu (header).
    const bool exact = iterating_ && !regularised_ && kRefineTolMu * mu_ < kRefineTolExact;
    for (int j = 0; j < n_; ++j) {
      const int k = slot_diag_[j];
      Kx_[k] = Kx_base_[k] + (rho_ + Wbox_[j]);
      kdiag_[j] = exact ? Kx_base_[k] + Wbox_[j] : Kx_[k];
    }
    for (int i = 0; i < m_; ++i) {
      const int k = slot_diag_[n_ + i];
      Kx_[k] = Kx_base_[k] - Drow_[i];
      kdiag_[n_ + i] = exact && row_type_[i] == kEquality ? Kx_base_[k] : Kx_[k];
    }
    const bool ok = nk_ == 0 || ldl_.factor(Kx_.data(), full ? nullptr : slot_diag_.data(), nk_);
    if (ok) {
      if (attempt > 0) ++retried_factorisations_;
      return true;
    }
    // Wrong inertia or a zero pivot: raise the regularisation and refactorise.
    raiseRegularisation();
  }
  return false;
}

void IpmSolver::raiseRegularisation() noexcept {
  if (settings_.verbose) std::printf("ipm: raising the regularisation (rho %.1e, delta %.1e)\n", rho_, delta_);
  rho_ = std::min(kRegMax, rho_ * kRaiseFactor);
  delta_ = std::min(kRegMax, delta_ * kRaiseFactor);
}

// KKT scalings of the current iterate: box sides condensed into the (1,1) block, the sides of a row
// into one (2,2) entry. Each side contributes 1 / (s/z + delta): the dual proximal term keeps the
// entry bounded by 1/delta.
void IpmSolver::scalings() noexcept {
  const double ds = sideDelta();
  for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {  // else W_box = 0 throughout (initialPoint())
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

double IpmSolver::kktResidual(const Eigen::VectorXd& v, const Eigen::VectorXd& b, Eigen::VectorXd& res) noexcept {
  // K stored as its upper triangle, the diagonal last in each column: the factorised matrix's off-diagonal part, and
  // the diagonal kdiag_ (the exact mode's without its regularisation). The off-diagonal part goes to kv_ (see
  // recover()). One pass then gives res = b - (kv + diag v) and its infinity norm.
  kktOffDiagonal(v);
  const double* vp = v.data();
  const double* kv = kv_.data();
  const double* kd = kdiag_.data();
  const double* bp = b.data();
  double* rp = res.data();
  double norm = 0.0;
  for (int j = 0; j < nk_; ++j) {
    const double r = bp[j] - (kv[j] + kd[j] * vp[j]);
    rp[j] = r;
    norm = std::max(norm, std::abs(r));
  }
  return norm;
}

void IpmSolver::kktOffDiagonal(const Eigen::VectorXd& v) noexcept {
  // Column j is the first to touch kv_[j] (the columns before it hold rows < j only), so kv_ needs no zeroing.
  const int* Kp = Kp_.data();
  const int* Ki = Ki_.data();
  const double* Kx = Kx_.data();
  const double* vp = v.data();
  double* kv = kv_.data();
  for (int j = 0; j < nk_; ++j) {
    const double vj = vp[j];
    double s = 0.0;
    const int last = Kp[j + 1] - 1;
    for (int k = Kp[j]; k < last; ++k) {
      const int i = Ki[k];
      kv[i] += Kx[k] * vj;
      s += Kx[k] * vp[i];
    }
    kv[j] = s;
  }
}

double IpmSolver::solveKkt(Eigen::VectorXd& b, bool predictor) noexcept {
  // Solve, refine against the factorised matrix (the exact mode near the end: the unregularised one, kdiag_). Returns
  // the residual of the returned solution relative to the right-hand side (infinity norms); 0 for an unchecked corrector solve.
  kv_valid_ = false;
  if (!predictor && solve_trusted_) {  // unchecked: recover() forms the products
    ldl_.solve(b.data());
    return 0.0;
  }
  tmp_nk_ = b;  // the right-hand side
  ldl_.solve(b.data());
  const double tol =
      regularised_ || !iterating_
          ? (regularised_ && iterating_ && !tight_refinement_ ? kRefineTolReg : kRefineTolTight)
          : std::max(kRefineTolTight, std::min(kRefineTolExact, kRefineTolMu * mu_));
  kv_valid_ = true;  // the last kktResidual() below is of the returned solution
  if (predictor) solve_trusted_ = !regularised_;
  const double bnorm = tmp_nk_.lpNorm<Eigen::Infinity>();
  double last = kInf;
  bool refined = false;  // b changed since the last residual
  for (int r = 0; r < kRefinementSteps; ++r) {
    const double rn = kktResidual(b, tmp_nk_, res_);
    refined = false;
    if (!(rn < last) || rn <= tol * (1.0 + bnorm)) {
      last = rn;
      break;
    }
    last = rn;
    solve_trusted_ = false;
    ldl_.solve(res_.data());
    b += res_;
    refined = true;
  }
  if (refined || kRefinementSteps == 0) {
    last = kktResidual(b, tmp_nk_, res_);
  }
  return bnorm > 0.0 ? last / bnorm : last;
}

// ------------------------------------------------------------------------------------------------
// Iterates.

void IpmSolver::initialPoint() noexcept {
  // Least-squares start: min 1/2 x'Px + q'x + 1/2 sum over sides (c'x - target)^2, equalities
  // nearly enforced.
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
      rhs_[n_ + i] =
          (t == (kLower | kUpper)) ? 0.5 * (l_[i] + u_[i]) : (t & kLower ? l_[i] : u_[i]);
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

void IpmSolver::residuals(bool exact) noexcept {
  // Four passes: the row multipliers; the products P x, A x and A'y (one pass over each column of
  // P and A); every measure of the rows; every measure of the columns and boxes with the parts of
  // the objective. The unscaled measures multiply by reciprocals kept from loadAndScale() (no
  // division in these passes). The first two only when the products are not known from the last step (see
  // iterate()): the row pass then forms the row multipliers.
  const double* Pv = P_.valuePtr();
  const double* Av = A_.valuePtr();
  const int* Pp = P_.outerIndexPtr();
  const int* Pi = P_.innerIndexPtr();
  const int* Ap = A_.outerIndexPtr();
  const int* Ai = A_.innerIndexPtr();
  const unsigned char* rt = row_type_.data();
  const unsigned char* bt = box_type_.data();
  // Full row multipliers into work_m_, box multipliers into work_n_.
  const bool products = exact || !products_valid_ || num_free_rows_ > 0;
  if (products) {
    for (int i = 0; i < m_; ++i) work_m_[i] = rt[i] == kEquality ? y_[i] : zu_[i] - zl_[i];
    Px_.setZero();
    Ax_.setZero();
    for (int j = 0; j < n_; ++j) {
      const double xj = x_[j];
      for (int k = Pp[j]; k < Pp[j + 1]; ++k) {
        const int i = Pi[k];
        Px_[i] += Pv[k] * xj;
        if (i != j) Px_[j] += Pv[k] * x_[i];
      }
      double aty = 0.0;
      for (int k = Ap[j]; k < Ap[j + 1]; ++k) {
        const int i = Ai[k];
        Ax_[i] += Av[k] * xj;
        aty += Av[k] * work_m_[i];
      }
      Aty_[j] = aty;
    }
    products_valid_ = products_exact_ = true;
    updates_since_exact_ = 0;
  }
  // Rows. Primal measures unscaled: (Ax)_i / E_i against l, u.
  double sz = 0.0, prim = 0.0, support = 0.0, yrp = 0.0, ax_norm = 0.0;
  for (int i = 0; i < m_; ++i) {
    const unsigned char t = rt[i];
    const double axs = Ax_[i];
    if (!products) work_m_[i] = t == kEquality ? y_[i] : zu_[i] - zl_[i];
    const double ax = axs * inv_E_[i];
    ax_norm = std::max(ax_norm, std::abs(ax));
    if (t == kEquality) {
      re_[i] = axs - l_[i];
      rsl_[i] = rsu_[i] = 0.0;
      prim = std::max(prim, std::abs(ax - l_un_[i]));
      support += l_[i] * y_[i];
      yrp += std::abs(y_[i] * re_[i]);
      continue;
    }
    re_[i] = 0.0;
    rsl_[i] = (t & kLower) ? sl_[i] - axs + l_[i] : 0.0;
    rsu_[i] = (t & kUpper) ? su_[i] + axs - u_[i] : 0.0;
    if (t & kLower) {
      sz += sl_[i] * zl_[i];
      prim = std::max(prim, l_un_[i] - ax);
      support -= l_[i] * zl_[i];
    }
    if (t & kUpper) {
      sz += su_[i] * zu_[i];
      prim = std::max(prim, ax - u_un_[i]);
      support += u_[i] * zu_[i];
    }
    yrp += std::abs(zl_[i] * rsl_[i]) + std::abs(zu_[i] * rsu_[i]);
  }
  // Columns: the dual residual rd = P x + q + A'y + w, its unscaled measures (1/c) D^-1 rd, and the
  // box sides (unscaled: D_j x_j against xl, xu).
  // The objective's parts x'Px, q'x and sum |x_j rd_j| in the same pass.
  double x_norm = 0.0, dual = 0.0, px = 0.0, aty = 0.0, wn = 0.0;
  double xPx = 0.0, qx = 0.0, xrd = 0.0;
  for (int j = 0; j < n_; ++j) {
    const unsigned char t = bt[j];
    const double xj = x_[j];
    const double w = bzu_[j] - bzl_[j];
    work_n_[j] = w;
    const double r = Px_[j] + q_[j] + Aty_[j] + w;
    rd_[j] = r;
    xPx += xj * Px_[j];
    qx += q_[j] * xj;
    xrd += std::abs(xj * r);
    const double sc = inv_cD_[j];
    dual = std::max(dual, std::abs(r) * sc);
    px = std::max(px, std::abs(Px_[j]) * sc);
    aty = std::max(aty, std::abs(Aty_[j]) * sc);
    wn = std::max(wn, std::abs(w) * sc);
    const double xun = D_[j] * xj;
    x_norm = std::max(x_norm, std::abs(xun));
    if (!box_sides_) continue;  // no box side: nothing below adds or is read (direction() and recover() skip them)
    if (t == kEquality) {
      rbsl_[j] = xj - xl_[j];
      rbsu_[j] = 0.0;
      prim = std::max(prim, std::abs(xun - xl_un_[j]));
      support += xl_[j] * bzu_[j];
      yrp += std::abs(bzu_[j] * rbsl_[j]);
      continue;
    }
    rbsl_[j] = (t & kLower) ? bsl_[j] - xj + xl_[j] : 0.0;
    rbsu_[j] = (t & kUpper) ? bsu_[j] + xj - xu_[j] : 0.0;
    if (t & kLower) {
      sz += bsl_[j] * bzl_[j];
      prim = std::max(prim, xl_un_[j] - xun);
      support -= xl_[j] * bzl_[j];
    }
    if (t & kUpper) {
      sz += bsu_[j] * bzu_[j];
      prim = std::max(prim, xun - xu_un_[j]);
      support += xu_[j] * bzu_[j];
    }
    yrp += std::abs(bzl_[j] * rbsl_[j]) + std::abs(bzu_[j] * rbsu_[j]);
  }
  mu_ = num_sides_ > 0 ? sz / num_sides_ : 0.0;
  support_ = support;
  compl_ = sz / c_;  // unscaled s'z
  prim_res_ = prim;
  prim_scale_ = std::max({ax_norm, eq_bound_norm_, has_box_ ? x_norm : 0.0});
  dual_res_ = dual;
  dual_scale_ = std::max({px, q_norm_, aty, wn});
  // Objectives (unscaled): f = (1/2 x'Px + q'x)/c, g = (-1/2 x'Px - b'y - sum beta z)/c.
  const double f = (0.5 * xPx + qx) / c_;
  const double g = (-0.5 * xPx - support) / c_;
  obj_ = f;
  gap_ = std::abs(f - g);
  // f - g = x'rd + s'z - (multipliers)'(primal residuals): the parts separately, so that they
  // cannot cancel.
  xrd_ = xrd / c_;
  yrp_ = yrp / c_;
  // Relative to the objective values themselves, constant included (what a user compares).
  gap_scale_ = std::max(std::abs(f + objective_constant_), std::abs(g + objective_constant_));
}

bool IpmSolver::converged() noexcept {
  // Besides the residuals, |f - g| and the sum of its parts, sum |x_j rd_j| + sum |z_i r_i| + s'z:
  // those parts can cancel in f - g while the objective is still off (LISWET2, LISWET6, QBEACONF),
  // their sum bounds the objective's error. Half the gap tolerance leaves a margin for the part
  // that the current iterate only estimates (x'rd stands for x*'rd).
  const double gap_tol = settings_.eps_gap_abs + settings_.eps_gap_rel * gap_scale_;
  return prim_res_ <= settings_.eps_abs + settings_.eps_rel * prim_scale_ &&
         dual_res_ <= settings_.eps_abs + settings_.eps_rel * dual_scale_ && gap_ <= gap_tol &&
         xrd_ + yrp_ + compl_ <= 0.5 * gap_tol;
}

bool IpmSolver::primalInfeasible() noexcept {
  // Certificate: multipliers (y, w) with A'y + w = 0 and a negative support function, relative to
  // their size. The support function's sign from residuals() first: when it is not negative, no pass here.
  if (!(support_ < 0.0)) return false;
  double ynorm = 0.0;
  for (int i = 0; i < m_; ++i) ynorm = std::max(ynorm, std::abs(work_m_[i] * E_[i]));
  for (int j = 0; j < n_; ++j) ynorm = std::max(ynorm, std::abs(work_n_[j] / D_[j]));
  if (!(ynorm > 0.0)) return false;
  // A'y + w of a feasible problem's iterates is about -(P x + q), far from 0: the first column above the bound
  // decides (the maximum only grows), without the rest of this pass or the support function's.
  const double eps = settings_.eps_infeasible;
  const double bound = eps * ynorm;
  for (int j = 0; j < n_; ++j) {
    if (!(std::abs((Aty_[j] + work_n_[j]) / D_[j]) <= bound)) return false;
  }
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
  return support < -eps * ynorm;
}

bool IpmSolver::dualInfeasible() noexcept {
  // Certificate: a direction dx with P dx = 0, q'dx < 0, A dx in the recession cone of the
  // constraints. The cheap conditions first: the box from dx, the rows from A dx (the off-diagonal
  // part of K times the predictor's solution, kept by recover(); free rows have no condition), the
  // product P dx last.
  double dxn = 0.0;
  for (int j = 0; j < n_; ++j) dxn = std::max(dxn, std::abs(D_[j] * dx_[j]));
  if (!(dxn > 0.0)) return false;
  const double eps = settings_.eps_infeasible;
  double qdx = 0.0;
  for (int j = 0; j < n_; ++j) qdx += q_[j] * dx_[j];
  qdx /= c_;
  if (!(qdx < -eps * dxn)) return false;
  for (int j = 0; j < n_; ++j) {
    const double d = D_[j] * dx_[j];
    if (box_type_[j] == kEquality && std::abs(d) > eps * dxn) return false;
    if ((box_type_[j] & kLower) && d < -eps * dxn) return false;
    if ((box_type_[j] & kUpper) && d > eps * dxn) return false;
  }
  for (int i = 0; i < m_; ++i) {
    const double a = kv_[n_ + i] / E_[i];
    if (row_type_[i] == kEquality && std::abs(a) > eps * dxn) return false;
    if ((row_type_[i] & kLower) && a < -eps * dxn) return false;
    if ((row_type_[i] & kUpper) && a > eps * dxn) return false;
  }
  const double* Pv = P_.valuePtr();
  work_n_.setZero();
  for (int j = 0; j < n_; ++j) {
    for (int k = P_.outerIndexPtr()[j]; k < P_.outerIndexPtr()[j + 1]; ++k) {
      const int i = P_.innerIndexPtr()[k];
      work_n_[i] += Pv[k] * dx_[j];
      if (i != j) work_n_[j] += Pv[k] * dx_[i];
    }
  }
  for (int j = 0; j < n_; ++j) {
    if (std::abs(work_n_[j] / (c_ * D_[j])) > eps * dxn) return false;
  }
  return true;
}

// Right-hand side of the Newton system. Complementarity target: s z = sigma_mu (the corrector adds
// the affine second-order term and the centrality correctors' targets, see complementarity()).
// For one side in the form c'x + s = beta with residual r_s:
//     c'dx + ds - delta_s dz = -r_s,   z ds + s dz = -r_c,
// hence dz = (c'dx - t) / (d + delta_s) with t = -r_s + r_c / z, d = s / z, delta_s = sideDelta().
// Rows: upper side c = a, lower side c = -a; box sides c = +-e_j. Scalings come from scalings().
void IpmSolver::direction(bool corrector, double sigma_mu) noexcept {
  const double ds = sideDelta();
  if (!box_sides_) {
    for (int j = 0; j < n_; ++j) rhs_[j] = -rd_[j];
  }
  for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {
    double v = 0.0;
    if (box_type_[j] == kEquality) v = -rbsl_[j] / delta_;  // dx_j - delta dw_j = -(x_j - xl_j)
    if (box_type_[j] & kUpper) {
      const double rc = complementarity(bsu_[j], bzu_[j], aff_dbsu_[j], aff_dbzu_[j], cor_bsu_[j],
                                        corrector, sigma_mu);
      v += (-rbsu_[j] + rc / bzu_[j]) / (bsu_[j] / bzu_[j] + ds);
    }
    if (box_type_[j] & kLower) {
      const double rc = complementarity(bsl_[j], bzl_[j], aff_dbsl_[j], aff_dbzl_[j], cor_bsl_[j],
                                        corrector, sigma_mu);
      v -= (-rbsl_[j] + rc / bzl_[j]) / (bsl_[j] / bzl_[j] + ds);
    }
    rhs_[j] = -rd_[j] + v;
  }
  for (int i = 0; i < m_; ++i) {
    const unsigned char type = row_type_[i];
    if (type == kEquality) {
      rhs_[n_ + i] = -re_[i];
      continue;
    }
    if (type == 0) {
      rhs_[n_ + i] = 0.0;
      continue;
    }
    double v = 0.0;
    if (type & kUpper) {
      const double rc = complementarity(su_[i], zu_[i], aff_dsu_[i], aff_dzu_[i], cor_su_[i],
                                        corrector, sigma_mu);
      v += (-rsu_[i] + rc / zu_[i]) / (su_[i] / zu_[i] + ds);
    }
    if (type & kLower) {
      const double rc = complementarity(sl_[i], zl_[i], aff_dsl_[i], aff_dzl_[i], cor_sl_[i],
                                        corrector, sigma_mu);
      v -= (-rsl_[i] + rc / zl_[i]) / (sl_[i] / zl_[i] + ds);
    }
    rhs_[n_ + i] = v * Drow_[i];
  }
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

// After the KKT solve (solution in rhs_): the slack and multiplier steps of every side. The
// multiplier steps are taken from the KKT unknowns themselves (dy of each row; dw from the
// stationarity row), not from c'dx / (d + delta) alone: near the solution d = s / z tends to 0 and
// dividing by it would amplify the rounding errors of dx. Every step satisfies the regularised
// Newton equations exactly (up to the KKT solve's accuracy).
void IpmSolver::recover(bool corrector, double sigma_mu) noexcept {
  // An unchecked solve: the product with K here. (Taking kv = b - diag(K) sol from the KKT equations instead saved
  // 1 % of LISWET1's instructions and lost QFFFFF80 at 1e-8.)
  if (!kv_valid_) kktOffDiagonal(rhs_);
  // A dx, and (P + rho I) dx + A' dy in the regularised mode; the exact mode takes the steps of the unregularised
  // system. Both from the off-diagonal part of K times the solution (free rows have no entries in K, their dy = 0).
  const double rho = regularised_ ? rho_ : 0.0;
  const double delta = sideDelta();
  // dz of one side from c'dx (used only for the better-conditioned side of a two-sided constraint).
  auto dzOf = [&](double cdx, double s, double z, double r_s, double rc) {
    return (cdx - (-r_s + rc / z)) / (s / z + delta);
  };
  // Splits the total multiplier step dtot = dz_u - dz_l of a constraint between its sides.
  auto split = [&](unsigned char t, double total, double cdx, double su, double zu, double rsu,
                   double rcu, double sl, double zl, double rsl, double rcl, double& dzu,
                   double& dzl) {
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
    // The steps of absent sides are 0 already (loadAndScale()), and dy_ of an inequality or a free row.
    if (t == kEquality) {
      dy_[i] = rhs_[n_ + i];
      continue;
    }
    if (t == 0) continue;
    const double rcu = (t & kUpper) ? complementarity(su_[i], zu_[i], aff_dsu_[i], aff_dzu_[i],
                                                      cor_su_[i], corrector, sigma_mu)
                                    : 0.0;
    const double rcl = (t & kLower) ? complementarity(sl_[i], zl_[i], aff_dsl_[i], aff_dzl_[i],
                                                      cor_sl_[i], corrector, sigma_mu)
                                    : 0.0;
    split(t, rhs_[n_ + i], kv_[n_ + i], su_[i], zu_[i], rsu_[i], rcu, sl_[i], zl_[i], rsl_[i], rcl,
          dzu_[i], dzl_[i]);
    if (t & kUpper) dsu_[i] = (-rcu - su_[i] * dzu_[i]) / zu_[i];
    if (t & kLower) dsl_[i] = (-rcl - sl_[i] * dzl_[i]) / zl_[i];
  }
  if (!box_sides_) {
    for (int j = 0; j < n_; ++j) dx_[j] = rhs_[j];
  }
  for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {
    const unsigned char t = box_type_[j];
    dx_[j] = rhs_[j];
    if (t == 0) continue;
    const double dw = -rd_[j] - (kv_[j] + (pdiag_[j] + rho) * dx_[j]);  // stationarity: (P + rho I) dx + A'dy + dw = -rd
    if (t == kEquality) {  // the free multiplier of a fixed variable lives in bzu_
      dbzu_[j] = dw;
      continue;
    }
    const double rcu = (t & kUpper) ? complementarity(bsu_[j], bzu_[j], aff_dbsu_[j], aff_dbzu_[j],
                                                      cor_bsu_[j], corrector, sigma_mu)
                                    : 0.0;
    const double rcl = (t & kLower) ? complementarity(bsl_[j], bzl_[j], aff_dbsl_[j], aff_dbzl_[j],
                                                      cor_bsl_[j], corrector, sigma_mu)
                                    : 0.0;
    split(t, dw, dx_[j], bsu_[j], bzu_[j], rbsu_[j], rcu, bsl_[j], bzl_[j], rbsl_[j], rcl, dbzu_[j],
          dbzl_[j]);
    if (t & kUpper) dbsu_[j] = (-rcu - bsu_[j] * dbzu_[j]) / bzu_[j];
    if (t & kLower) dbsl_[j] = (-rcl - bsl_[j] * dbzl_[j]) / bzl_[j];
  }
}

// Regularisation after a step. Exact mode: rho and delta relax by 10 per iteration to kExactReg.
// Regularised mode: both shrink with the relative decrease of mu (PIQP's rule), to kRegLimit.
void IpmSolver::updateRegularisation(double mu_prev) noexcept {
  if (!regularised_) {
    rho_ = std::max(kExactReg, rho_ * 0.1);
    delta_ = std::max(kExactReg, delta_ * 0.1);
    return;
  }
  double rate = 0.9;  // no inequality: no mu to follow
  if (num_sides_ > 0) rate = mu_prev > 0.0 ? std::max(0.0, (mu_prev - mu_) / mu_prev) : 0.0;
  rho_ = std::max(kRegLimit, (1.0 - rate) * rho_);
  delta_ = std::max(kRegLimit, (1.0 - rate) * delta_);
}

// Longest steps in (0, 1] that keep the slacks (primal) and the side multipliers (dual)
// nonnegative.
void IpmSolver::stepLengths(double& ap, double& ad) const noexcept {
  double a = 1.0, b = 1.0;
  auto side = [&](double sv, double dsv, double zv, double dzv) {
    if (dsv < 0.0) a = std::min(a, -sv / dsv);
    if (dzv < 0.0) b = std::min(b, -zv / dzv);
  };
  for (int i = 0; i < m_; ++i) {
    const unsigned char t = row_type_[i];
    if (t & kLower) side(sl_[i], dsl_[i], zl_[i], dzl_[i]);
    if (t & kUpper) side(su_[i], dsu_[i], zu_[i], dzu_[i]);
  }
  for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {  // no finite bound: no column has a side
    const unsigned char t = box_type_[j];
    if (t & kLower) side(bsl_[j], dbsl_[j], bzl_[j], dbzl_[j]);
    if (t & kUpper) side(bsu_[j], dbsu_[j], bzu_[j], dbzu_[j]);
  }
  ap = a;
  ad = b;
}

// The products of the next iterate from those of this one and the accepted direction's kv_ (the off-diagonal part
// of K times [dx; dy], kktResidual()): A dx = kv_ of the rows, P_off dx + A'dy = kv_ of the columns (dy the KKT
// unknown of a row: its multiplier step, zu - zl for an inequality), P_off dx from one pass over P. An LP has no P
// (its explicit zeros give 0 exactly) and separate step lengths for x and the multipliers.
void IpmSolver::updateProducts(double ap, double ad) noexcept {
  const double* kv = kv_.data();
  for (int i = 0; i < m_; ++i) Ax_[i] += ap * kv[n_ + i];
  if (is_lp_) {
    for (int j = 0; j < n_; ++j) Aty_[j] += ad * kv[j];
  } else {
    // P_off dx into work_n_, column by column from the upper triangle: column j is the first to touch entry j.
    const double* Pv = P_.valuePtr();
    const int* Pp = P_.outerIndexPtr();
    const int* Pi = P_.innerIndexPtr();
    const double* dx = dx_.data();
    double* pdx = work_n_.data();
    for (int j = 0; j < n_; ++j) {
      const double dxj = dx[j];
      double s = 0.0;
      for (int k = Pp[j]; k < Pp[j + 1]; ++k) {
        const int i = Pi[k];
        if (i == j) continue;
        pdx[i] += Pv[k] * dxj;
        s += Pv[k] * dx[i];
      }
      pdx[j] = s;
    }
    for (int j = 0; j < n_; ++j) {
      Px_[j] += ap * (pdx[j] + pdiag_[j] * dx[j]);
      Aty_[j] += ad * (kv[j] - pdx[j]);
    }
  }
  products_exact_ = false;
  ++updates_since_exact_;
}

// Mean complementarity s'z / (number of sides) after steps ap (slacks) and ad (multipliers).
double IpmSolver::muAfter(double ap, double ad) const noexcept {
  double sz = 0.0;
  for (int i = 0; i < m_; ++i) {
    if (row_type_[i] & kLower) sz += (sl_[i] + ap * dsl_[i]) * (zl_[i] + ad * dzl_[i]);
    if (row_type_[i] & kUpper) sz += (su_[i] + ap * dsu_[i]) * (zu_[i] + ad * dzu_[i]);
  }
  for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {
    if (box_type_[j] & kLower) sz += (bsl_[j] + ap * dbsl_[j]) * (bzl_[j] + ad * dbzl_[j]);
    if (box_type_[j] & kUpper) sz += (bsu_[j] + ap * dbsu_[j]) * (bzu_[j] + ad * dbzu_[j]);
  }
  return num_sides_ > 0 ? sz / num_sides_ : 0.0;
}

// Gondzio's multiple centrality correctors (Colombo & Gondzio 2008): aim at longer steps ap +
// kMccStep by pulling the complementarity products of the trial point into [kMccLow, kMccHigh] *
// sigma_mu; a corrector is kept only if it lengthens the step by at least kMccGain * kMccStep.
void IpmSolver::centralityCorrectors(double sigma_mu, double& ap, double& ad) noexcept {
  const bool worth = regularised_ ? factor_cost_ratio_ >= kMinCorrectorCostRatioReg ||
                                        std::min(ap, ad) < kMccShortStepReg
                                  : factor_cost_ratio_ >= kMinCorrectorCostRatio;
  const int max_correctors = worth ? kMaxCorrectors : 0;
  for (int k = 0; k < max_correctors; ++k) {
    const double a_now = std::min(ap, ad);
    if (kFractionToBoundary * a_now >= 1.0) return;
    const double tp = std::min(1.0, (is_lp_ ? ap : a_now) + kMccStep);
    const double td = std::min(1.0, (is_lp_ ? ad : a_now) + kMccStep);
    const double lo = kMccLow * sigma_mu, hi = kMccHigh * sigma_mu;
    auto target = [&](double s, double ds, double z, double dz) {
      const double v = (s + tp * ds) * (z + td * dz);
      if (v < lo) return lo - v;
      if (v > hi) return std::max(-hi, hi - v);
      return 0.0;
    };
    cor_dirty_ = true;
    for (int i = 0; i < m_; ++i) {
      if (row_type_[i] & kLower) cor_sl_[i] += target(sl_[i], dsl_[i], zl_[i], dzl_[i]);
      if (row_type_[i] & kUpper) cor_su_[i] += target(su_[i], dsu_[i], zu_[i], dzu_[i]);
    }
    for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {
      if (box_type_[j] & kLower) cor_bsl_[j] += target(bsl_[j], dbsl_[j], bzl_[j], dbzl_[j]);
      if (box_type_[j] & kUpper) cor_bsu_[j] += target(bsu_[j], dbsu_[j], bzu_[j], dbzu_[j]);
    }
    swapSaved();  // the accepted direction into sav_*
    direction(true, sigma_mu);
    solveKkt(rhs_);
    recover(true, sigma_mu);
    double np = 0.0, nd = 0.0;
    stepLengths(np, nd);
    const double a_new = std::min(np, nd);
    if (a_new >= a_now + kMccGain * kMccStep) {
      ap = np;
      ad = nd;
      continue;
    }
    swapSaved();  // back to the accepted direction
    return;
  }
}

// The predictor-corrector iterations from the current start; it counts the iterations of both
// modes. A failed factorisation or non-finite iterates end either mode as stalled; in the exact
// mode, so do two consecutive steps shorter than kStallStep or more than kMaxExactRetries
// factorisations with a raised regularisation.
Status IpmSolver::iterate(Clock::time_point t0, int& it, bool& stalled) noexcept {
  stalled = false;
  Status status = Status::kMaxIterations;
  const int first = it;
  int short_steps = 0;
  double mu_prev = 0.0;
  retried_factorisations_ = 0;
  for (;; ++it) {
    residuals(updates_since_exact_ >= kExactProductsPeriod);
    if (settings_.verbose) {
      std::printf(
          "ipm %3d  obj %+.8e  prim %.2e  dual %.2e  gap %.2e  mu %.2e  rho %.0e  delta %.0e\n", it,
          obj_, prim_res_, dual_res_, gap_, mu_, rho_, delta_);
    }
    if (!std::isfinite(prim_res_) || !std::isfinite(dual_res_) || !std::isfinite(mu_)) {
      status = Status::kNumericalError;
      stalled = true;
      break;
    }
    // Solved or infeasible only on the products of the iterate itself, not on updated ones (whose rounding drift
    // could fake either).
    bool solved = converged();
    if (solved && !products_exact_) {
      residuals(true);
      solved = converged();
    }
    if (solved) {
      status = Status::kSolved;
      break;
    }
    bool infeasible = it > first && primalInfeasible();
    if (infeasible && !products_exact_) {
      residuals(true);
      infeasible = primalInfeasible();
    }
    if (infeasible) {
      status = Status::kPrimalInfeasible;
      break;
    }
    if (it >= settings_.max_iterations) break;
    if (std::chrono::duration<double>(Clock::now() - t0).count() > settings_.time_limit) {
      status = Status::kTimeLimit;
      break;
    }
    if (regularised_ && it > first && mu_ > mu_prev && !tight_refinement_) {
      // A step that raised the complementarity: the solves refine to kRefineTolTight from here.
      if (settings_.verbose) std::printf("ipm: mu increased, tight refinement from here\n");
      tight_refinement_ = true;
    }
    if (it > first) updateRegularisation(mu_prev);
    // Predictor. A factorisation that does not solve its own system accurately counts as failed:
    // the regularisation is raised and the matrix refactorised.
    bool factorised = false;
    for (int attempt = 0; attempt < kSolveAttempts && !factorised; ++attempt) {
      if (!factorise()) break;
        direction(false, 0.0);
      const double solve_error = solveKkt(rhs_, true);
      factorised = solve_error <= kMaxSolveError;
      if (!factorised) {
        if (settings_.verbose)
          std::printf("ipm: inaccurate KKT solve (%.1e), raising the regularisation\n",
                      solve_error);
        raiseRegularisation();
        ++retried_factorisations_;
      }
    }
    if (!factorised) {
      if (settings_.verbose)
        std::printf("ipm: factorisation failed (rho %.1e, delta %.1e)\n", rho_, delta_);
      status = Status::kNumericalError;
      stalled = true;
      break;
    }
    recover(false, 0.0);
    if (it > first && dualInfeasible()) {
      status = Status::kDualInfeasible;
      break;
    }
    double ap = 0.0, ad = 0.0;
    stepLengths(ap, ad);
    double sigma_mu = 0.0;
    if (num_sides_ > 0) {
      const double sigma = std::pow(std::min(1.0, muAfter(ap, ad) / mu_), 3);
      sigma_mu = sigma * mu_;
      // Mehrotra's corrector with the same factorisation, then the centrality correctors.
      // The affine steps move to aff_* (the swapped-in vectors are overwritten by recover()).
      aff_dsl_.swap(dsl_);
      aff_dzl_.swap(dzl_);
      aff_dsu_.swap(dsu_);
      aff_dzu_.swap(dzu_);
      aff_dbsl_.swap(dbsl_);
      aff_dbzl_.swap(dbzl_);
      aff_dbsu_.swap(dbsu_);
      aff_dbzu_.swap(dbzu_);
      if (cor_dirty_) {  // the centrality correctors of the last iteration left targets
        cor_sl_.setZero();
        cor_su_.setZero();
        cor_bsl_.setZero();
        cor_bsu_.setZero();
        cor_dirty_ = false;
      }
      direction(true, sigma_mu);
      solveKkt(rhs_);
      recover(true, sigma_mu);
      stepLengths(ap, ad);
      centralityCorrectors(sigma_mu, ap, ad);
    }
    ap = std::min(1.0, kFractionToBoundary * ap);
    ad = std::min(1.0, kFractionToBoundary * ad);
    if (!is_lp_) ap = ad = std::min(ap, ad);  // separate lengths in a QP would couple through P dx
    if (!regularised_) {
      short_steps = std::min(ap, ad) < kStallStep ? short_steps + 1 : 0;
      if (short_steps >= 2 || retried_factorisations_ > kMaxExactRetries) {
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
      std::printf(
          "      step primal %.3e dual %.3e sigma_mu %.2e |dx| %.2e at %d (box %d, x %.2e)\n", ap,
          ad, sigma_mu, dxmax, static_cast<int>(jmax), n_ > 0 ? box_type_[jmax] : 0,
          n_ > 0 ? x_[jmax] : 0.0);
    }
    mu_prev = mu_;
    // The products of the next iterate from this step (exact mode only): in the regularised mode of the LP-derived
    // problems the iterates follow rounding-level differences far (QADLITTL 10 -> 181 iterations at 1e-6,
    // QSC205 15 -> 23, QSCAGR25 24 -> 44 at 1e-8, with a drift of 1e-15 relative), in the exact mode they do not.
    if (products_valid_ && num_free_rows_ == 0 && !regularised_) {
      updateProducts(ap, ad);
    } else {
      products_valid_ = false;
    }
    // The step: one pass over the rows and one over the columns.
    for (int i = 0; i < m_; ++i) {
      sl_[i] += ap * dsl_[i];
      su_[i] += ap * dsu_[i];
      y_[i] += ad * dy_[i];
      zl_[i] += ad * dzl_[i];
      zu_[i] += ad * dzu_[i];
    }
    if (!box_sides_) {  // the box slacks and multipliers have zero steps
      for (int j = 0; j < n_; ++j) x_[j] += ap * dx_[j];
    }
    for (int j = 0; j < (box_sides_ ? n_ : 0); ++j) {
      x_[j] += ap * dx_[j];
      bsl_[j] += ap * dbsl_[j];
      bsu_[j] += ap * dbsu_[j];
      bzl_[j] += ad * dbzl_[j];
      bzu_[j] += ad * dbzu_[j];
    }
  }
  return status;
}

Status IpmSolver::solve(const Problem& problem) noexcept {
  const auto t0 = Clock::now();
  if (!setup_done_ || !loadAndScale(problem)) {
    info_ = Info{};
    info_.status = Status::kInvalidInput;
    return info_.status;
  }
  // The exact mode first (LP-derived problems: the regularised mode); if it stalls, the other mode
  // with the remaining iterations: the regularised mode goes on from the stalled exact iterate (when
  // it is finite), the exact mode after a failed regularised one from a fresh start.
  int it = 0;
  bool stalled = false;
  Status status = Status::kMaxIterations;
  for (int mode = 0; mode < 2; ++mode) {
    regularised_ = (mode == 1) != linear_columns_;
    const bool go_on = mode == 1 && regularised_ && std::isfinite(mu_) && std::isfinite(prim_res_) &&
                       std::isfinite(dual_res_);
    if (!go_on) initialPoint();
    products_valid_ = false;  // a new start or mode: the products by a pass over P and A
    iterating_ = true;
    tight_refinement_ = false;
    if (regularised_) {
      rho_ = kRhoInit;
      delta_ = kDeltaInit;
    }
    if (settings_.verbose) {
      std::printf("ipm: %s mode%s\n", regularised_ ? "regularised" : "exact",
                  go_on ? " from the stalled iterate" : "");
    }
    status = iterate(t0, it, stalled);
    if (!stalled || it >= settings_.max_iterations) break;
  }
  if (products_valid_ && !products_exact_) residuals(true);  // the reported measures from the products themselves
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
