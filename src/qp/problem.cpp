#include "locoman/qp/problem.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace locoman::qp {

const char* toString(Status status) noexcept {
  switch (status) {
    case Status::kSolved:
      return "solved";
    case Status::kSolvedInaccurate:
      return "solved_inaccurate";
    case Status::kPrimalInfeasible:
      return "primal_infeasible";
    case Status::kDualInfeasible:
      return "dual_infeasible";
    case Status::kMaxIterations:
      return "max_iterations";
    case Status::kTimeLimit:
      return "time_limit";
    case Status::kNumericalError:
      return "numerical_error";
    case Status::kInvalidInput:
      return "invalid_input";
  }
  return "unknown";
}

void Settings::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0)) throw std::invalid_argument(std::string("qp::Settings::") + name + ": expected > 0, got " + std::to_string(v));
  };
  positive(eps_abs + eps_rel, "eps_abs + eps_rel");
  if (eps_abs < 0.0 || eps_rel < 0.0 || eps_gap_abs < 0.0 || eps_gap_rel < 0.0) {
    throw std::invalid_argument("qp::Settings: tolerances must be non-negative");
  }
  positive(eps_infeasible, "eps_infeasible");
  if (max_iterations < 1) {
    throw std::invalid_argument("qp::Settings::max_iterations: expected >= 1, got " + std::to_string(max_iterations));
  }
  positive(time_limit, "time_limit");
}

namespace {
bool finite(const Eigen::Ref<const Eigen::VectorXd>& v) { return v.allFinite(); }
bool finiteValues(const SparseMatrix& M) {
  for (int k = 0; k < M.nonZeros(); ++k) {
    if (!std::isfinite(M.valuePtr()[k])) return false;
  }
  return true;
}
}  // namespace

std::string Problem::check() const {
  std::ostringstream why;
  auto dims = [&](const char* what, Eigen::Index got, Eigen::Index expected) {
    if (got != expected && why.tellp() == 0) why << what << ": expected size " << expected << ", got " << got;
  };
  if (n < 0 || m < 0) return "negative dimensions n = " + std::to_string(n) + ", m = " + std::to_string(m);
  dims("P rows", P.rows(), n);
  dims("P cols", P.cols(), n);
  dims("q", q.size(), n);
  dims("A rows", A.rows(), m);
  dims("A cols", A.cols(), n);
  dims("l", l.size(), m);
  dims("u", u.size(), m);
  if (xl.size() != 0 || xu.size() != 0) {
    dims("xl", xl.size(), n);
    dims("xu", xu.size(), n);
  }
  if (why.tellp() != 0) return why.str();
  if (!P.isCompressed() || !A.isCompressed()) return "P and A must be compressed (makeCompressed())";
  if (!finiteValues(P)) return "P has a non-finite entry";
  if (!finiteValues(A)) return "A has a non-finite entry";
  if (!finite(q)) return "q has a non-finite entry";
  if (!std::isfinite(c)) return "the objective constant is not finite";
  for (int j = 0; j < n; ++j) {
    for (SparseMatrix::InnerIterator it(P, j); it; ++it) {
      if (it.row() > j) return "P must be upper triangular: entry (" + std::to_string(it.row()) + ", " + std::to_string(j) + ")";
    }
  }
  for (int i = 0; i < m; ++i) {
    if (std::isnan(l[i]) || std::isnan(u[i])) return "bound of row " + std::to_string(i) + " is NaN";
    if (l[i] > u[i]) {
      return "row " + std::to_string(i) + ": lower bound " + std::to_string(l[i]) + " > upper bound " + std::to_string(u[i]);
    }
    if (l[i] == kInf || u[i] == -kInf) return "row " + std::to_string(i) + ": bounds exclude every value";
  }
  for (int j = 0; j < xl.size(); ++j) {
    if (std::isnan(xl[j]) || std::isnan(xu[j])) return "box bound of variable " + std::to_string(j) + " is NaN";
    if (xl[j] > xu[j]) {
      return "variable " + std::to_string(j) + ": lower bound " + std::to_string(xl[j]) + " > upper bound " +
             std::to_string(xu[j]);
    }
    if (xl[j] == kInf || xu[j] == -kInf) return "variable " + std::to_string(j) + ": box excludes every value";
  }
  return {};
}

double Problem::objective(const Eigen::Ref<const Eigen::VectorXd>& x) const {
  const Eigen::VectorXd Px = P.selfadjointView<Eigen::Upper>() * x;
  return 0.5 * x.dot(Px) + q.dot(x) + c;
}

KktResiduals kktResiduals(const Problem& p, const Eigen::Ref<const Eigen::VectorXd>& x,
                          const Eigen::Ref<const Eigen::VectorXd>& y, const Eigen::Ref<const Eigen::VectorXd>& w) {
  KktResiduals r;
  const Eigen::VectorXd Px = p.P.selfadjointView<Eigen::Upper>() * x;
  const Eigen::VectorXd Ax = p.A * x;
  const Eigen::VectorXd Aty = p.A.transpose() * y;
  Eigen::VectorXd grad = Px + p.q + Aty;
  if (w.size() == p.n) grad += w;
  r.dual = grad.size() ? grad.lpNorm<Eigen::Infinity>() : 0.0;
  r.objective = 0.5 * x.dot(Px) + p.q.dot(x) + p.c;
  auto row = [&](double value, double lo, double hi, double mult) {
    r.primal = std::max({r.primal, lo - value, value - hi});
    // y > 0 pairs with the upper bound, y < 0 with the lower.
    if (mult > 0.0) {
      if (hi == kInf) {
        r.sign = std::max(r.sign, mult);
      } else {
        r.complementarity = std::max(r.complementarity, mult * std::abs(hi - value));
      }
    } else if (mult < 0.0) {
      if (lo == -kInf) {
        r.sign = std::max(r.sign, -mult);
      } else {
        r.complementarity = std::max(r.complementarity, -mult * std::abs(value - lo));
      }
    }
  };
  for (int i = 0; i < p.m; ++i) row(Ax[i], p.l[i], p.u[i], y[i]);
  double box_scale = 0.0;
  if (p.hasBox()) {
    for (int j = 0; j < p.n; ++j) row(x[j], p.xl[j], p.xu[j], w.size() == p.n ? w[j] : 0.0);
    box_scale = x.lpNorm<Eigen::Infinity>();
  }
  auto inf = [](const Eigen::VectorXd& v) { return v.size() ? v.lpNorm<Eigen::Infinity>() : 0.0; };
  r.scale_primal = std::max(inf(Ax), box_scale);
  r.scale_dual = std::max({inf(Px), inf(p.q), inf(Aty)});
  return r;
}

}  // namespace locoman::qp
