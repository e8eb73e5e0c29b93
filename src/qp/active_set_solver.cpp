// The `active_set` back-end: a dense dual active-set QP solver of the Goldfarb-Idnani / DAQP
// family for the small online QPs of the controllers (a whole-body QP of a few tens of variables,
// the IS-MPC gait QP of a few hundred).
//
// Algorithm (DAQP's primal active-set method applied to the dual, with GI's stable factorisation):
// * P = U'U (dense Cholesky in place; restricted to the column envelope of P's pattern, so a
//   diagonal or banded P costs O(n) or O(n b^2)). In the scaled variables v = U x the objective is
//   1/2 ||v - v0||^2, v0 = -U^-T q, and a constraint g'x <= b reads n~'v <= b with the scaled
//   normal n~ = U^-T g.
// * Every active side is written as g_k'x <= b_k with a multiplier lambda_k >= 0 (g = +a, b = u for
//   an upper side, g = -a, b = -l for a lower side; equality rows are free in sign and never
//   dropped). The dual QP is
//       min 1/2 lambda' M lambda + d' lambda,  lambda >= 0,  M = N~'N~,  d_k = b_k - g_k'x0,
//   and x(lambda) = x0 - P^-1 G lambda. The working set W keeps a thin QR N~_W = Q1 R (classical
//   Gram-Schmidt with the DGKS re-orthogonalisation when adding, Givens rotations when dropping),
//   so M_WW = R'R is never formed.
// * Iteration: lambda* = -(R'R)^-1 d_W. If an inequality multiplier of lambda* is negative, step
//   from lambda towards lambda* until the first one reaches zero and drop it. Otherwise
//   lambda = lambda*, x = x(lambda); stop if every constraint holds within eps_abs, else add the
//   most violated side (violation / ||a_i||). A side whose scaled normal is in span(N~_W)
//   (n~_k = N~_W c) gives a ray of the dual along which the dual objective falls at the rate
//   delta = sum_j c_j b_j - b_k: with delta <= eps_abs the side is implied by W and is set aside
//   until W changes; otherwise move along the ray and drop the first blocking multiplier, and
//   with none the dual is unbounded: the QP is primal infeasible. Each add and each drop is one
//   iteration.
// * Warm start: the working set of the previous solve is kept. When P and A are bit-identical to
//   the previous solve, the factorisation Q1, R of that working set is re-used as is (only d
//   depends on q, l, u); otherwise the equality rows and then the previous inequality sides are
//   re-added (not counted as iterations). The dual iterations start from lambda = 0, which is dual
//   feasible for any working set, so warm and cold solves reach the same optimum.
// * Without Q1 (DAQP's own way, for problems of kMinQless variables or more whose P or A values
//   change from solve to solve, e.g. a receding-horizon MPC): only R is kept, R'R = M_WW. The
//   re-added working set is factorised at once: X = P^-1 G_W' by one pass of the envelope
//   triangular solves with all sides as right-hand sides, M_WW = G_W X from the sparse rows, one
//   blocked Cholesky (column by column, skipping dependent sides, when a pivot is too small); a
//   side appended later gets R'h = G_W P^-1 g_k, rho^2 = g_k'P^-1 g_k - |h|^2. This costs
//   O(|W| (envelope + nnz of the rows) + |W|^3) instead of Gram-Schmidt's O(n |W|^2) per rebuild.
//   The columns P^-1 g_k of the working set are kept (X_W), so x = x0 - X_W lambda is a
//   matrix-vector product rather than two latency-bound triangular solves.
// * What a warm solve re-uses (the common tick changes q or a few bounds and not the working set):
//   - the values of P and A are compared bit for bit with cached copies; when they are the same,
//     P's Cholesky factor and the Q1, R of the working set are kept;
//   - x0 and g_k'x0 of the working set are kept while q is bit-identical too, so d_W costs O(|W|);
//   - a small dense P (n <= kMaxExplicitInverse) seen in two consecutive solves gets an explicit
//     inverse P^-1 = U^-1 U^-T, kept when a probe shows its rounding well below eps_abs: x0 and x
//     are then matrix-vector products instead of latency-bound triangular solves; with a dense A
//     too, A P^-1 gives g_k'x0 without forming x0;
//   - x = x0 - P^-1 (G_W lambda) is formed from the rows of the working set (x = x0 - U^-1 Q1 t
//     with t = R lambda only when that is cheaper: a banded P with few active sides), and
//     G_W lambda = A'y + w is kept for the dual residual of Info;
//   - one pass over the rows of A checks the constraints; its values also give the residuals of
//     the refinement step and the primal residual of Info.
//   A is stored by rows (CSR, without the entries whose current value is zero: the fixed pattern
//   of an MPC holds many) with the runs of consecutive columns of each row, so that row
//   products are dense loops, and, when at least kDenseA of it is nonzero, as a dense row-major
//   matrix for matrix-vector products with all rows.
// * A semidefinite or ill-conditioned P is handled with proximal-point outer iterations (DAQP's
//   eps_prox): each solves min 1/2 x'(P + rho I)x + (q - rho x_k)'x warm-started from the previous
//   working set, until the stationarity residual of the original problem,
//   rho ||x_{k+1} - x_k||_inf, is below eps_abs. One step of iterative refinement on the active
//   constraints removes the cancellation in x0 = -(P + rho I)^-1 q.
// * Everything is allocated in setup(); solve() only reads values into preallocated storage.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <memory>
#include <vector>

#include "qp/solvers.hpp"

namespace locoman::qp {
namespace {

using Clock = std::chrono::steady_clock;
using ConstMap = Eigen::Map<const Eigen::VectorXd>;
using Map = Eigen::Map<Eigen::VectorXd>;

/// A Cholesky pivot below kPivotTol * P_jj: P is (numerically) only semidefinite, use the proximal
/// scheme.
constexpr double kPivotTol = 1e-10;
/// Proximal weight rho = kProxRho * max(1, ||P||_inf) (DAQP's eps_prox is of this order).
constexpr double kProxRho = 1e-6;
/// A scaled normal whose part orthogonal to span(N~_W) is below kDependenceTol * ||n~|| is
/// dependent on the working set.
constexpr double kDependenceTol = 1e-10;
/// DGKS criterion: a second Gram-Schmidt pass when the orthogonal part is below 1/sqrt(2) of the
/// norm.
constexpr double kReorthogonalise = 0.70710678118654752;
/// A multiplier of lambda* above -kDualTol counts as having the right sign (DAQP's dual_tol).
constexpr double kDualTol = 1e-12;
/// Coefficients of a dual ray below kZeroTol do not block it (DAQP's zero_tol).
constexpr double kZeroTol = 1e-11;
/// ||x||_inf beyond this during proximal iterations: the objective is unbounded below.
constexpr double kDivergence = 1e10;
/// state_ of a constraint implied by the working set (within eps_abs), skipped until W changes.
constexpr std::int8_t kSetAside = 2;
/// A row of A whose runs of consecutive columns are at least this long on average is read run by
/// run (dense loops); other rows entry by entry through the column indices.
constexpr int kMinMeanRun = 4;
/// Runs shorter than this are summed by a plain loop rather than by an Eigen expression.
constexpr int kShortRun = 8;
/// A with at least this fraction of nonzeros is also kept as a dense row-major matrix (products
/// with all rows are then matrix-vector products).
constexpr double kDenseA = 0.4;
/// A dense P of at most this size whose values repeat gets an explicit inverse: x0 and x are then
/// matrix-vector products instead of two latency-bound triangular solves.
constexpr int kMaxExplicitInverse = 128;
/// ... kept when a probe ||P (P^-1 v) - v||_inf is at most this times eps_abs ||v||_inf (the
/// rounding of x = P^-1 b, which shows in the dual residual, grows with P's condition number;
/// beyond it the backward-stable triangular solves are kept).
constexpr double kExplicitResidual = 1e-3;
/// The explicit inverses are formed once P (and A) were the same in this many consecutive solves
/// after a change (forming them costs about ten solves).
constexpr int kRepeatsForInverse = 2;
/// Problems with at least this many variables whose P or A values changed since the previous solve
/// factorise a new working set without Q1 (DAQP's way): R'R = M_WW = G_W P^-1 G_W', formed for all
/// re-added sides at once (one pass of triangular solves with all of them as right-hand sides, the
/// products with the sparse rows, one blocked Cholesky), and later sides appended from
/// h = R^-T G_W P^-1 g_k; Q1 (n x |W|, O(n |W|^2) to rebuild) is then never formed.
constexpr int kMinQless = 64;
/// Without Q1 the part of a new scaled normal orthogonal to the working set comes from
/// rho^2 = g'P^-1 g - |h|^2, accurate to about 1e-16 g'P^-1 g: a side with rho below this times
/// ||n~|| counts as dependent.
constexpr double kQlessDependenceTol = 1e-7;
/// Triangular systems (with R, or with a dense U) of at least this size are solved with Eigen's
/// blocked solves, smaller ones with column loops and the reciprocal diagonal (faster there).
constexpr int kBlockedSolve = 192;

double infNorm(const double* v, int n) noexcept {
  double r = 0.0;
  for (int i = 0; i < n; ++i) r = std::max(r, std::abs(v[i]));
  return r;
}

// No infinity or NaN: an exponent field of all ones. Integer operations, which the compiler
// vectorises (Eigen's allFinite is a scalar loop of floating-point compares here).
bool allFinite(const double* v, Eigen::Index n) noexcept {
  constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
  std::uint64_t bad = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, v + i, sizeof(bits));
    bad |= static_cast<std::uint64_t>((bits & kExponent) == kExponent);
  }
  return bad == 0;
}

bool sameBits(const double* a, const double* b, Eigen::Index n) noexcept {
  return n == 0 || std::memcmp(a, b, static_cast<std::size_t>(n) * sizeof(double)) == 0;
}

double dot(const double* a, const double* b, int n) noexcept {
  if (n <= 0) return 0.0;
  return ConstMap(a, n).dot(ConstMap(b, n));
}

// a'x over one run of consecutive entries.
double runDot(const double* a, const double* x, int len) noexcept {
  if (len >= kShortRun) return ConstMap(a, len).dot(ConstMap(x, len));
  double s0 = 0.0, s1 = 0.0;
  int i = 0;
  for (; i + 1 < len; i += 2) {
    s0 += a[i] * x[i];
    s1 += a[i + 1] * x[i + 1];
  }
  if (i < len) s0 += a[i] * x[i];
  return s0 + s1;
}

// y += alpha a over one run.
void runAxpy(double alpha, const double* a, double* y, int len) noexcept {
  if (len >= kShortRun) {
    Map(y, len) += alpha * ConstMap(a, len);
    return;
  }
  for (int i = 0; i < len; ++i) y[i] += alpha * a[i];
}

class ActiveSetSolver final : public Solver {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "active_set"; }
  [[nodiscard]] Status setup(const Problem& problem, const Settings& settings) override;
  [[nodiscard]] Status solve(const Problem& problem) noexcept override;
  [[nodiscard]] const Eigen::VectorXd& x() const noexcept override { return x_; }
  [[nodiscard]] const Eigen::VectorXd& y() const noexcept override { return y_; }
  [[nodiscard]] const Eigen::VectorXd& w() const noexcept override { return w_; }
  [[nodiscard]] const Info& info() const noexcept override { return info_; }

 private:
  /// Outcome of an inner step that may also let the iterations continue.
  enum class Step { kContinue, kDone };

  // ---- data ------------------------------------------------------------------------------------
  bool samePattern(const Problem& p) const noexcept;
  bool readValues(const Problem& p) noexcept;
  // Columns `from` .. n-1 of U (the columns before depend only on the columns of P before, which
  // did not change since U was formed).
  bool factorise(const Problem& p, double shift, int from = 0) noexcept;
  // ---- dense kernels ----------------------------------------------------------------------------
  // U' y = g in place, g zero before `first`.
  void forwardSolve(double* y, int first) const noexcept;
  // U y = g in place.
  void backSolve(double* y) const noexcept;
  // (P + rho I) y = g in place by the two triangular solves.
  void solveP(double* y) const noexcept {
    forwardSolve(y, 0);
    backSolve(y);
  }
  // out = (P + rho I)^-1 in (in != out).
  void applyInverse(const double* in, double* out) const noexcept;
  // Pinv_ = (U'U)^-1 from the factor; pinv_valid_ when it passes the probe (kExplicitResidual).
  void buildInverse() noexcept;
  // R_W' y = y and R_W y = y in place (R_W the triangle of the working set).
  void solveRt(double* y) const noexcept;
  void solveR(double* y) const noexcept;
  // Whether the rows of A in the working set are enough to use the dense A for G_W c.
  [[nodiscard]] bool denseRowsPay() const noexcept;
  // a_k'x (general row) or x_j (box).
  double rowDot(int k, const double* x) const noexcept;
  // y += alpha a_k (general row) or y_j += alpha (box).
  void rowAxpy(int k, double alpha, double* y) const noexcept;
  // out = sum_i c_i g_{k_i} over the working set (G_W c with the signed normals).
  void combineNormals(const double* c, double* out) noexcept;
  // out = P x from the upper triangle with values pv.
  void symmetricProduct(const double* pv, const double* x, double* out) const noexcept;
  // out = P x with the cached values of P.
  void multiplyP(const double* x, double* out) const noexcept;
  // Whether x = x0 - P^-1 (G_W lambda) is cheaper than x0 - U^-1 Q1 (R lambda) for the working
  // set (and G_W lambda is needed for the dual residual anyway).
  [[nodiscard]] bool xByRows() const noexcept {
    return nact_ > 0 && (qless_ || pinv_valid_ || envelope_ <= static_cast<double>(n_) * nact_);
  }
  [[nodiscard]] double sideBound(int k, int side) const noexcept {
    return side > 0 ? hi_[k] : -lo_[k];
  }
  [[nodiscard]] bool isEquality(int k) const noexcept { return lo_[k] == hi_[k]; }
  // ---- working set ------------------------------------------------------------------------------
  bool tryAppend(int k, int side, double lambda) noexcept;  // false: dependent, h_ = Q1'n~
  // tryAppend without Q1 (qless_): h_ = R^-T G_W P^-1 g_k.
  bool tryAppendQless(int k, int side, double lambda) noexcept;
  // Appends entry (k, side) with R's new column h_ (first nact_ entries) and diagonal rho.
  void appendEntry(int k, int side, double lambda, double rho) noexcept;
  // rebuildWorkingSet's re-adding of the candidates cand_k_, cand_side_ without Q1.
  void rebuildQless(int count) noexcept;
  void remove(int j) noexcept;
  void clearWorkingSet() noexcept;
  void clearAside() noexcept;
  void rebuildWorkingSet(bool keep_inequalities) noexcept;
  void refreshWorkingSet() noexcept;
  void addEqualities() noexcept;
  // ---- iterations -------------------------------------------------------------------------------
  bool updateX0(const double* q) noexcept;
  // x0_ from x0_q_ when updateX0 did not form it.
  void ensureX0() noexcept {
    if (x0_vec_valid_) return;
    applyInverse(x0_q_.data(), x0_.data());
    x0_ = -x0_;
    x0_vec_valid_ = true;
  }
  Status runDual(const double* q) noexcept;
  Status addViolated(int k, int side, Step& step) noexcept;
  void computeLambdaStar() noexcept;
  void computeX() noexcept;
  void refine() noexcept;
  int mostViolated(int& side) noexcept;
  bool isUnboundedDirection(const Problem& p, double step) noexcept;
  void finish(const Problem& p, Status status) noexcept;

  Settings settings_;
  bool ready_ = false;
  int n_ = 0;
  int m_ = 0;
  int nc_ = 0;  // m + n: constraint k < m is row k, k >= m the box of variable k - m
  bool has_box_ = false;
  double setup_time_ = 0.0;
  Clock::time_point start_;

  // Pattern copies (to reject a changed pattern) and value caches (to re-use factorisations).
  std::vector<int> p_outer_, p_inner_, a_outer_, a_inner_;
  Eigen::VectorXd p_values_, a_values_;
  bool values_cached_ = false;
  // A's pattern by rows: row i is pattern_col_[pattern_ptr_[i] ...], csr_from_csc_[slot] the CSC
  // value index of a slot.
  std::vector<int> pattern_ptr_, pattern_col_, csr_from_csc_;
  // A by rows (CSR) with the current values, without the entries whose value is zero (a pattern
  // fixed for every configuration the problem can take, e.g. the footsteps of every ZMP row of an
  // MPC, holds mostly explicit zeros); rebuilt when A's values change.
  std::vector<int> csr_ptr_, csr_col_;
  Eigen::VectorXd csr_val_;
  // Runs of consecutive columns of the rows of that CSR: the runs of row k are run_ptr_[k] to
  // run_ptr_[k + 1] - 1, run r covers the columns run_col_[r] .. run_col_[r] + run_len_[r] - 1
  // with the values csr_val_[run_off_[r] ...]. A row without runs is read entry by entry.
  std::vector<int> run_ptr_, run_col_, run_len_, run_off_;
  // csr_* and run_* (and norm_ of the rows) from the values in a_values_.
  void compactRows() noexcept;
  // Combined bounds of rows and box, (m + n); infinite for the box when the problem has none.
  Eigen::VectorXd lo_, hi_, norm_;
  // Cholesky factor of P (+ rho I): upper triangular, column envelope first_[j] <= i <= j.
  Eigen::MatrixXd U_;
  bool u_exact_ = false;  // U_ factorises P (no shift) with the values in p_values_
  Eigen::VectorXd inv_diag_;  // 1 / U_jj
  Eigen::VectorXd diag_;      // P_jj (+ rho)
  std::vector<int> first_;
  double envelope_ = 0.0;  // entries of U's envelope
  bool dense_ = false;     // envelope >= half the triangle: Eigen's blocked LLT
  bool diagonal_ = false;  // P (and U) diagonal
  Eigen::MatrixXd Pd_;     // dense_: P (both triangles), for P x
  // dense_ and n <= kMaxExplicitInverse: Pinv_ = P^-1 (built once P repeated, see
  // kRepeatsForInverse, and kept when well conditioned; Uinv_ = U^-1 on the way).
  Eigen::MatrixXd Pinv_, Uinv_;
  bool pinv_valid_ = false;
  bool pinv_tried_ = false;
  int p_repeats_ = 0;  // consecutive solves with bit-identical P (A) values
  int a_repeats_ = 0;
  // pinv_valid_ and A dense: APinv_ = A P^-1 (built once A repeated too).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> APinv_;
  bool ap_valid_ = false;
  // A dense enough: A as a dense row-major matrix (else empty).
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Ad_;
  bool a_dense_ = false;
  Eigen::VectorXd yw_, ax0_;  // (m) row coefficients of G_W c; A x0
  Eigen::VectorXd rinv_;      // 1 / R_ii of the working set
  bool prox_ = false;
  double rho_ = 0.0;
  // Working set: order of the columns of Q1 and R.
  Eigen::MatrixXd Q_, R_;
  // The working set is factorised without Q1 (R only; see kMinQless).
  bool qless_ = false;
  // rebuildQless: the sides to re-add, P^-1 G_C' (n x |C|, row-major: row i holds variable i of
  // every side) and M_CC = G_C P^-1 G_C' (row-major, |C| x |C|). Xc_ then keeps the columns
  // P^-1 g_k of the working set, entry i in column xslot_[i] (slots freed by a drop are re-used by
  // the next append; nslots_ bounds the slots in use): x = x0 - X_W lambda is one matrix-vector
  // product instead of two latency-bound triangular solves, and a drop moves no column.
  std::vector<int> cand_k_, cand_side_, cand_entry_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xc_, Mc_;
  std::vector<int> xslot_;
  std::vector<std::uint8_t> slot_used_;
  int nslots_ = 0;
  Eigen::VectorXd lam_slot_;  // lambda (or a correction) scattered to the slots
  // The lowest free slot of Xc_, marked used.
  int takeSlot() noexcept;
  // work_ = X_W c (c over the working set).
  void multiplyXw(const double* c) noexcept;
  std::vector<int> ws_k_, ws_side_, prev_k_, prev_side_;
  // (m + n): 0 inactive, +1 / -1 upper / lower side active, or kSetAside.
  std::vector<std::int8_t> state_;
  std::vector<int> aside_;  // the constraints set aside
  int naside_ = 0;
  int nact_ = 0;
  int equalities_ = 0;  // rows and box entries with l = u in the current bounds
  int nprev_ = 0;
  bool ws_valid_ = false;      // the working set is the optimal one of the last solve
  bool factor_valid_ = false;  // Q_, R_ match the working set for the current U_ and A
  Eigen::VectorXd lam_, lam_star_, d_;
  Eigen::VectorXd t_;    // R't = -d_W, i.e. t = R lambda* (set by computeLambdaStar)
  // t_ holds R't = -d_W for the current working set: kept through appends (one more entry) and
  // drops (the drop's Givens rotations of R's rows applied to it), so that lambda* costs one
  // triangular solve instead of two.
  bool t_valid_ = false;
  Eigen::VectorXd gx0_;  // g_k'x0 of each working-set entry
  // x0_ = -(P + rho I)^-1 x0_q_ for the current factor when x0_valid_.
  Eigen::VectorXd x0_q_;
  bool x0_valid_ = false;
  bool x0_vec_valid_ = false;  // x0_ itself is formed (else only g_k'x0 through APinv_)
  bool x0_finite_ = false;
  // g_ = G_W lambda = A'y + w for the working set and lambda when g_valid_.
  Eigen::VectorXd g_;
  bool g_valid_ = false;
  // Vectors.
  Eigen::VectorXd x0_, x_, xk_, qeff_, y_, w_, ax_, nt_, z_, h_, h2_, tmp_, work_, res_;
  bool ax_valid_ = false;  // ax_ = A x_ for the current values
  int iterations_ = 0;
  Info info_;
};

// -------------------------------------------------------------------------------------------------
Status ActiveSetSolver::setup(const Problem& p, const Settings& settings) {
  const auto t0 = Clock::now();
  ready_ = false;
  info_ = Info{};
  info_.status = Status::kInvalidInput;
  try {
    settings.validate();
  } catch (const std::exception&) {
    return info_.status;
  }
  if (!p.check().empty()) return info_.status;
  settings_ = settings;
  n_ = p.n;
  m_ = p.m;
  nc_ = n_ + m_;
  has_box_ = p.hasBox();

  p_outer_.assign(p.P.outerIndexPtr(), p.P.outerIndexPtr() + n_ + 1);
  p_inner_.assign(p.P.innerIndexPtr(), p.P.innerIndexPtr() + p.P.nonZeros());
  a_outer_.assign(p.A.outerIndexPtr(), p.A.outerIndexPtr() + n_ + 1);
  a_inner_.assign(p.A.innerIndexPtr(), p.A.innerIndexPtr() + p.A.nonZeros());
  p_values_.resize(p.P.nonZeros());
  a_values_.resize(p.A.nonZeros());
  values_cached_ = false;
  u_exact_ = false;

  // CSR copy of A's pattern: csr_from_csc_[slot] is the CSC value index of CSR slot.
  const int nnz_a = static_cast<int>(p.A.nonZeros());
  pattern_ptr_.assign(m_ + 1, 0);
  for (int t = 0; t < nnz_a; ++t) ++pattern_ptr_[a_inner_[t] + 1];
  for (int i = 0; i < m_; ++i) pattern_ptr_[i + 1] += pattern_ptr_[i];
  pattern_col_.assign(nnz_a, 0);
  csr_from_csc_.assign(nnz_a, 0);
  std::vector<int> fill(pattern_ptr_.begin(), pattern_ptr_.end() - 1);
  for (int j = 0; j < n_; ++j) {
    for (int t = a_outer_[j]; t < a_outer_[j + 1]; ++t) {
      const int slot = fill[a_inner_[t]]++;
      pattern_col_[slot] = j;
      csr_from_csc_[slot] = t;
    }
  }
  // The value CSR and its runs are filled by compactRows() at the first solve (empty rows until
  // then).
  csr_ptr_.assign(m_ + 1, 0);
  csr_col_.assign(nnz_a, 0);
  csr_val_.setZero(nnz_a);
  run_ptr_.assign(m_ + 1, 0);
  run_col_.assign(nnz_a, 0);
  run_len_.assign(nnz_a, 0);
  run_off_.assign(nnz_a, 0);

  // Envelope of P's upper triangle: the Cholesky factor has no entry above the first stored row of
  // a column.
  first_.assign(n_, 0);
  for (int j = 0; j < n_; ++j) {
    int f = j;
    for (int t = p_outer_[j]; t < p_outer_[j + 1]; ++t) f = std::min(f, p_inner_[t]);
    first_[j] = f;
  }
  envelope_ = 0.0;
  diagonal_ = true;
  for (int j = 0; j < n_; ++j) {
    envelope_ += j - first_[j] + 1;
    if (first_[j] != j) diagonal_ = false;
  }
  dense_ = envelope_ >= 0.25 * n_ * (n_ + 1.0) && !diagonal_;
  Pd_.setZero(dense_ ? n_ : 0, dense_ ? n_ : 0);
  const int ni = dense_ && n_ <= kMaxExplicitInverse ? n_ : 0;
  Pinv_.setZero(ni, ni);
  Uinv_.setZero(ni, ni);
  pinv_valid_ = false;
  pinv_tried_ = false;
  p_repeats_ = 0;
  a_repeats_ = 0;
  a_dense_ = m_ > 0 && nnz_a >= kDenseA * m_ * static_cast<double>(n_);
  Ad_.setZero(a_dense_ ? m_ : 0, a_dense_ ? n_ : 0);
  const bool with_ap = a_dense_ && ni > 0;
  APinv_.setZero(with_ap ? m_ : 0, with_ap ? n_ : 0);
  ap_valid_ = false;
  yw_.setZero(m_);
  ax0_.setZero(m_);
  rinv_.setZero(n_);

  lo_.setConstant(nc_, -kInf);
  hi_.setConstant(nc_, kInf);
  norm_.setOnes(nc_);
  U_.setZero(n_, n_);
  inv_diag_.setZero(n_);
  diag_.setZero(n_);
  Q_.setZero(n_, n_);
  R_.setZero(n_, n_);
  qless_ = false;
  cand_k_.assign(n_, 0);
  cand_side_.assign(n_, 0);
  cand_entry_.assign(n_, 0);
  Xc_.setZero(n_ >= kMinQless ? n_ : 0, n_ >= kMinQless ? n_ : 0);
  xslot_.assign(n_, 0);
  slot_used_.assign(n_, 0);
  nslots_ = 0;
  lam_slot_.setZero(n_);
  Mc_.setZero(n_ >= kMinQless ? n_ : 0, n_ >= kMinQless ? n_ : 0);
  ws_k_.assign(n_, 0);
  ws_side_.assign(n_, 0);
  prev_k_.assign(n_, 0);
  prev_side_.assign(n_, 0);
  state_.assign(nc_, 0);
  aside_.assign(nc_, 0);
  naside_ = 0;
  nact_ = 0;
  nprev_ = 0;
  ws_valid_ = false;
  factor_valid_ = false;
  x0_valid_ = false;
  x0_vec_valid_ = false;
  x0_finite_ = false;
  g_valid_ = false;
  prox_ = false;
  rho_ = 0.0;
  for (Eigen::VectorXd* v : {&lam_, &lam_star_, &d_, &t_, &gx0_, &x0_q_, &g_, &x0_, &x_, &xk_,
                             &qeff_, &nt_, &z_, &h_, &h2_, &tmp_, &work_, &res_}) {
    v->setZero(n_);
  }
  y_.setZero(m_);
  ax_.setZero(m_);
  w_.setZero(has_box_ ? n_ : 0);
  ready_ = true;
  setup_time_ = std::chrono::duration<double>(Clock::now() - t0).count();
  info_.setup_time = setup_time_;
  info_.status = Status::kSolved;
  return info_.status;
}

void ActiveSetSolver::compactRows() noexcept {
  const double* av = a_values_.data();
  int w = 0;
  int r = 0;
  csr_ptr_[0] = 0;
  run_ptr_[0] = 0;
  for (int i = 0; i < m_; ++i) {
    const int begin = w;
    double s = 0.0;
    int runs = 0;
    int last = -2;  // column of the last nonzero
    // Branch-free: every entry is written, the write position advances past the nonzero ones.
    for (int t = pattern_ptr_[i]; t < pattern_ptr_[i + 1]; ++t) {
      const double v = av[csr_from_csc_[t]];
      const int col = pattern_col_[t];
      const int nonzero = v != 0.0 ? 1 : 0;
      runs += nonzero & (col != last + 1 ? 1 : 0);
      last = nonzero != 0 ? col : last;
      csr_col_[w] = col;
      csr_val_[w] = v;
      s += v * v;
      w += nonzero;
    }
    csr_ptr_[i + 1] = w;
    norm_[i] = s > 0.0 ? std::sqrt(s) : 1.0;
    if (runs > 0 && w - begin >= kMinMeanRun * runs) {
      for (int t = begin; t < w; ++t) {
        if (t == begin || csr_col_[t] != csr_col_[t - 1] + 1) {
          run_col_[r] = csr_col_[t];
          run_len_[r] = 1;
          run_off_[r] = t;
          ++r;
        } else {
          ++run_len_[r - 1];
        }
      }
    }
    run_ptr_[i + 1] = r;
  }
}

bool ActiveSetSolver::samePattern(const Problem& p) const noexcept {
  if (p.n != n_ || p.m != m_ || p.hasBox() != has_box_) return false;
  if (p.P.rows() != n_ || p.P.cols() != n_ || p.A.rows() != m_ || p.A.cols() != n_) return false;
  if (p.q.size() != n_ || p.l.size() != m_ || p.u.size() != m_) return false;
  if (has_box_ && (p.xl.size() != n_ || p.xu.size() != n_)) return false;
  if (!p.P.isCompressed() || !p.A.isCompressed()) return false;
  if (p.P.nonZeros() != static_cast<Eigen::Index>(p_inner_.size()) ||
      p.A.nonZeros() != static_cast<Eigen::Index>(a_inner_.size())) {
    return false;
  }
  return std::equal(p_outer_.begin(), p_outer_.end(), p.P.outerIndexPtr()) &&
         std::equal(p_inner_.begin(), p_inner_.end(), p.P.innerIndexPtr()) &&
         std::equal(a_outer_.begin(), a_outer_.end(), p.A.outerIndexPtr()) &&
         std::equal(a_inner_.begin(), a_inner_.end(), p.A.innerIndexPtr());
}

// Copies the bounds and validates them and q; false for NaN / infinite data or crossed bounds.
bool ActiveSetSolver::readValues(const Problem& p) noexcept {
  if (!allFinite(p.q.data(), n_) || !std::isfinite(p.c)) return false;
  // Branch-free: lo <= hi fails for NaN; lo = +inf or hi = -inf is no bound either.
  unsigned good = 1;
  int equalities = 0;
  auto read = [&](const double* l, const double* u, double* lo, double* hi, int count) {
    for (int i = 0; i < count; ++i) {
      const double a = l[i];
      const double b = u[i];
      good &= static_cast<unsigned>(a <= b) & static_cast<unsigned>(a < kInf) &
              static_cast<unsigned>(b > -kInf);
      equalities += static_cast<int>(a == b);
      lo[i] = a;
      hi[i] = b;
    }
  };
  read(p.l.data(), p.u.data(), lo_.data(), hi_.data(), m_);
  if (has_box_) read(p.xl.data(), p.xu.data(), lo_.data() + m_, hi_.data() + m_, n_);
  equalities_ = equalities;
  return good != 0;
}

// U'U = P + shift I restricted to the envelope; false when a pivot is not safely positive.
bool ActiveSetSolver::factorise(const Problem& p, double shift, int from) noexcept {
  double* U = U_.data();
  const double* pv = p.P.valuePtr();
  if (dense_) from = 0;
  for (int j = from; j < n_; ++j) {
    double* uj = U + static_cast<std::ptrdiff_t>(j) * n_;
    std::fill(uj + first_[j], uj + j + 1, 0.0);
    for (int t = p_outer_[j]; t < p_outer_[j + 1]; ++t) uj[p_inner_[t]] = pv[t];
    uj[j] += shift;
    diag_[j] = uj[j];
  }
  if (dense_) {
    // Eigen's blocked in-place Cholesky (its kernels use stack buffers here: no heap allocation).
    const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Upper> llt(U_);
    if (llt.info() != Eigen::Success) return false;
    for (int j = 0; j < n_; ++j) {
      const double ujj = U_(j, j);
      if (!(ujj * ujj > kPivotTol * diag_[j]) || !std::isfinite(ujj)) return false;
      inv_diag_[j] = 1.0 / ujj;
    }
    return true;
  }
  for (int j = from; j < n_; ++j) {
    double* uj = U + static_cast<std::ptrdiff_t>(j) * n_;
    const int fj = first_[j];
    for (int i = fj; i < j; ++i) {
      const double* ui = U + static_cast<std::ptrdiff_t>(i) * n_;
      const int lo = std::max(first_[i], fj);
      uj[i] = (uj[i] - dot(ui + lo, uj + lo, i - lo)) * inv_diag_[i];
    }
    // Relative to P_jj: the pivot measures how far column j is from the span of the previous ones,
    // and a diagonal scaling of P (harmless in the scaled variables) does not change it.
    const double pivot = uj[j] - dot(uj + fj, uj + fj, j - fj);
    if (!(pivot > kPivotTol * uj[j]) || !std::isfinite(pivot)) return false;
    uj[j] = std::sqrt(pivot);
    inv_diag_[j] = 1.0 / uj[j];
  }
  return true;
}

void ActiveSetSolver::forwardSolve(double* y, int first) const noexcept {
  if (diagonal_) {
    for (int i = first; i < n_; ++i) y[i] *= inv_diag_[i];
    return;
  }
  if (dense_ && n_ >= kBlockedSolve) {
    const int len = n_ - first;
    if (len > 0) {
      Map yy(y + first, len);
      U_.bottomRightCorner(len, len).triangularView<Eigen::Upper>().transpose().solveInPlace(yy);
    }
    return;
  }
  const double* U = U_.data();
  for (int i = first; i < n_; ++i) {
    const double* ui = U + static_cast<std::ptrdiff_t>(i) * n_;
    const int lo = std::max(first_[i], first);
    const int len = i - lo;
    // A banded factor's rows are mostly short: those without the set-up of a dot product (this
    // loop is a chain of dependent rows, so its latency is the cost).
    double s = y[i];
    if (len == 1) {
      s -= ui[lo] * y[lo];
    } else if (len == 2) {
      s -= ui[lo] * y[lo] + ui[lo + 1] * y[lo + 1];
    } else if (len > 2) {
      s -= dot(ui + lo, y + lo, len);
    }
    y[i] = s * inv_diag_[i];
  }
}

void ActiveSetSolver::backSolve(double* y) const noexcept {
  if (diagonal_) {
    for (int i = 0; i < n_; ++i) y[i] *= inv_diag_[i];
    return;
  }
  if (dense_ && n_ >= kBlockedSolve) {
    Map yy(y, n_);
    U_.triangularView<Eigen::Upper>().solveInPlace(yy);
    return;
  }
  const double* U = U_.data();
  for (int j = n_ - 1; j >= 0; --j) {
    const double* uj = U + static_cast<std::ptrdiff_t>(j) * n_;
    const double xj = y[j] * inv_diag_[j];
    y[j] = xj;
    const int lo = first_[j];
    const int len = j - lo;
    if (len == 1) {
      y[lo] -= xj * uj[lo];
    } else if (len > 1) {
      Map(y + lo, len) -= xj * ConstMap(uj + lo, len);
    }
  }
}

double ActiveSetSolver::rowDot(int k, const double* x) const noexcept {
  if (k >= m_) return x[k - m_];
  const double* val = csr_val_.data();
  const int r_end = run_ptr_[k + 1];
  if (run_ptr_[k] < r_end) {
    double s = 0.0;
    for (int r = run_ptr_[k]; r < r_end; ++r) {
      s += runDot(val + run_off_[r], x + run_col_[r], run_len_[r]);
    }
    return s;
  }
  // Four partial sums: the additions of one long sum would form a latency-bound chain.
  const int* col = csr_col_.data();
  const int end = csr_ptr_[k + 1];
  int t = csr_ptr_[k];
  double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
  for (; t + 3 < end; t += 4) {
    s0 += val[t] * x[col[t]];
    s1 += val[t + 1] * x[col[t + 1]];
    s2 += val[t + 2] * x[col[t + 2]];
    s3 += val[t + 3] * x[col[t + 3]];
  }
  for (; t < end; ++t) s0 += val[t] * x[col[t]];
  return (s0 + s1) + (s2 + s3);
}

void ActiveSetSolver::rowAxpy(int k, double alpha, double* y) const noexcept {
  if (k >= m_) {
    y[k - m_] += alpha;
    return;
  }
  const double* val = csr_val_.data();
  const int r_end = run_ptr_[k + 1];
  if (run_ptr_[k] < r_end) {
    for (int r = run_ptr_[k]; r < r_end; ++r) {
      runAxpy(alpha, val + run_off_[r], y + run_col_[r], run_len_[r]);
    }
    return;
  }
  const int* col = csr_col_.data();
  for (int t = csr_ptr_[k]; t < csr_ptr_[k + 1]; ++t) y[col[t]] += alpha * val[t];
}

bool ActiveSetSolver::denseRowsPay() const noexcept {
  if (!a_dense_) return false;
  int rows = 0;
  for (int i = 0; i < nact_; ++i) rows += ws_k_[i] < m_ ? 1 : 0;
  return 4 * rows >= m_;
}

void ActiveSetSolver::combineNormals(const double* c, double* out) noexcept {
  if (denseRowsPay()) {
    // A'y (one matrix-vector product) with y_k = c_i s_i on the rows of the working set.
    yw_.setZero();
    for (int i = 0; i < nact_; ++i) {
      if (ws_k_[i] < m_) yw_[ws_k_[i]] = static_cast<double>(ws_side_[i]) * c[i];
    }
    Map(out, n_).noalias() = Ad_.transpose() * yw_;
    for (int i = 0; i < nact_; ++i) {
      if (ws_k_[i] >= m_) out[ws_k_[i] - m_] += static_cast<double>(ws_side_[i]) * c[i];
    }
    return;
  }
  std::fill(out, out + n_, 0.0);
  for (int i = 0; i < nact_; ++i) {
    const double v = static_cast<double>(ws_side_[i]) * c[i];
    if (v != 0.0) rowAxpy(ws_k_[i], v, out);
  }
}

void ActiveSetSolver::multiplyP(const double* x, double* out) const noexcept {
  if (dense_) {
    Map(out, n_).noalias() = Pd_ * ConstMap(x, n_);
    return;
  }
  symmetricProduct(p_values_.data(), x, out);
}

void ActiveSetSolver::applyInverse(const double* in, double* out) const noexcept {
  if (pinv_valid_) {
    Map(out, n_).noalias() = Pinv_ * ConstMap(in, n_);
    return;
  }
  std::copy(in, in + n_, out);
  solveP(out);
}

// Pinv_ = U^-1 U^-T; kept (pinv_valid_) when it passes the probe of kExplicitResidual.
void ActiveSetSolver::buildInverse() noexcept {
  pinv_tried_ = true;
  pinv_valid_ = false;
  // Column j of U^-1 solves U c = e_j and is zero below j.
  Uinv_.setZero();
  for (int j = 0; j < n_; ++j) {
    double* c = Uinv_.col(j).data();
    c[j] = 1.0;
    for (int i = j; i >= 0; --i) {
      const double v = c[i] * inv_diag_[i];
      c[i] = v;
      if (i > 0) Map(c, i) -= v * ConstMap(U_.col(i).data(), i);
    }
  }
  // P^-1 = U^-1 U^-T: column j is sum_{k >= j} U^-1(:, k) U^-1(j, k). Uinv_ is upper triangular,
  // so the transpose is formed in Pinv_'s lower triangle first: Pinv_(k, j) = U^-1(j, k).
  Pinv_ = Uinv_.transpose();
  for (int j = n_ - 1; j >= 0; --j) {
    // rhs = U^-1(j, j:n) (column j of the transpose, rows j..n-1), read before column j is
    // overwritten: keep it in work_.
    const int len = n_ - j;
    work_.head(len) = Pinv_.col(j).tail(len);
    Pinv_.col(j).noalias() = Uinv_.rightCols(len) * work_.head(len);
  }
  if (!Pinv_.allFinite()) return;
  // Probe v with entries in [-1, 1) from a fixed linear congruential sequence.
  std::uint32_t state = 12345u;
  for (int i = 0; i < n_; ++i) {
    state = state * 1664525u + 1013904223u;
    work_[i] = static_cast<double>(state >> 8) * (2.0 / 16777216.0) - 1.0;
  }
  z_.noalias() = Pinv_ * work_;
  nt_.noalias() = Pd_ * z_;
  nt_ -= work_;
  pinv_valid_ = nt_.lpNorm<Eigen::Infinity>() <=
                kExplicitResidual * settings_.eps_abs * work_.lpNorm<Eigen::Infinity>();
}

// out = P x from the upper triangle (values pv in the pattern of setup).
void ActiveSetSolver::symmetricProduct(const double* pv, const double* x,
                                       double* out) const noexcept {
  std::fill(out, out + n_, 0.0);
  for (int j = 0; j < n_; ++j) {
    const double xj = x[j];
    double sj = 0.0;
    for (int t = p_outer_[j]; t < p_outer_[j + 1]; ++t) {
      const int i = p_inner_[t];
      if (i == j) {
        sj += pv[t] * xj;
      } else {
        out[i] += pv[t] * xj;
        sj += pv[t] * x[i];
      }
    }
    out[j] += sj;
  }
}

// ---- working set -------------------------------------------------------------------------------

// Appends side `side` of constraint k with multiplier `lambda` unless its scaled normal is
// (numerically) in the span of the working set's; then h_ holds Q1'n~ and nothing changes.
bool ActiveSetSolver::tryAppend(int k, int side, double lambda) noexcept {
  if (qless_) return tryAppendQless(k, side, lambda);
  ensureX0();
  double* nt = nt_.data();
  std::fill(nt, nt + n_, 0.0);
  int first = n_;
  if (k < m_) {
    const double s = static_cast<double>(side);
    for (int t = csr_ptr_[k]; t < csr_ptr_[k + 1]; ++t) nt[csr_col_[t]] = s * csr_val_[t];
    if (csr_ptr_[k] < csr_ptr_[k + 1]) first = csr_col_[csr_ptr_[k]];
  } else {
    first = k - m_;
    nt[first] = static_cast<double>(side);
  }
  forwardSolve(nt, first);
  const double norm = nt_.norm();
  const int q = nact_;
  z_ = nt_;
  double rho = norm;
  if (q > 0) {
    h_.head(q).noalias() = Q_.leftCols(q).transpose() * nt_;
    z_.noalias() -= Q_.leftCols(q) * h_.head(q);
    rho = z_.norm();
    if (rho < kReorthogonalise * norm) {
      h2_.head(q).noalias() = Q_.leftCols(q).transpose() * z_;
      z_.noalias() -= Q_.leftCols(q) * h2_.head(q);
      h_.head(q) += h2_.head(q);
      rho = z_.norm();
    }
  }
  if (q >= n_ || !(rho > kDependenceTol * norm) || norm == 0.0) return false;
  Q_.col(q) = z_ / rho;
  appendEntry(k, side, lambda, rho);
  return true;
}

void ActiveSetSolver::appendEntry(int k, int side, double lambda, double rho) noexcept {
  const int q = nact_;
  R_.col(q).head(q) = h_.head(q);
  R_(q, q) = rho;
  rinv_[q] = 1.0 / rho;
  ws_k_[q] = k;
  ws_side_[q] = side;
  lam_[q] = lambda;
  gx0_[q] = static_cast<double>(side) * rowDot(k, x0_.data());
  d_[q] = sideBound(k, side) - gx0_[q];
  if (t_valid_) t_[q] = (-d_[q] - dot(R_.col(q).data(), t_.data(), q)) * rinv_[q];
  state_[k] = static_cast<std::int8_t>(side);
  ++nact_;
  clearAside();
  g_valid_ = false;
}

// The column of R for g_k from M's column G_W P^-1 g_k: R'h = G_W P^-1 g_k (then h = Q1'n~), and
// rho^2 = g_k'P^-1 g_k - |h|^2.
bool ActiveSetSolver::tryAppendQless(int k, int side, double lambda) noexcept {
  ensureX0();
  double* nt = nt_.data();
  std::fill(nt, nt + n_, 0.0);
  int first = n_;
  if (k < m_) {
    const double s = static_cast<double>(side);
    for (int t = csr_ptr_[k]; t < csr_ptr_[k + 1]; ++t) nt[csr_col_[t]] = s * csr_val_[t];
    if (csr_ptr_[k] < csr_ptr_[k + 1]) first = csr_col_[csr_ptr_[k]];
  } else {
    first = k - m_;
    nt[first] = static_cast<double>(side);
  }
  forwardSolve(nt, first);  // n~ = U^-T g
  const double norm2 = nt_.squaredNorm();
  backSolve(nt);  // P^-1 g
  const int q = nact_;
  double* h = h_.data();
  for (int i = 0; i < q; ++i) h[i] = static_cast<double>(ws_side_[i]) * rowDot(ws_k_[i], nt);
  solveRt(h);
  const double rho2 = norm2 - (q > 0 ? h_.head(q).squaredNorm() : 0.0);
  if (q >= n_ || !(rho2 > kQlessDependenceTol * kQlessDependenceTol * norm2) || !(norm2 > 0.0)) {
    return false;
  }
  xslot_[q] = takeSlot();
  Xc_.col(xslot_[q]) = nt_;  // P^-1 g_k
  appendEntry(k, side, lambda, std::sqrt(rho2));
  return true;
}

// Re-adds the candidates (cand_k_, cand_side_; count <= n) to an empty working set without Q1:
// X = P^-1 G_C' by one pass of the triangular solves over all candidates, M_CC = G_C X from the
// rows, then R from one blocked Cholesky of M_CC when every candidate is independent (pivots
// above kQlessDependenceTol), else column by column, skipping the dependent ones as tryAppend
// does.
void ActiveSetSolver::rebuildQless(int count) noexcept {
  if (count == 0) return;
  ensureX0();
  const int nc = count;
  const std::ptrdiff_t ld = n_;  // row stride of Xc_ and Mc_
  double* X = Xc_.data();
  for (int i = 0; i < n_; ++i) std::fill(X + i * ld, X + i * ld + nc, 0.0);
  for (int c = 0; c < nc; ++c) {
    const int k = cand_k_[c];
    const double s = static_cast<double>(cand_side_[c]);
    if (k < m_) {
      for (int t = csr_ptr_[k]; t < csr_ptr_[k + 1]; ++t) X[csr_col_[t] * ld + c] = s * csr_val_[t];
    } else {
      X[(k - m_) * ld + c] = s;
    }
  }
  // U'Y = G', then U X = Y, row by row with all candidates at once.
  const double* U = U_.data();
  for (int i = 0; i < n_; ++i) {
    Map xi(X + i * ld, nc);
    const double* ui = U + static_cast<std::ptrdiff_t>(i) * n_;
    if (!diagonal_) {
      for (int l = first_[i]; l < i; ++l) {
        if (ui[l] != 0.0) xi -= ui[l] * ConstMap(X + l * ld, nc);
      }
    }
    xi *= inv_diag_[i];
  }
  for (int j = n_ - 1; j >= 0; --j) {
    Map xj(X + j * ld, nc);
    xj *= inv_diag_[j];
    if (diagonal_) continue;
    const double* uj = U + static_cast<std::ptrdiff_t>(j) * n_;
    for (int l = first_[j]; l < j; ++l) {
      if (uj[l] != 0.0) Map(X + l * ld, nc) -= uj[l] * ConstMap(X + j * ld, nc);
    }
  }
  // M(c, :) = g_c' X.
  double* M = Mc_.data();
  auto formM = [&]() {
    for (int c = 0; c < nc; ++c) {
      const int k = cand_k_[c];
      const double s = static_cast<double>(cand_side_[c]);
      Map mc(M + c * ld, nc);
      if (k < m_) {
        mc.setZero();
        for (int t = csr_ptr_[k]; t < csr_ptr_[k + 1]; ++t) {
          mc += (s * csr_val_[t]) * ConstMap(X + csr_col_[t] * ld, nc);
        }
      } else {
        mc = s * ConstMap(X + (k - m_) * ld, nc);
      }
    }
  };
  formM();
  const double tol2 = kQlessDependenceTol * kQlessDependenceTol;
  // All at once: R = chol(M_CC), Eigen's blocked LLT in place in Mc_ (upper triangle of a
  // row-major matrix: its fast lower-triangular kernel on the transpose; stack buffers only).
  for (int j = 0; j < nc; ++j) work_[j] = M[j * ld + j];
  bool all = false;
  {
    Eigen::Ref<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> block(
        Mc_.topLeftCorner(nc, nc));
    const Eigen::LLT<
        Eigen::Ref<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>,
        Eigen::Upper>
        llt(block);
    all = llt.info() == Eigen::Success;
  }
  for (int j = 0; all && j < nc; ++j) {
    const double r = M[j * ld + j];
    all = std::isfinite(r) && r * r > tol2 * work_[j];
  }
  if (all) {
    for (int j = 0; j < nc; ++j) {
      for (int i = 0; i <= j; ++i) R_(i, j) = M[i * ld + j];
    }
    for (int c = 0; c < nc; ++c) {
      const int k = cand_k_[c];
      const int side = cand_side_[c];
      rinv_[c] = 1.0 / R_(c, c);
      ws_k_[c] = k;
      ws_side_[c] = side;
      lam_[c] = 0.0;
      gx0_[c] = static_cast<double>(side) * rowDot(k, x0_.data());
      d_[c] = sideBound(k, side) - gx0_[c];
      state_[k] = static_cast<std::int8_t>(side);
    }
    for (int c = 0; c < nc; ++c) {
      xslot_[c] = c;
      slot_used_[c] = 1;
    }
    nslots_ = nc;
    nact_ = nc;
    g_valid_ = false;
    t_valid_ = false;
    return;
  }
  // Column by column; cand_entry_[i] is the candidate of working-set entry i.
  formM();  // the factorisation above overwrote it
  for (int c = 0; c < nc; ++c) {
    const int q = nact_;
    double* h = h_.data();
    for (int i = 0; i < q; ++i) h[i] = M[static_cast<std::ptrdiff_t>(cand_entry_[i]) * ld + c];
    solveRt(h);
    const double mcc = M[c * ld + c];
    const double rho2 = mcc - (q > 0 ? h_.head(q).squaredNorm() : 0.0);
    if (q >= n_ || !(rho2 > tol2 * mcc) || !(mcc > 0.0)) continue;
    cand_entry_[q] = c;
    xslot_[q] = c;  // the candidate's column of X stays where it is
    slot_used_[c] = 1;
    nslots_ = c + 1;
    appendEntry(cand_k_[c], cand_side_[c], 0.0, std::sqrt(rho2));
  }
}

// Drops entry j of the working set: delete column j of R, restore the triangle with Givens
// rotations on the rows, applied to the columns of Q1.
void ActiveSetSolver::remove(int j) noexcept {
  const int q = nact_;
  state_[ws_k_[j]] = 0;
  clearAside();
  g_valid_ = false;
  if (qless_) {
    slot_used_[xslot_[j]] = 0;
    while (nslots_ > 0 && slot_used_[nslots_ - 1] == 0) --nslots_;
    for (int c = j; c + 1 < q; ++c) xslot_[c] = xslot_[c + 1];
  }
  for (int c = j; c + 1 < q; ++c) {
    R_.col(c).head(c + 2) = R_.col(c + 1).head(c + 2);
    ws_k_[c] = ws_k_[c + 1];
    ws_side_[c] = ws_side_[c + 1];
    lam_[c] = lam_[c + 1];
    d_[c] = d_[c + 1];
    gx0_[c] = gx0_[c + 1];
  }
  for (int c = j; c + 1 < q; ++c) {
    const double a = R_(c, c);
    const double b = R_(c + 1, c);
    // sqrt(a^2 + b^2) unless that could overflow or underflow (std::hypot is much slower).
    const double big = std::max(std::abs(a), std::abs(b));
    const double r = big > 1e-150 && big < 1e150 ? std::sqrt(a * a + b * b) : std::hypot(a, b);
    if (r == 0.0) continue;
    const double cs = a / r;
    const double sn = b / r;
    R_(c, c) = r;
    R_(c + 1, c) = 0.0;
    if (t_valid_) {
      const double t1 = t_[c];
      const double t2 = t_[c + 1];
      t_[c] = cs * t1 + sn * t2;
      t_[c + 1] = -sn * t1 + cs * t2;
    }
    for (int col = c + 1; col + 1 < q; ++col) {
      const double r1 = R_(c, col);
      const double r2 = R_(c + 1, col);
      R_(c, col) = cs * r1 + sn * r2;
      R_(c + 1, col) = -sn * r1 + cs * r2;
    }
    if (qless_) continue;
    double* q1 = Q_.col(c).data();
    double* q2 = Q_.col(c + 1).data();
    for (int i = 0; i < n_; ++i) {
      const double v1 = q1[i];
      const double v2 = q2[i];
      q1[i] = cs * v1 + sn * v2;
      q2[i] = -sn * v1 + cs * v2;
    }
  }
  --nact_;
  for (int c = j; c < nact_; ++c) rinv_[c] = 1.0 / R_(c, c);
}

int ActiveSetSolver::takeSlot() noexcept {
  int slot = 0;
  while (slot < nslots_ && slot_used_[slot] != 0) ++slot;
  slot_used_[slot] = 1;
  nslots_ = std::max(nslots_, slot + 1);
  return slot;
}

void ActiveSetSolver::multiplyXw(const double* c) noexcept {
  lam_slot_.head(nslots_).setZero();
  for (int i = 0; i < nact_; ++i) lam_slot_[xslot_[i]] = c[i];
  work_.noalias() = Xc_.topLeftCorner(n_, nslots_) * lam_slot_.head(nslots_);
}

void ActiveSetSolver::clearWorkingSet() noexcept {
  for (int i = 0; i < nact_; ++i) state_[ws_k_[i]] = 0;
  nact_ = 0;
  std::fill(slot_used_.begin(), slot_used_.begin() + nslots_, std::uint8_t{0});
  nslots_ = 0;
  clearAside();
}

void ActiveSetSolver::clearAside() noexcept {
  for (int i = 0; i < naside_; ++i) state_[aside_[i]] = 0;
  naside_ = 0;
}

void ActiveSetSolver::addEqualities() noexcept {
  for (int k = 0; k < nc_; ++k) {
    if (state_[k] == 0 && isEquality(k) && nact_ < n_) (void)tryAppend(k, 1, 0.0);
  }
}

// A new factorisation of (equalities, then the previous inequality sides when keep_inequalities).
void ActiveSetSolver::rebuildWorkingSet(bool keep_inequalities) noexcept {
  nprev_ = 0;
  if (keep_inequalities) {
    for (int i = 0; i < nact_; ++i) {
      const int k = ws_k_[i];
      if (!isEquality(k) && std::isfinite(sideBound(k, ws_side_[i]))) {
        prev_k_[nprev_] = k;
        prev_side_[nprev_] = ws_side_[i];
        ++nprev_;
      }
    }
  }
  clearWorkingSet();
  if (qless_) {
    // The same candidates in the same order as below, factorised together.
    int count = 0;
    for (int k = 0; k < nc_ && count <= n_; ++k) {
      if (isEquality(k)) {
        if (count < n_) {
          cand_k_[count] = k;
          cand_side_[count] = 1;
        }
        ++count;
      }
    }
    for (int i = 0; i < nprev_ && count <= n_; ++i) {
      if (count < n_) {
        cand_k_[count] = prev_k_[i];
        cand_side_[count] = prev_side_[i];
      }
      ++count;
    }
    if (count <= n_) {
      rebuildQless(count);
      factor_valid_ = true;
      return;
    }
  }
  addEqualities();
  for (int i = 0; i < nprev_ && nact_ < n_; ++i) {
    if (state_[prev_k_[i]] == 0) (void)tryAppend(prev_k_[i], prev_side_[i], 0.0);
  }
  factor_valid_ = true;
}

// Same P and A: keep the factorisation, drop the sides whose bound became infinite, add the new
// equality rows.
void ActiveSetSolver::refreshWorkingSet() noexcept {
  int equalities = 0;
  for (int i = nact_ - 1; i >= 0; --i) {
    if (!std::isfinite(sideBound(ws_k_[i], ws_side_[i]))) {
      remove(i);
    } else {
      equalities += isEquality(ws_k_[i]) ? 1 : 0;
    }
  }
  if (equalities < equalities_) addEqualities();  // a row became an equality
}

// ---- iterations --------------------------------------------------------------------------------

// lambda* = -(R'R)^-1 d_W: R't = -d_W, R lambda* = t.
void ActiveSetSolver::computeLambdaStar() noexcept {
  const int q = nact_;
  if (q == 0) return;
  Map t(t_.data(), q);
  if (!t_valid_) {
    t = -d_.head(q);
    solveRt(t.data());
    t_valid_ = true;
  }
  lam_star_.head(q) = t;
  solveR(lam_star_.data());
}

void ActiveSetSolver::solveRt(double* y) const noexcept {
  const int q = nact_;
  if (q >= kBlockedSolve) {
    Map yy(y, q);
    R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().transpose().solveInPlace(yy);
    return;
  }
  for (int i = 0; i < q; ++i) y[i] = (y[i] - dot(R_.col(i).data(), y, i)) * rinv_[i];
}

void ActiveSetSolver::solveR(double* y) const noexcept {
  const int q = nact_;
  if (q >= kBlockedSolve) {
    Map yy(y, q);
    R_.topLeftCorner(q, q).triangularView<Eigen::Upper>().solveInPlace(yy);
    return;
  }
  for (int j = q - 1; j >= 0; --j) {
    const double v = y[j] * rinv_[j];
    y[j] = v;
    if (j > 0) Map(y, j) -= v * ConstMap(R_.col(j).data(), j);
  }
}

// x = x0 - P^-1 G_W lambda for lambda = lambda* (R lambda = t_): from the rows of the working set
// (then g_ = G_W lambda is kept for the dual residual) or as x0 - U^-1 Q1 t.
void ActiveSetSolver::computeX() noexcept {
  const int q = nact_;
  if (pinv_valid_) {
    // x = -P^-1 (q + G_W lambda): one product with the explicit inverse.
    if (q > 0) {
      combineNormals(lam_.data(), g_.data());
    } else {
      g_.setZero();
    }
    g_valid_ = true;
    tmp_ = x0_q_ + g_;
    x_.noalias() = -Pinv_ * tmp_;
    ax_valid_ = false;
    return;
  }
  if (qless_ && q > 0) {
    g_valid_ = false;
    multiplyXw(lam_.data());  // P^-1 G_W lambda
  } else if (xByRows()) {
    combineNormals(lam_.data(), g_.data());
    g_valid_ = true;
    applyInverse(g_.data(), work_.data());
  } else {
    g_valid_ = false;
    if (q > 0) {
      work_.noalias() = Q_.leftCols(q) * t_.head(q);
      backSolve(work_.data());
    } else {
      work_.setZero();
    }
  }
  x_ = x0_ - work_;
  ax_valid_ = false;
}

// One step of iterative refinement on the active constraints. x = x0 - P^-1 G_W lambda cancels
// when x0 is large (a semidefinite P regularised by a small rho): then r = G_W x - b_W is well
// above rounding, and the correction dx = P^-1 G_W mu, mu = -(R'R)^-1 r, lambda -= mu restores
// G_W x = b_W and keeps P x + q + G_W lambda unchanged. The constraint values come from ax_ (the
// pass of mostViolated at this x).
void ActiveSetSolver::refine() noexcept {
  const int q = nact_;
  if (q == 0) return;
  double worst = 0.0;
  double* r = res_.data();
  for (int i = 0; i < q; ++i) {
    const int k = ws_k_[i];
    const double value = k >= m_ ? x_[k - m_] : (ax_valid_ ? ax_[k] : rowDot(k, x_.data()));
    r[i] = static_cast<double>(ws_side_[i]) * value - sideBound(k, ws_side_[i]);
    worst = std::max(worst, std::abs(r[i]));
  }
  if (!(worst > 1e-3 * settings_.eps_abs)) return;
  Map t(tmp_.data(), q);
  Map mu(lam_star_.data(), q);
  t = -res_.head(q);
  solveRt(t.data());  // R't = -r
  mu = t;
  solveR(mu.data());  // R mu = t
  if (qless_) {
    g_valid_ = false;
    multiplyXw(mu.data());  // P^-1 G_W mu
  } else if (xByRows()) {
    combineNormals(mu.data(), z_.data());  // G_W mu
    if (g_valid_) g_ -= z_;
    applyInverse(z_.data(), work_.data());
  } else {
    g_valid_ = false;
    work_.noalias() = Q_.leftCols(q) * t;
    backSolve(work_.data());
  }
  x_ += work_;
  lam_.head(q) -= mu;
  ax_valid_ = false;
}

// The most violated side (largest violation / ||a_k||) outside the working set, or -1.
int ActiveSetSolver::mostViolated(int& side) noexcept {
  const double tol = settings_.eps_abs;
  const double* x = x_.data();
  int best = -1;
  double best_score = 0.0;
  auto consider = [&](int k, double value) {
    const double above = value - hi_[k];
    const double below = lo_[k] - value;
    if (above > tol) {
      const double score = above / norm_[k];
      if (score > best_score) {
        best_score = score;
        best = k;
        side = 1;
      }
    } else if (below > tol) {
      const double score = below / norm_[k];
      if (score > best_score) {
        best_score = score;
        best = k;
        side = -1;
      }
    }
  };
  if (a_dense_) {
    ax_.noalias() = Ad_ * x_;
    for (int k = 0; k < m_; ++k) {
      if (state_[k] == 0) consider(k, ax_[k]);
    }
  } else {
    for (int k = 0; k < m_; ++k) {
      ax_[k] = rowDot(k, x);
      if (state_[k] == 0) consider(k, ax_[k]);
    }
  }
  ax_valid_ = true;
  if (has_box_) {
    for (int j = 0; j < n_; ++j) {
      if (state_[m_ + j] == 0) consider(m_ + j, x[j]);
    }
  }
  return best;
}

// Adds a violated side; along a dual ray while its normal is dependent on the working set.
Status ActiveSetSolver::addViolated(int k, int side, Step& step) noexcept {
  double lambda_k = 0.0;
  step = Step::kContinue;
  while (!tryAppend(k, side, lambda_k)) {
    // n~_k = N~_W c with R c = h.
    const int q = nact_;
    double* c = h_.data();
    solveR(c);
    double t = kInf;
    int blocking = -1;
    for (int j = 0; j < q; ++j) {
      if (isEquality(ws_k_[j]) || !(c[j] > kZeroTol)) continue;
      const double ratio = std::max(lam_[j], 0.0) / c[j];
      if (ratio < t) {
        t = ratio;
        blocking = j;
      }
    }
    // Along the ray (-c, 1) the dual objective changes at the rate -delta,
    // delta = sum_j c_j b_j - b_k, and g_k'x - b_k = delta + sum_j c_j (g_j'x - b_j) = delta while
    // W holds. delta <= eps_abs: side k is implied by W within the tolerance and violated only by
    // rounding; set it aside until W changes. (lambda only has to stay >= 0 for the next ratio
    // test, so a multiplier gathered along the ray may go.)
    double delta = -sideBound(k, side);
    for (int j = 0; j < q; ++j) delta += c[j] * sideBound(ws_k_[j], ws_side_[j]);
    if (delta <= settings_.eps_abs) {
      state_[k] = kSetAside;
      aside_[naside_++] = k;
      return Status::kSolved;
    }
    if (blocking < 0) {
      step = Step::kDone;
      return Status::kPrimalInfeasible;
    }
    if (iterations_ >= settings_.max_iterations) {
      step = Step::kDone;
      return Status::kMaxIterations;
    }
    ++iterations_;
    for (int j = 0; j < q; ++j) lam_[j] -= t * c[j];
    lam_[blocking] = 0.0;
    lambda_k += t;
    g_valid_ = false;
    remove(blocking);
  }
  return Status::kSolved;
}

// x0 = -(P + rho I)^-1 q and g_k'x0 of the working set, unless q and the factor are those of the
// last call. False when x0 is not finite.
bool ActiveSetSolver::updateX0(const double* q) noexcept {
  if (x0_valid_ && sameBits(q, x0_q_.data(), n_)) return x0_finite_;
  std::copy(q, q + n_, x0_q_.data());
  x0_valid_ = true;
  if (ap_valid_) {
    // g_k'x0 = -(A P^-1 q)_k for rows, -(P^-1 q)_j for the box; x0 itself only when needed.
    ax0_.noalias() = APinv_ * ConstMap(q, n_);
    for (int i = 0; i < nact_; ++i) {
      const int k = ws_k_[i];
      const double v = k < m_ ? ax0_[k] : Pinv_.col(k - m_).dot(ConstMap(q, n_));
      gx0_[i] = -static_cast<double>(ws_side_[i]) * v;
    }
    x0_vec_valid_ = false;
    x0_finite_ = allFinite(gx0_.data(), nact_);
    return x0_finite_;
  }
  x0_vec_valid_ = true;
  applyInverse(q, x0_.data());
  x0_ = -x0_;
  x0_finite_ = allFinite(x0_.data(), n_);
  if (!x0_finite_) return false;
  if (denseRowsPay()) {
    ax0_.noalias() = Ad_ * x0_;
    for (int i = 0; i < nact_; ++i) {
      const int k = ws_k_[i];
      gx0_[i] = static_cast<double>(ws_side_[i]) * (k < m_ ? ax0_[k] : x0_[k - m_]);
    }
  } else {
    for (int i = 0; i < nact_; ++i) {
      gx0_[i] = static_cast<double>(ws_side_[i]) * rowDot(ws_k_[i], x0_.data());
    }
  }
  return true;
}

Status ActiveSetSolver::runDual(const double* q) noexcept {
  // x0 = -P^-1 q; d_k = b_k - g_k'x0; lambda = 0.
  g_valid_ = false;
  if (!updateX0(q)) return Status::kNumericalError;
  for (int i = 0; i < nact_; ++i) {
    d_[i] = sideBound(ws_k_[i], ws_side_[i]) - gx0_[i];
    lam_[i] = 0.0;
  }
  t_valid_ = false;
  clearAside();
  const bool timed = std::isfinite(settings_.time_limit);
  for (;;) {
    if (timed &&
        std::chrono::duration<double>(Clock::now() - start_).count() > settings_.time_limit) {
      return Status::kTimeLimit;
    }
    computeLambdaStar();
    int blocking = -1;
    double alpha = kInf;
    for (int j = 0; j < nact_; ++j) {
      if (isEquality(ws_k_[j]) || !(lam_star_[j] < -kDualTol)) continue;
      const double ratio = std::max(lam_[j], 0.0) / (lam_[j] - lam_star_[j]);
      if (ratio < alpha ||
          (blocking >= 0 && ratio == alpha && lam_star_[j] < lam_star_[blocking])) {
        alpha = ratio;
        blocking = j;
      }
    }
    if (blocking >= 0) {
      if (iterations_ >= settings_.max_iterations) return Status::kMaxIterations;
      ++iterations_;
      g_valid_ = false;
      for (int j = 0; j < nact_; ++j) lam_[j] += alpha * (lam_star_[j] - lam_[j]);
      lam_[blocking] = 0.0;
      remove(blocking);
      continue;
    }
    lam_.head(nact_) = lam_star_.head(nact_);
    if (!allFinite(lam_.data(), nact_)) return Status::kNumericalError;
    computeX();
    if (!allFinite(x_.data(), n_)) return Status::kNumericalError;
    int side = 0;
    const int k = mostViolated(side);
    if (k < 0) {
      refine();
      return Status::kSolved;
    }
    g_valid_ = false;  // lambda changes from here on
    if (iterations_ >= settings_.max_iterations) return Status::kMaxIterations;
    ++iterations_;
    Step step = Step::kContinue;
    const Status status = addViolated(k, side, step);
    if (step == Step::kDone) return status;
  }
}

// Certificate of dual infeasibility from a proximal step x - x_k (length `step`, inf norm):
// delta = (x - x_k) / step with P delta = 0, q'delta < 0 and delta in the recession cone of the
// constraints, all within eps_infeasible.
bool ActiveSetSolver::isUnboundedDirection(const Problem& p, double step) noexcept {
  if (!(step > 0.0)) return false;
  const double tol = settings_.eps_infeasible;
  double* delta = nt_.data();
  for (int i = 0; i < n_; ++i) delta[i] = (x_[i] - xk_[i]) / step;
  if (!(p.q.dot(nt_) < -tol)) return false;
  double* g = work_.data();
  multiplyP(delta, g);
  if (infNorm(g, n_) > tol) return false;
  for (int k = 0; k < nc_; ++k) {
    const double v = rowDot(k, delta);
    if ((std::isfinite(hi_[k]) && v > tol) || (std::isfinite(lo_[k]) && v < -tol)) return false;
  }
  return true;
}

// Outputs and residuals of the original problem.
void ActiveSetSolver::finish(const Problem& p, Status status) noexcept {
  y_.setZero();
  if (has_box_) w_.setZero();
  for (int i = 0; i < nact_; ++i) {
    const int k = ws_k_[i];
    const double v = static_cast<double>(ws_side_[i]) * lam_[i];
    if (k < m_) {
      y_[k] = v;
    } else if (has_box_) {
      w_[k - m_] = v;
    }
  }
  // work_ = P x (upper triangle), then the gradient of the Lagrangian P x + q + A'y + w, with
  // A'y + w = G_W lambda (only the working set has multipliers).
  const double* x = x_.data();
  double* g = work_.data();
  multiplyP(x, g);
  info_.objective = 0.5 * work_.dot(x_) + p.q.dot(x_) + p.c;
  if (!g_valid_) combineNormals(lam_.data(), g_.data());
  work_ += p.q + g_;
  info_.dual_residual = work_.lpNorm<Eigen::Infinity>();
  if (!ax_valid_ && a_dense_) {
    ax_.noalias() = Ad_ * x_;
  } else if (!ax_valid_) {
    for (int k = 0; k < m_; ++k) ax_[k] = rowDot(k, x);
  }
  // max(0, lo - v, v - hi) over rows and box (the infinite bounds give -inf).
  double primal = 0.0;
  if (m_ > 0) {
    primal = std::max({primal, (lo_.head(m_) - ax_).maxCoeff(), (ax_ - hi_.head(m_)).maxCoeff()});
  }
  if (has_box_) {
    primal = std::max({primal, (lo_.tail(n_) - x_).maxCoeff(), (x_ - hi_.tail(n_)).maxCoeff()});
  }
  info_.primal_residual = primal;
  info_.duality_gap = 0.0;
  info_.iterations = iterations_;
  if (status == Status::kSolved &&
      !(std::isfinite(info_.dual_residual) && std::isfinite(info_.objective))) {
    status = Status::kNumericalError;
  }
  info_.status = status;
  ws_valid_ = status == Status::kSolved;
}

Status ActiveSetSolver::solve(const Problem& p) noexcept {
  start_ = Clock::now();
  info_ = Info{};
  info_.setup_time = setup_time_;
  auto done = [&](Status status) {
    info_.status = status;
    info_.solve_time = std::chrono::duration<double>(Clock::now() - start_).count();
    return status;
  };
  if (!ready_ || !samePattern(p) || !readValues(p)) return done(Status::kInvalidInput);
  iterations_ = 0;
  ax_valid_ = false;
  if (n_ == 0) {
    info_.objective = p.c;
    return done(Status::kSolved);
  }

  // Values of P and A: re-use the factorisations when they did not change.
  const Eigen::Index nnz_p = p.P.nonZeros();
  const Eigen::Index nnz_a = p.A.nonZeros();
  // Values bit-identical to the cached ones were checked when they were cached.
  const bool had_values = values_cached_;
  const bool p_same = values_cached_ && sameBits(p.P.valuePtr(), p_values_.data(), nnz_p);
  const bool a_same = values_cached_ && sameBits(p.A.valuePtr(), a_values_.data(), nnz_a);
  if ((!p_same && !allFinite(p.P.valuePtr(), nnz_p)) ||
      (!a_same && !allFinite(p.A.valuePtr(), nnz_a))) {
    return done(Status::kInvalidInput);
  }
  if (!p_same) {
    // The first column of P whose values changed: U's columns before it stay.
    int from = 0;
    if (u_exact_) {
      const double* pv = p.P.valuePtr();
      while (from < n_ && sameBits(pv + p_outer_[from], p_values_.data() + p_outer_[from],
                                   p_outer_[from + 1] - p_outer_[from])) {
        ++from;
      }
    }
    u_exact_ = false;
    p_values_ = ConstMap(p.P.valuePtr(), nnz_p);  // same size: no allocation
    if (dense_) {
      for (int j = 0; j < n_; ++j) {
        for (int t = p_outer_[j]; t < p_outer_[j + 1]; ++t) {
          Pd_(p_inner_[t], j) = p_values_[t];
          Pd_(j, p_inner_[t]) = p_values_[t];
        }
      }
    }
    x0_valid_ = false;
    pinv_valid_ = false;
    pinv_tried_ = false;
    ap_valid_ = false;
    prox_ = false;
    rho_ = 0.0;
    u_exact_ = factorise(p, 0.0, from);
    if (!u_exact_) {
      // ||P||_inf of the symmetric matrix.
      double* rs = work_.data();
      std::fill(rs, rs + n_, 0.0);
      for (int j = 0; j < n_; ++j) {
        for (int t = p_outer_[j]; t < p_outer_[j + 1]; ++t) {
          const double v = std::abs(p_values_[t]);
          rs[p_inner_[t]] += v;
          if (p_inner_[t] != j) rs[j] += v;
        }
      }
      prox_ = true;
      rho_ = kProxRho * std::max(1.0, infNorm(rs, n_));
      if (!factorise(p, rho_)) {
        values_cached_ = false;
        ws_valid_ = false;
        factor_valid_ = false;
        return done(Status::kNumericalError);
      }
    }
  }
  if (!a_same) {
    a_values_ = ConstMap(p.A.valuePtr(), nnz_a);  // same size: no allocation
    compactRows();
    ap_valid_ = false;
    if (a_dense_) {
      for (int j = 0; j < n_; ++j) {
        for (int t = a_outer_[j]; t < a_outer_[j + 1]; ++t) Ad_(a_inner_[t], j) = a_values_[t];
      }
    }
  }
  values_cached_ = true;
  if (!p_same || !a_same) factor_valid_ = false;
  // P (A) the same in kRepeatsForInverse consecutive solves: its explicit inverse (A P^-1) pays.
  p_repeats_ = p_same ? p_repeats_ + 1 : 0;
  a_repeats_ = a_same ? a_repeats_ + 1 : 0;
  if (p_repeats_ >= kRepeatsForInverse && !prox_ && !pinv_tried_ && Pinv_.size() > 0) {
    buildInverse();
  }
  if (pinv_valid_ && a_repeats_ >= kRepeatsForInverse && !ap_valid_ && APinv_.size() > 0) {
    APinv_.noalias() = Ad_.lazyProduct(Pinv_);  // coefficient-wise: no temporaries
    ap_valid_ = true;
  }

  // x0 for the first q before the working set: tryAppend computes g_k'x0 of each entry it adds
  // (runDual would recompute them all if x0 changed afterwards).
  const bool warm = settings_.warm_start && ws_valid_;
  if (prox_) {
    if (warm) {
      xk_ = x_;
    } else {
      xk_.setZero();
    }
    qeff_ = p.q - rho_ * xk_;
  }
  (void)updateX0(prox_ ? qeff_.data() : p.q.data());  // runDual reports a non-finite x0
  if (warm && factor_valid_) {
    refreshWorkingSet();
  } else {
    // A new factorisation: without Q1 when the values change from solve to solve (it would be
    // rebuilt again at the next one).
    qless_ = n_ >= kMinQless && had_values && !(p_same && a_same);
    rebuildWorkingSet(warm);
  }

  Status status = Status::kSolved;
  if (!prox_) {
    status = runDual(p.q.data());
  } else {
    const int max_outer = settings_.max_iterations;
    for (int outer = 0;; ++outer) {
      if (outer > 0) qeff_ = p.q - rho_ * xk_;
      status = runDual(qeff_.data());
      if (status != Status::kSolved) break;
      const double size = infNorm(x_.data(), n_);
      if (!(size <= kDivergence)) {
        status = Status::kDualInfeasible;
        break;
      }
      double step = 0.0;
      for (int i = 0; i < n_; ++i) step = std::max(step, std::abs(x_[i] - xk_[i]));
      if (step > settings_.eps_abs && isUnboundedDirection(p, step)) {
        status = Status::kDualInfeasible;
        break;
      }
      xk_ = x_;
      // P x + q + A'y + w = rho (x_k - x): the original problem is stationary once rho * step is
      // small.
      if (rho_ * step <= settings_.eps_abs) break;
      if (outer + 1 >= max_outer) {
        status = Status::kMaxIterations;
        break;
      }
    }
  }
  finish(p, status);
  return done(info_.status);
}

}  // namespace

std::unique_ptr<Solver> makeActiveSetSolver() { return std::make_unique<ActiveSetSolver>(); }

}  // namespace locoman::qp
