// The "ipopt" back-end: COIN-OR Ipopt 3.11 on the QP, as an offline reference.
//
// The QP is handed to Ipopt as a TNLP whose callbacks read the Problem's arrays directly (no
// copies): the objective 1/2 x'Px + q'x + c and its gradient; the constraints g(x) = A x with
// bounds l, u; the box as variable bounds; the exact Hessian P (constant; given as its lower
// triangle, Ipopt's convention); the Jacobian A (constant). Infinite bounds map to Ipopt's +-1e19
// (nlp_lower_bound_inf / nlp_upper_bound_inf).
//
// Multipliers: Ipopt's stationarity is grad f + J'lambda - z_L + z_U = 0 with z_L, z_U >= 0 and
// lambda_i >= 0 at an active upper row bound, so locoman's y = lambda and w = z_U - z_L.
//
// Options beyond the Settings mapping (tol, constr_viol_tol, dual_inf_tol, compl_inf_tol =
// eps_abs; max_iter; the time limit is checked on the wall clock in intermediate_callback, which stops Ipopt and
// reports kTimeLimit: Ipopt 3.11's own max_cpu_time reads the process CPU time at a clock tick's resolution, so a
// small problem solved within one tick never exceeded even a limit of 1e-9 s, and how often depended on the host):
// - jac_c_constant, jac_d_constant, hessian_constant: evaluated once per solve;
// - bound_relax_factor 0: Ipopt by default relaxes every bound by 1e-8 max(1, |bound|), and rows
//   then end outside the user's bounds by up to that much;
// - fixed_variable_treatment make_constraint: 3.11's default (make_parameter) removes fixed
//   variables (xl = xu) and reports zero bound multipliers for them;
// - mehrotra_algorithm was tried and is NOT set: it disables the line search and restoration phase
//   through which Ipopt detects infeasibility (an infeasible QP then ran to max_iter).
//
// Every solve builds a fresh IpoptApplication (an offline back-end: allocation is fine), reads no
// ipopt.opt file, and starts cold from the projection of 0 onto the box, so results do not depend
// on earlier solves (warm_start is ignored). Exceptions never cross the Ipopt callbacks: each
// callback body runs in guarded(), which turns an exception into "evaluation failed".

// Ipopt 3.11's IpSmartPtr.hpp includes <cstddef> only under HAVE_CSTDDEF. pkg-config's cflags for
// ipopt already pass -DHAVE_CSTDDEF, hence the guard (a second, different definition would warn).
#ifndef HAVE_CSTDDEF
#define HAVE_CSTDDEF
#endif
#include <algorithm>
#include <chrono>
#include <cmath>
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <sstream>
#include <stdexcept>

#include "qp/solvers.hpp"

namespace locoman::qp {
namespace {

/// Ipopt's default representation of an infinite bound.
constexpr double kIpoptInf = 1e19;

double toIpoptBound(double value) { return std::clamp(value, -kIpoptInf, kIpoptInf); }

/// Runs a callback body so that no exception crosses into Ipopt: one becomes "evaluation failed".
template <typename Body>
bool guarded(Body&& body) noexcept {
  try {
    return body();
  } catch (...) {
    return false;
  }
}

/// The QP as an Ipopt TNLP. Holds a pointer to the problem (values are read at every callback) and
/// writes the solution into the vectors it is given.
class QpNlp final : public Ipopt::TNLP {
 public:
  QpNlp(const Problem& problem, Eigen::VectorXd& x, Eigen::VectorXd& y, Eigen::VectorXd& w,
        std::chrono::steady_clock::time_point deadline)
      : p_(&problem), x_(&x), y_(&y), w_(&w), deadline_(deadline) {}

  [[nodiscard]] bool finalized() const noexcept { return finalized_; }
  [[nodiscard]] bool timedOut() const noexcept { return timed_out_; }

  bool intermediate_callback(Ipopt::AlgorithmMode /*mode*/, Ipopt::Index /*iter*/, Ipopt::Number /*obj_value*/,
                             Ipopt::Number /*inf_pr*/, Ipopt::Number /*inf_du*/, Ipopt::Number /*mu*/,
                             Ipopt::Number /*d_norm*/, Ipopt::Number /*regularization_size*/,
                             Ipopt::Number /*alpha_du*/, Ipopt::Number /*alpha_pr*/, Ipopt::Index /*ls_trials*/,
                             const Ipopt::IpoptData* /*ip_data*/,
                             Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    if (std::chrono::steady_clock::now() > deadline_) timed_out_ = true;
    return !timed_out_;
  }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override {
    return guarded([&] {
      n = p_->n;
      m = p_->m;
      nnz_jac_g = static_cast<Ipopt::Index>(p_->A.nonZeros());
      nnz_h_lag = static_cast<Ipopt::Index>(p_->P.nonZeros());
      index_style = C_STYLE;
      return true;
    });
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    return guarded([&] {
      const bool box = p_->hasBox();
      for (Ipopt::Index j = 0; j < n; ++j) {
        x_l[j] = box ? toIpoptBound(p_->xl[j]) : -kIpoptInf;
        x_u[j] = box ? toIpoptBound(p_->xu[j]) : kIpoptInf;
      }
      for (Ipopt::Index i = 0; i < m; ++i) {
        g_l[i] = toIpoptBound(p_->l[i]);
        g_u[i] = toIpoptBound(p_->u[i]);
      }
      return true;
    });
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z,
                          Ipopt::Number* z_L, Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override {
    return guarded([&] {
      const bool box = p_->hasBox();
      for (Ipopt::Index j = 0; j < n; ++j) {
        if (init_x) x[j] = box ? std::clamp(0.0, p_->xl[j], p_->xu[j]) : 0.0;
        if (init_z) z_L[j] = z_U[j] = 0.0;
      }
      if (init_lambda) std::fill(lambda, lambda + m, 0.0);
      return true;
    });
  }

  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/,
              Ipopt::Number& obj_value) override {
    return guarded([&] {
      double f = p_->c;
      for (Ipopt::Index j = 0; j < n; ++j) {
        f += p_->q[j] * x[j];
        for (SparseMatrix::InnerIterator it(p_->P, j); it; ++it) {
          const double pij_xi_xj = it.value() * x[it.row()] * x[j];
          f += it.row() == j ? 0.5 * pij_xi_xj : pij_xi_xj;  // off-diagonal entries stand for two
        }
      }
      obj_value = f;
      return std::isfinite(f);
    });
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/,
                   Ipopt::Number* grad_f) override {
    return guarded([&] {
      for (Ipopt::Index j = 0; j < n; ++j) grad_f[j] = p_->q[j];
      for (Ipopt::Index j = 0; j < n; ++j) {
        for (SparseMatrix::InnerIterator it(p_->P, j); it; ++it) {
          grad_f[it.row()] += it.value() * x[j];
          if (it.row() != j) grad_f[j] += it.value() * x[it.row()];
        }
      }
      return true;
    });
  }

  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/, Ipopt::Index m,
              Ipopt::Number* g) override {
    return guarded([&] {
      std::fill(g, g + m, 0.0);
      for (Ipopt::Index j = 0; j < n; ++j) {
        for (SparseMatrix::InnerIterator it(p_->A, j); it; ++it) g[it.row()] += it.value() * x[j];
      }
      return true;
    });
  }

  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* /*x*/, bool /*new_x*/, Ipopt::Index /*m*/,
                  Ipopt::Index nele_jac, Ipopt::Index* iRow, Ipopt::Index* jCol,
                  Ipopt::Number* values) override {
    return guarded([&] {
      if (nele_jac != p_->A.nonZeros()) return false;
      if (values == nullptr) {
        // Structure: A's CSC pattern, entry k = (row, column).
        Ipopt::Index k = 0;
        for (Ipopt::Index j = 0; j < n; ++j) {
          for (SparseMatrix::InnerIterator it(p_->A, j); it; ++it, ++k) {
            iRow[k] = static_cast<Ipopt::Index>(it.row());
            jCol[k] = j;
          }
        }
      } else {
        std::copy(p_->A.valuePtr(), p_->A.valuePtr() + nele_jac, values);
      }
      return true;
    });
  }

  bool eval_h(Ipopt::Index n, const Ipopt::Number* /*x*/, bool /*new_x*/, Ipopt::Number obj_factor,
              Ipopt::Index /*m*/, const Ipopt::Number* /*lambda*/, bool /*new_lambda*/,
              Ipopt::Index nele_hess, Ipopt::Index* iRow, Ipopt::Index* jCol,
              Ipopt::Number* values) override {
    return guarded([&] {
      if (nele_hess != p_->P.nonZeros()) return false;
      if (values == nullptr) {
        // Ipopt wants the lower triangle; P stores the upper one, so entry (i, j), i <= j, is given
        // as (j, i).
        Ipopt::Index k = 0;
        for (Ipopt::Index j = 0; j < n; ++j) {
          for (SparseMatrix::InnerIterator it(p_->P, j); it; ++it, ++k) {
            iRow[k] = j;
            jCol[k] = static_cast<Ipopt::Index>(it.row());
          }
        }
      } else {
        // The constraints are linear: the Hessian of the Lagrangian is obj_factor * P.
        const double* p = p_->P.valuePtr();
        for (Ipopt::Index k = 0; k < nele_hess; ++k) values[k] = obj_factor * p[k];
      }
      return true;
    });
  }

  void finalize_solution(Ipopt::SolverReturn /*status*/, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number* /*g*/, const Ipopt::Number* lambda,
                         Ipopt::Number /*obj_value*/, const Ipopt::IpoptData* /*ip_data*/,
                         Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    // The output vectors are sized at setup, so nothing here allocates or throws.
    if (n != x_->size() || m != y_->size()) return;
    std::copy(x, x + n, x_->data());
    std::copy(lambda, lambda + m, y_->data());
    if (w_->size() == n) {
      for (Ipopt::Index j = 0; j < n; ++j) (*w_)[j] = z_U[j] - z_L[j];
    }
    finalized_ = true;
  }

 private:
  const Problem* p_;
  Eigen::VectorXd* x_;
  Eigen::VectorXd* y_;
  Eigen::VectorXd* w_;
  std::chrono::steady_clock::time_point deadline_;
  bool finalized_ = false;
  bool timed_out_ = false;
};

Status mapStatus(Ipopt::ApplicationReturnStatus status) {
  switch (status) {
    case Ipopt::Solve_Succeeded:
      return Status::kSolved;
    case Ipopt::Solved_To_Acceptable_Level:
      return Status::kSolvedInaccurate;
    case Ipopt::Infeasible_Problem_Detected:
      return Status::kPrimalInfeasible;
    case Ipopt::Diverging_Iterates:
      return Status::kDualInfeasible;
    case Ipopt::Maximum_Iterations_Exceeded:
      return Status::kMaxIterations;
    case Ipopt::Maximum_CpuTime_Exceeded:
      return Status::kTimeLimit;
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
    case Ipopt::Invalid_Problem_Definition:
    case Ipopt::Invalid_Option:
    case Ipopt::Invalid_Number_Detected:
      return Status::kInvalidInput;
    default:
      return Status::kNumericalError;
  }
}

class IpoptSolver final : public Solver {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "ipopt"; }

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
    if (!problem.check().empty()) return info_.status;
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
    info_.status = Status::kInvalidInput;
    try {
      info_.status = solveImpl(problem, start);
    } catch (...) {
      // Ipopt catches its own exceptions; whatever escapes (std::bad_alloc) is a numerical outcome
      // here.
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
  Status solveImpl(const Problem& problem, std::chrono::steady_clock::time_point start) {
    if (!ready_ || problem.n != n_ || problem.m != m_ || problem.P.nonZeros() != nnz_p_ ||
        problem.A.nonZeros() != nnz_a_ || problem.hasBox() != has_box_ ||
        !problem.check().empty()) {
      return Status::kInvalidInput;
    }
    x_.setZero();
    y_.setZero();
    w_.setZero();

    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    Ipopt::SmartPtr<Ipopt::OptionsList> options = app->Options();
    // Ipopt needs tol > 0; Settings allows eps_abs = 0 when eps_rel > 0.
    const double tol = settings_.eps_abs > 0.0 ? settings_.eps_abs : settings_.eps_rel;
    bool ok = options->SetStringValue("sb", "yes");
    ok = ok && options->SetIntegerValue("print_level", settings_.verbose ? 5 : 0);
    ok = ok && options->SetNumericValue("tol", tol);
    ok = ok && options->SetNumericValue("constr_viol_tol", tol);
    ok = ok && options->SetNumericValue("dual_inf_tol", tol);
    ok = ok && options->SetNumericValue("compl_inf_tol", tol);
    ok = ok && options->SetIntegerValue("max_iter", settings_.max_iterations);
    ok = ok && options->SetNumericValue("nlp_lower_bound_inf", -kIpoptInf);
    ok = ok && options->SetNumericValue("nlp_upper_bound_inf", kIpoptInf);
    ok = ok && options->SetStringValue("jac_c_constant", "yes");
    ok = ok && options->SetStringValue("jac_d_constant", "yes");
    ok = ok && options->SetStringValue("hessian_constant", "yes");
    // See the file comment for these two.
    ok = ok && options->SetNumericValue("bound_relax_factor", 0.0);
    ok = ok && options->SetStringValue("fixed_variable_treatment", "make_constraint");
    if (!ok) return Status::kInvalidInput;
    // An empty option stream: Initialize() would read an ipopt.opt from the working directory.
    std::istringstream no_options_file;
    if (app->Initialize(no_options_file) != Ipopt::Solve_Succeeded) return Status::kInvalidInput;

    const auto deadline =
        std::isfinite(settings_.time_limit)
            ? start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                          std::chrono::duration<double>(std::min(settings_.time_limit, 1e9)))
            : std::chrono::steady_clock::time_point::max();
    auto* nlp = new QpNlp(problem, x_, y_, w_, deadline);
    const Ipopt::SmartPtr<Ipopt::TNLP> tnlp = nlp;  // owns nlp from here on
    const Ipopt::ApplicationReturnStatus ipopt_status = app->OptimizeTNLP(tnlp);
    const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics();
    if (Ipopt::IsValid(stats)) info_.iterations = stats->IterationCount();

    const Status status = nlp->timedOut() ? Status::kTimeLimit : mapStatus(ipopt_status);
    if (nlp->finalized()) {
      const KktResiduals r = kktResiduals(problem, x_, y_, w_);
      info_.objective = r.objective;
      info_.primal_residual = r.primal;
      info_.dual_residual = r.dual;
    }
    return status;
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

std::unique_ptr<Solver> makeIpoptSolver() { return std::make_unique<IpoptSolver>(); }

}  // namespace locoman::qp
