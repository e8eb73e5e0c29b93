// NLopt back-end of the NLP description (include/locoman/qp/nlp.hpp), for small instances (the reference that
// Ipopt is checked against).
//
// The same callbacks as Ipopt's, densified: objective and gradient; one vector equality constraint
// g_i(x) - gl_i = 0 for the rows with gl_i = gu_i; one vector inequality constraint holding g_i(x) - gu_i <= 0
// and gl_i - g_i(x) <= 0 for the finite sides of the other rows; the variable bounds as NLopt's bounds.
// LD_SLSQP is dense (O(n^2) memory, O(n^3) per iteration), hence the limit on n. AUGLAG_LBFGS is NLopt's
// augmented Lagrangian around LD_LBFGS. Exceptions never cross NLopt: a callback stores the first one, forces
// NLopt to stop, and solveNlopt() rethrows it.
#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <stdexcept>
#include <vector>

#include "locoman/qp/nlp.hpp"

namespace locoman::qp {

namespace {

constexpr int kMaxVariables = 3000;

struct Side {
  int row;
  double sign;   // +1: g - bound, -1: bound - g
  double bound;
};

struct Context {
  Nlp* nlp = nullptr;
  nlopt_opt opt = nullptr;
  std::vector<Side> eq, ineq;
  Eigen::VectorXd g, jac_values;
  Eigen::MatrixXd J;  // dense m x n
  std::exception_ptr error;
  int evaluations = 0;
};

template <typename Body>
void guarded(Context& c, Body&& body) noexcept {
  try {
    body();
  } catch (...) {
    if (!c.error) c.error = std::current_exception();
    nlopt_force_stop(c.opt);
  }
}

double objective(unsigned n, const double* x, double* grad, void* data) {
  auto& c = *static_cast<Context*>(data);
  double f = 0.0;
  guarded(c, [&] {
    ++c.evaluations;
    const Eigen::Map<const Eigen::VectorXd> xv(x, n);
    f = c.nlp->objective(xv);
    if (grad != nullptr) {
      Eigen::Map<Eigen::VectorXd> gv(grad, n);
      c.nlp->gradient(xv, gv);
    }
  });
  return f;
}

void rows(Context& c, const std::vector<Side>& sides, unsigned m, double* result, unsigned n, const double* x,
          double* grad) {
  guarded(c, [&] {
    const Eigen::Map<const Eigen::VectorXd> xv(x, n);
    c.nlp->constraints(xv, c.g);
    if (grad != nullptr) {
      c.nlp->jacobianValues(xv, c.jac_values);
      c.J.setZero();
      const auto& jr = c.nlp->jacobianRows();
      const auto& jc = c.nlp->jacobianCols();
      for (size_t k = 0; k < jr.size(); ++k) c.J(jr[k], jc[k]) += c.jac_values[static_cast<Eigen::Index>(k)];
    }
    for (unsigned i = 0; i < m; ++i) {
      const Side& s = sides[i];
      result[i] = s.sign * (c.g[s.row] - s.bound);
      if (grad != nullptr) {
        for (unsigned j = 0; j < n; ++j) grad[i * n + j] = s.sign * c.J(s.row, static_cast<Eigen::Index>(j));
      }
    }
  });
}

void equalities(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto& c = *static_cast<Context*>(data);
  rows(c, c.eq, m, result, n, x, grad);
}

void inequalities(unsigned m, double* result, unsigned n, const double* x, double* grad, void* data) {
  auto& c = *static_cast<Context*>(data);
  rows(c, c.ineq, m, result, n, x, grad);
}

}  // namespace

void NloptOptions::validate() const {
  if (algorithm != "LD_SLSQP" && algorithm != "AUGLAG_LBFGS") {
    throw std::invalid_argument("nlopt options: algorithm '" + algorithm + "' (expected LD_SLSQP or AUGLAG_LBFGS)");
  }
  if (!(constraint_tol > 0.0) || !(ftol_rel >= 0.0) || !(xtol_rel >= 0.0) || max_evaluations < 1 ||
      !(max_time > 0.0)) {
    throw std::invalid_argument("nlopt options: tolerances must be >= 0 (constraint_tol > 0), limits positive");
  }
}

NlpResult solveNlopt(Nlp& nlp, const NloptOptions& options) {
  options.validate();
  if (!nlp.frozen()) nlp.freeze();
  const int n = nlp.numVariables();
  const int m = nlp.numConstraints();
  if (n > kMaxVariables) {
    throw std::invalid_argument("solveNlopt: " + std::to_string(n) + " variables; NLopt's dense SLSQP is limited to " +
                                std::to_string(kMaxVariables) + " here");
  }
  const auto start = std::chrono::steady_clock::now();
  Context c;
  c.nlp = &nlp;
  c.g.resize(m);
  c.jac_values.resize(static_cast<Eigen::Index>(nlp.jacobianRows().size()));
  c.J.resize(m, n);
  for (int i = 0; i < m; ++i) {
    const double lo = nlp.constraintLower()[i], hi = nlp.constraintUpper()[i];
    if (lo == hi) {
      c.eq.push_back({i, 1.0, lo});
    } else {
      if (std::isfinite(hi)) c.ineq.push_back({i, 1.0, hi});
      if (std::isfinite(lo)) c.ineq.push_back({i, -1.0, lo});
    }
  }
  const bool auglag = options.algorithm == "AUGLAG_LBFGS";
  c.opt = nlopt_create(auglag ? NLOPT_AUGLAG : NLOPT_LD_SLSQP, static_cast<unsigned>(n));
  nlopt_opt local = nullptr;
  if (auglag) {
    local = nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(n));
    nlopt_set_ftol_rel(local, options.ftol_rel);
    nlopt_set_xtol_rel(local, options.xtol_rel);
    nlopt_set_local_optimizer(c.opt, local);
  }
  std::vector<double> lb(nlp.variableLower().data(), nlp.variableLower().data() + n);
  std::vector<double> ub(nlp.variableUpper().data(), nlp.variableUpper().data() + n);
  nlopt_set_lower_bounds(c.opt, lb.data());
  nlopt_set_upper_bounds(c.opt, ub.data());
  nlopt_set_min_objective(c.opt, objective, &c);
  if (!c.eq.empty()) {
    const std::vector<double> tol(c.eq.size(), options.constraint_tol);
    nlopt_add_equality_mconstraint(c.opt, static_cast<unsigned>(c.eq.size()), equalities, &c, tol.data());
  }
  if (!c.ineq.empty()) {
    const std::vector<double> tol(c.ineq.size(), options.constraint_tol);
    nlopt_add_inequality_mconstraint(c.opt, static_cast<unsigned>(c.ineq.size()), inequalities, &c, tol.data());
  }
  nlopt_set_ftol_rel(c.opt, options.ftol_rel);
  nlopt_set_xtol_rel(c.opt, options.xtol_rel);
  nlopt_set_maxeval(c.opt, options.max_evaluations);
  nlopt_set_maxtime(c.opt, options.max_time);
  std::vector<double> x(nlp.initialPoint().data(), nlp.initialPoint().data() + n);
  for (int j = 0; j < n; ++j) x[static_cast<size_t>(j)] = std::clamp(x[static_cast<size_t>(j)], lb[static_cast<size_t>(j)], ub[static_cast<size_t>(j)]);
  double f = 0.0;
  const nlopt_result rc = nlopt_optimize(c.opt, x.data(), &f);
  nlopt_destroy(c.opt);
  if (local != nullptr) nlopt_destroy(local);
  if (c.error) std::rethrow_exception(c.error);

  NlpResult r;
  r.x = Eigen::Map<const Eigen::VectorXd>(x.data(), n);
  r.iterations = c.evaluations;
  r.objective = nlp.objective(r.x);
  r.max_violation = nlp.maxViolation(r.x, &r.worst_row);
  r.solver_status = nlopt_result_to_string(rc);
  const bool feasible = r.max_violation <= 1e3 * options.constraint_tol;
  switch (rc) {
    case NLOPT_SUCCESS:
    case NLOPT_STOPVAL_REACHED:
    case NLOPT_FTOL_REACHED:
    case NLOPT_XTOL_REACHED:
      r.status = feasible ? NlpStatus::kConverged : NlpStatus::kInfeasible;
      r.explanation = feasible ? "converged (NLopt's ftol/xtol criterion) at a feasible point"
                               : "NLopt stopped at a point that violates the constraints";
      break;
    case NLOPT_ROUNDOFF_LIMITED:
      r.status = feasible ? NlpStatus::kAcceptable : NlpStatus::kNumericalError;
      r.explanation = "NLopt stopped by round-off";
      break;
    case NLOPT_MAXEVAL_REACHED:
      r.status = NlpStatus::kMaxIterations;
      r.explanation = "NLopt reached max_evaluations";
      break;
    case NLOPT_MAXTIME_REACHED:
      r.status = NlpStatus::kTimeLimit;
      r.explanation = "NLopt reached max_time";
      break;
    case NLOPT_INVALID_ARGS:
      r.status = NlpStatus::kInvalidProblem;
      r.explanation = "NLopt rejected the arguments (bounds, start)";
      break;
    default:
      r.status = NlpStatus::kNumericalError;
      r.explanation = "NLopt failed";
      break;
  }
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

std::string nloptVersion() {
  int major = 0, minor = 0, bugfix = 0;
  nlopt_version(&major, &minor, &bugfix);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix);
}

}  // namespace locoman::qp
