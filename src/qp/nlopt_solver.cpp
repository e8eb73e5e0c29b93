// The "nlopt" back-end: NLopt's LD_SLSQP (sequential least squares, a dense quasi-Newton SQP) on
// the QP, as an offline reference.
//
// Formulation: objective 1/2 x'Px + q'x + c with its gradient; one vector-valued inequality
// constraint holding a_i'x - u_i <= 0 and l_i - a_i'x <= 0 for every finite side of the rows with
// l_i < u_i; one vector-valued equality constraint a_i'x - l_i = 0 for the rows with l_i = u_i; the
// box as NLopt's bounds. The callbacks read the Problem's arrays directly.
//
// Choices (fixed, not tuned per problem):
// - Constraint tolerance eps_abs: NLopt counts a point as feasible, and only then tests
//   convergence, when every constraint is within it.
// - xtol_rel = eps_rel, ftol_rel = eps_rel^2, ftol_abs = 1e-3 eps_abs: near the solution SLSQP's
//   per-step objective change is far below the objective error, so the ftol test is set tighter
//   than the requested accuracy. In practice SLSQP stops when its BFGS model stalls; stationarity
//   then is about 1e-6 of the gradient's size, whatever the tolerances.
// - maxeval = 10 x max_iterations: SLSQP spends one evaluation per major iteration plus its
//   line-search trials, so this bounds the major iterations by about max_iterations.
// - Cold start from the projection of 0 onto the box; warm_start is ignored (a reference result
//   does not depend on earlier solves).
// - SLSQP is dense (O(n^3) time per iteration, O(n^2) memory): setup() refuses problems with
//   n > 2000 with kInvalidInput. Info has no message field; that refusal is documented here only.
//
// Multipliers: NLopt returns none. y and w are ESTIMATES, recovered after the solve from the
// stationarity equations P x + q + A'y + w = 0 restricted to the active rows and bounds (residual
// below max(1e-7, 10 eps_abs)), solved as a dense least-squares problem (complete orthogonal
// decomposition: minimum-norm for degenerate active sets); inactive multipliers are 0.
// Info::dual_residual is computed from these estimates; Info::iterations is NLopt's evaluation
// count.
//
// Statuses: a positive NLopt code with the primal residual within eps_abs + eps_rel ||Ax||_inf is
// kSolved, within 1e3 times that kSolvedInaccurate, beyond it kNumericalError (SLSQP found no
// feasible point, which is no certificate of infeasibility); ||x||_inf >= 1e20 is taken as
// divergence -> kDualInfeasible (as Ipopt's diverging_iterates_tol); MAXEVAL_REACHED ->
// kMaxIterations; MAXTIME_REACHED -> kTimeLimit; ROUNDOFF_LIMITED -> kSolvedInaccurate if the
// point is feasible (within the 1e3 margin), else kNumericalError; FAILURE, OUT_OF_MEMORY,
// FORCED_STOP -> kNumericalError; INVALID_ARGS -> kInvalidInput. The exceptions NLopt's C++ API
// throws for negative codes are caught (the point reached is still written back).

#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlopt.hpp>
#include <stdexcept>
#include <vector>

#include "qp/solvers.hpp"

namespace locoman::qp {
namespace {

/// Largest n accepted: SLSQP's dense linear algebra is O(n^3) per iteration.
constexpr int kMaxVariables = 2000;

/// |x| beyond which the iterates are taken to diverge (Ipopt's diverging_iterates_tol).
constexpr double kDivergedNorm = 1e20;

/// One scalar NLopt constraint: sign * (a_row'x - bound).
struct Row {
  int row;
  double sign;
  double bound;
};

/// What the callbacks read: the problem, the constraint lists and a scratch buffer for A x.
struct Callbacks {
  const Problem* problem = nullptr;
  std::vector<Row> inequalities;
  std::vector<Row> equalities;
  std::vector<int> ineq_upper;  ///< per row: index into inequalities of its upper side, or -1
  std::vector<int> ineq_lower;  ///< per row: index into inequalities of its lower side, or -1
  std::vector<int> eq_index;    ///< per row: index into equalities, or -1
  Eigen::VectorXd Ax;
};

double objectiveCallback(unsigned n, const double* x, double* grad, void* data) {
  const Problem& p = *static_cast<const Callbacks*>(data)->problem;
  const int nn = static_cast<int>(n);
  double f = p.c;
  if (grad != nullptr) std::copy(p.q.data(), p.q.data() + nn, grad);
  for (int j = 0; j < nn; ++j) {
    f += p.q[j] * x[j];
    for (SparseMatrix::InnerIterator it(p.P, j); it; ++it) {
      const int i = static_cast<int>(it.row());
      f += (i == j ? 0.5 : 1.0) * it.value() * x[i] * x[j];  // off-diagonal entries stand for two
      if (grad != nullptr) {
        grad[i] += it.value() * x[j];
        if (i != j) grad[j] += it.value() * x[i];
      }
    }
  }
  return f;
}

/// Fills result (and the row-major gradient, rows x n) for one constraint list. index_a and index_b
/// (may be null) map a row of A to its entries in the list, or -1.
void constraintCallback(Callbacks& cb, const std::vector<Row>& rows,
                        const std::vector<int>& index_a, const std::vector<int>* index_b,
                        unsigned n, double* result, const double* x, double* grad) {
  const Problem& p = *cb.problem;
  const int nn = static_cast<int>(n);
  cb.Ax.setZero();
  for (int j = 0; j < nn; ++j) {
    for (SparseMatrix::InnerIterator it(p.A, j); it; ++it) cb.Ax[it.row()] += it.value() * x[j];
  }
  for (std::size_t k = 0; k < rows.size(); ++k) {
    result[k] = rows[k].sign * (cb.Ax[rows[k].row] - rows[k].bound);
  }
  if (grad == nullptr) return;
  std::fill(grad, grad + rows.size() * n, 0.0);
  auto put = [&](int k, int j, double a) {
    if (k >= 0)
      grad[static_cast<std::size_t>(k) * n + static_cast<std::size_t>(j)] = rows[k].sign * a;
  };
  for (int j = 0; j < nn; ++j) {
    for (SparseMatrix::InnerIterator it(p.A, j); it; ++it) {
      put(index_a[it.row()], j, it.value());
      if (index_b != nullptr) put((*index_b)[it.row()], j, it.value());
    }
  }
}

// NLopt's C++ API catches what a callback throws, stops, and rethrows from optimize() (caught in
// solveImpl).
void inequalityCallback(unsigned m, double* result, unsigned n, const double* x, double* grad,
                        void* data) {
  Callbacks& cb = *static_cast<Callbacks*>(data);
  if (m != cb.inequalities.size()) throw std::invalid_argument("nlopt: inequality count changed");
  constraintCallback(cb, cb.inequalities, cb.ineq_upper, &cb.ineq_lower, n, result, x, grad);
}

void equalityCallback(unsigned m, double* result, unsigned n, const double* x, double* grad,
                      void* data) {
  Callbacks& cb = *static_cast<Callbacks*>(data);
  if (m != cb.equalities.size()) throw std::invalid_argument("nlopt: equality count changed");
  constraintCallback(cb, cb.equalities, cb.eq_index, nullptr, n, result, x, grad);
}

class NloptSolver final : public Solver {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "nlopt"; }

  [[nodiscard]] Status setup(const Problem& problem, const Settings& settings) override {
    const auto start = std::chrono::steady_clock::now();
    ready_ = false;
    info_ = Info{};
    info_.status = Status::kInvalidInput;
    try {
      settings.validate();
    } catch (const std::invalid_argument&) {
      return info_.status;
    }
    if (!problem.check().empty() || problem.n > kMaxVariables) return info_.status;
    settings_ = settings;
    n_ = problem.n;
    m_ = problem.m;
    nnz_p_ = problem.P.nonZeros();
    nnz_a_ = problem.A.nonZeros();
    has_box_ = problem.hasBox();
    x_ = Eigen::VectorXd::Zero(n_);
    y_ = Eigen::VectorXd::Zero(m_);
    w_ = has_box_ ? Eigen::VectorXd::Zero(n_) : Eigen::VectorXd();
    ready_ = true;
    info_.status = Status::kSolved;  // "ready"; solve() overwrites it
    info_.setup_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return Status::kSolved;
  }

  [[nodiscard]] Status solve(const Problem& problem) noexcept override {
    const auto start = std::chrono::steady_clock::now();
    const double setup_time = info_.setup_time;
    info_ = Info{};
    info_.setup_time = setup_time;
    try {
      info_.status = solveImpl(problem);
    } catch (...) {
      info_.status = Status::kNumericalError;
    }
    info_.solve_time =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return info_.status;
  }

  [[nodiscard]] const Eigen::VectorXd& x() const noexcept override { return x_; }
  [[nodiscard]] const Eigen::VectorXd& y() const noexcept override { return y_; }
  [[nodiscard]] const Eigen::VectorXd& w() const noexcept override { return w_; }
  [[nodiscard]] const Info& info() const noexcept override { return info_; }

 private:
  Status solveImpl(const Problem& problem) {
    if (!ready_ || problem.n != n_ || problem.m != m_ || problem.P.nonZeros() != nnz_p_ ||
        problem.A.nonZeros() != nnz_a_ || problem.hasBox() != has_box_ ||
        !problem.check().empty()) {
      return Status::kInvalidInput;
    }
    x_.setZero();
    y_.setZero();
    w_.setZero();
    const auto n = static_cast<unsigned>(n_);

    // Constraint lists from the current bounds (which rows are equalities may change between
    // solves).
    Callbacks cb;
    cb.problem = &problem;
    cb.ineq_upper.assign(static_cast<std::size_t>(m_), -1);
    cb.ineq_lower.assign(static_cast<std::size_t>(m_), -1);
    cb.eq_index.assign(static_cast<std::size_t>(m_), -1);
    cb.Ax.resize(m_);
    for (int i = 0; i < m_; ++i) {
      if (problem.l[i] == problem.u[i]) {
        cb.eq_index[i] = static_cast<int>(cb.equalities.size());
        cb.equalities.push_back({i, 1.0, problem.l[i]});
        continue;
      }
      if (std::isfinite(problem.u[i])) {
        cb.ineq_upper[i] = static_cast<int>(cb.inequalities.size());
        cb.inequalities.push_back({i, 1.0, problem.u[i]});
      }
      if (std::isfinite(problem.l[i])) {
        cb.ineq_lower[i] = static_cast<int>(cb.inequalities.size());
        cb.inequalities.push_back({i, -1.0, problem.l[i]});
      }
    }

    std::vector<double> x(n, 0.0);
    nlopt::result result = nlopt::FAILURE;
    bool invalid_args = false;
    {
      nlopt::opt opt(nlopt::LD_SLSQP, n);
      opt.set_min_objective(objectiveCallback, &cb);
      if (!cb.inequalities.empty()) {
        opt.add_inequality_mconstraint(
            inequalityCallback, &cb,
            std::vector<double>(cb.inequalities.size(), settings_.eps_abs));
      }
      if (!cb.equalities.empty()) {
        opt.add_equality_mconstraint(equalityCallback, &cb,
                                     std::vector<double>(cb.equalities.size(), settings_.eps_abs));
      }
      if (has_box_) {
        opt.set_lower_bounds(std::vector<double>(problem.xl.data(), problem.xl.data() + n_));
        opt.set_upper_bounds(std::vector<double>(problem.xu.data(), problem.xu.data() + n_));
        for (int j = 0; j < n_; ++j) x[j] = std::clamp(0.0, problem.xl[j], problem.xu[j]);
      }
      opt.set_xtol_rel(settings_.eps_rel);
      opt.set_ftol_rel(settings_.eps_rel * settings_.eps_rel);
      opt.set_ftol_abs(1e-3 * settings_.eps_abs);
      opt.set_maxeval(10 * settings_.max_iterations);
      if (std::isfinite(settings_.time_limit)) opt.set_maxtime(settings_.time_limit);
      double f = 0.0;
      try {
        result = opt.optimize(x, f);
      } catch (const nlopt::roundoff_limited&) {
        result = nlopt::ROUNDOFF_LIMITED;
      } catch (const nlopt::forced_stop&) {
        result = nlopt::FORCED_STOP;
      } catch (const std::invalid_argument&) {
        invalid_args = true;
      } catch (const std::bad_alloc&) {
        result = nlopt::OUT_OF_MEMORY;
      } catch (const std::runtime_error&) {
        result = nlopt::FAILURE;
      }
      if (!invalid_args) result = opt.last_optimize_result();
      info_.iterations = opt.get_numevals();
    }
    if (invalid_args) return Status::kInvalidInput;
    for (int j = 0; j < n_; ++j) x_[j] = x[j];
    if (!x_.allFinite()) return Status::kNumericalError;
    if (x_.lpNorm<Eigen::Infinity>() >= kDivergedNorm) {
      info_.objective = problem.objective(x_);
      return Status::kDualInfeasible;
    }

    estimateMultipliers(problem);
    const KktResiduals r = kktResiduals(problem, x_, y_, w_);
    info_.objective = r.objective;
    info_.primal_residual = r.primal;
    info_.dual_residual = r.dual;

    const double primal_tol = settings_.eps_abs + settings_.eps_rel * r.scale_primal;
    const bool feasible = r.primal <= primal_tol;
    const bool nearly_feasible = r.primal <= 1e3 * primal_tol;
    switch (result) {
      case nlopt::SUCCESS:
      case nlopt::STOPVAL_REACHED:
      case nlopt::FTOL_REACHED:
      case nlopt::XTOL_REACHED:
        return feasible ? Status::kSolved
                        : (nearly_feasible ? Status::kSolvedInaccurate : Status::kNumericalError);
      case nlopt::MAXEVAL_REACHED:
        return Status::kMaxIterations;
      case nlopt::MAXTIME_REACHED:
        return Status::kTimeLimit;
      case nlopt::ROUNDOFF_LIMITED:
        return nearly_feasible ? Status::kSolvedInaccurate : Status::kNumericalError;
      case nlopt::INVALID_ARGS:
        return Status::kInvalidInput;
      default:
        return Status::kNumericalError;
    }
  }

  /// Least-squares estimate of the multipliers of the active rows and bounds at x_ (see the file
  /// comment).
  void estimateMultipliers(const Problem& problem) {
    const double active_tol = std::max(1e-7, 10.0 * settings_.eps_abs);
    const Eigen::VectorXd Ax = problem.A * x_;
    std::vector<int> rows;
    for (int i = 0; i < m_; ++i) {
      if (std::abs(Ax[i] - problem.u[i]) <= active_tol ||
          std::abs(Ax[i] - problem.l[i]) <= active_tol) {
        rows.push_back(i);
      }
    }
    std::vector<int> bounds;
    for (int j = 0; has_box_ && j < n_; ++j) {
      if (std::abs(x_[j] - problem.xu[j]) <= active_tol ||
          std::abs(x_[j] - problem.xl[j]) <= active_tol) {
        bounds.push_back(j);
      }
    }
    const Eigen::Index k = static_cast<Eigen::Index>(rows.size() + bounds.size());
    if (k == 0) return;
    // Columns: A' restricted to the active rows, then unit vectors of the active bounds.
    const Eigen::MatrixXd At = Eigen::MatrixXd(problem.A.transpose());
    Eigen::MatrixXd G(n_, k);
    Eigen::Index col = 0;
    for (const int i : rows) G.col(col++) = At.col(i);
    for (const int j : bounds) G.col(col++) = Eigen::VectorXd::Unit(n_, j);
    const Eigen::VectorXd gradient = problem.P.selfadjointView<Eigen::Upper>() * x_ + problem.q;
    const Eigen::VectorXd multipliers = G.completeOrthogonalDecomposition().solve(-gradient);
    col = 0;
    for (const int i : rows) y_[i] = multipliers[col++];
    for (const int j : bounds) w_[j] = multipliers[col++];
  }

  Settings settings_;
  int n_ = 0;
  int m_ = 0;
  Eigen::Index nnz_p_ = 0;
  Eigen::Index nnz_a_ = 0;
  bool has_box_ = false;
  bool ready_ = false;
  Eigen::VectorXd x_;
  Eigen::VectorXd y_;
  Eigen::VectorXd w_;
  Info info_;
};

}  // namespace

std::unique_ptr<Solver> makeNloptSolver() { return std::make_unique<NloptSolver>(); }

}  // namespace locoman::qp
