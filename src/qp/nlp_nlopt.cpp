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
  std::vector<int> free;  // the variables NLopt sees (fixed ones, xl = xu, are held at their value)
  Eigen::VectorXd scale;  // x[free[i]] = scale[i] * y[i]
  Eigen::VectorXd x;      // the full point
  void toFull(const double* y) {
    for (size_t i = 0; i < free.size(); ++i) x[free[i]] = scale[static_cast<Eigen::Index>(i)] * y[i];
  }
  std::vector<Side> eq, ineq;
  Eigen::VectorXd g, jac_values, g_full;
  std::vector<int> column;  // per variable: its column among the free ones, or -1
  Eigen::MatrixXd J;  // dense m x (free variables)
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

double objective(unsigned n, const double* y, double* grad, void* data) {
  auto& c = *static_cast<Context*>(data);
  double f = 0.0;
  guarded(c, [&] {
    ++c.evaluations;
    c.toFull(y);
    f = c.nlp->objective(c.x);
    if (grad != nullptr) {
      c.g_full.resize(c.x.size());
      c.nlp->gradient(c.x, c.g_full);
      for (unsigned i = 0; i < n; ++i) grad[i] = c.g_full[c.free[i]] * c.scale[i];
    }
  });
  return f;
}

void rows(Context& c, const std::vector<Side>& sides, unsigned m, double* result, unsigned n, const double* y,
          double* grad) {
  guarded(c, [&] {
    c.toFull(y);
    c.nlp->constraints(c.x, c.g);
    if (grad != nullptr) {
      c.nlp->jacobianValues(c.x, c.jac_values);
      c.J.setZero();
      const auto& jr = c.nlp->jacobianRows();
      const auto& jc = c.nlp->jacobianCols();
      for (size_t k = 0; k < jr.size(); ++k) {
        const int col = c.column[static_cast<size_t>(jc[k])];
        if (col >= 0) c.J(jr[k], col) += c.jac_values[static_cast<Eigen::Index>(k)] * c.scale[col];
      }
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
  c.x = nlp.initialPoint().cwiseMax(nlp.variableLower()).cwiseMin(nlp.variableUpper());
  c.column.assign(static_cast<size_t>(n), -1);
  for (int j = 0; j < n; ++j) {
    if (nlp.variableLower()[j] < nlp.variableUpper()[j]) {
      c.column[static_cast<size_t>(j)] = static_cast<int>(c.free.size());
      c.free.push_back(j);
    }
  }
  const int nf = static_cast<int>(c.free.size());
  c.g.resize(m);
  c.jac_values.resize(static_cast<Eigen::Index>(nlp.jacobianRows().size()));
  c.J.resize(m, nf);
  // Rows without a free variable are constants: kept out of NLopt (a zero row makes SLSQP's least-squares
  // subproblem singular), their violation shows in the result.
  std::vector<bool> has_free(static_cast<size_t>(m), false);
  for (size_t k = 0; k < nlp.jacobianRows().size(); ++k) {
    if (c.column[static_cast<size_t>(nlp.jacobianCols()[k])] >= 0) has_free[static_cast<size_t>(nlp.jacobianRows()[k])] = true;
  }
  for (int i = 0; i < m; ++i) {
    if (!has_free[static_cast<size_t>(i)]) continue;
    const double lo = nlp.constraintLower()[i], hi = nlp.constraintUpper()[i];
    if (lo == hi) {
      c.eq.push_back({i, 1.0, lo});
    } else {
      if (std::isfinite(hi)) c.ineq.push_back({i, 1.0, hi});
      if (std::isfinite(lo)) c.ineq.push_back({i, -1.0, lo});
    }
  }
  const bool auglag = options.algorithm == "AUGLAG_LBFGS";
  c.opt = nlopt_create(auglag ? NLOPT_AUGLAG : NLOPT_LD_SLSQP, static_cast<unsigned>(nf));
  nlopt_opt local = nullptr;
  if (auglag) {
    local = nlopt_create(NLOPT_LD_LBFGS, static_cast<unsigned>(nf));
    nlopt_set_ftol_rel(local, options.ftol_rel);
    nlopt_set_xtol_rel(local, options.xtol_rel);
    nlopt_set_local_optimizer(c.opt, local);
  }
  c.scale = Eigen::VectorXd::Ones(nf);
  if (options.scale_by_hessian && !nlp.hessianRows().empty()) {
    Eigen::VectorXd hv(static_cast<Eigen::Index>(nlp.hessianRows().size()));
    nlp.gaussNewtonHessian(c.x, 1.0, Eigen::VectorXd::Zero(m), hv);
    Eigen::VectorXd diag = Eigen::VectorXd::Zero(n);
    for (size_t k = 0; k < nlp.hessianRows().size(); ++k) {
      if (nlp.hessianRows()[k] == nlp.hessianCols()[k]) diag[nlp.hessianRows()[k]] += hv[static_cast<Eigen::Index>(k)];
    }
    const double floor = std::max(1e-6 * diag.maxCoeff(), 1e-12);
    for (int i = 0; i < nf; ++i) c.scale[i] = 1.0 / std::sqrt(std::max(diag[c.free[static_cast<size_t>(i)]], floor));
  }
  std::vector<double> lb(static_cast<size_t>(nf)), ub(static_cast<size_t>(nf)), x(static_cast<size_t>(nf));
  for (int i = 0; i < nf; ++i) {
    const int j = c.free[static_cast<size_t>(i)];
    lb[static_cast<size_t>(i)] = nlp.variableLower()[j] / c.scale[i];
    ub[static_cast<size_t>(i)] = nlp.variableUpper()[j] / c.scale[i];
    x[static_cast<size_t>(i)] = c.x[j] / c.scale[i];
  }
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
  double f = 0.0;
  const nlopt_result rc = nlopt_optimize(c.opt, x.data(), &f);
  nlopt_destroy(c.opt);
  if (local != nullptr) nlopt_destroy(local);
  if (c.error) std::rethrow_exception(c.error);

  NlpResult r;
  c.toFull(x.data());
  r.x = c.x;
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
