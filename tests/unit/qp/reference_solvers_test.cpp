// The offline reference back-ends "ipopt" and "nlopt": closed forms, random QPs checked by KKT
// residuals recomputed from the data and against each other, and the failure statuses.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "locoman/qp/problem.hpp"
#include "locoman/qp/solver.hpp"
#include "qp/solvers.hpp"
#include "random_qp.hpp"

namespace locoman::qp {
namespace {

using testing::QpShape;

// Checks on KKT residuals recomputed from the data (kktResiduals), independent of the back-ends.
constexpr double kPrimalTol = 1e-6;
constexpr double kDualTol = 1e-6;
// NLopt's multipliers are least-squares estimates at SLSQP's point, whose stationarity is limited
// by its quasi-Newton (BFGS) model to about 1e-6 of the gradient's size (measured: <= 3.4e-6 x
// max(1, scale_dual) over 240 random QPs); checked relative to max(1, scale_dual).
constexpr double kNloptDualRelTol = 1e-5;
constexpr double kObjectiveRelTol = 1e-6;
// The random QPs are solved with eps_abs = 1e-7 so that the 1e-6 checks above have a 10x margin:
// an interior point stops with objective - optimum ~ sum of y_i s_i ~ (active rows) x eps_abs,
// which at eps_abs = 1e-6 reaches 1.4e-6 relative on some random QPs.
constexpr double kRandomQpEpsAbs = 1e-7;
// Closed forms (default settings, eps_abs = 1e-6): solutions of well-conditioned problems.
constexpr double kSolutionTol = 1e-5;

std::unique_ptr<Solver> make(const std::string& name) {
  return name == "ipopt" ? makeIpoptSolver() : makeNloptSolver();
}

/// setup() then solve(); setup must succeed.
std::unique_ptr<Solver> solved(const std::string& name, const Problem& p,
                               const Settings& settings = {}) {
  auto solver = make(name);
  EXPECT_EQ(solver->setup(p, settings), Status::kSolved) << name;
  (void)solver->solve(p);
  return solver;
}

SparseMatrix sparse(const Eigen::MatrixXd& dense) {
  SparseMatrix s = dense.sparseView(0.0, 0.0);
  s.makeCompressed();
  return s;
}

SparseMatrix upper(const Eigen::MatrixXd& dense) {
  return sparse(dense.triangularView<Eigen::Upper>().toDenseMatrix());
}

Eigen::MatrixXd randomMatrix(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::MatrixXd M(rows, cols);
  for (Eigen::Index k = 0; k < M.size(); ++k) M.data()[k] = N(rng);
  return M;
}

class ReferenceSolver : public ::testing::TestWithParam<std::string> {};

// min 1/2 x'Px + q'x s.t. A x = b: the KKT system [P A'; A 0] [x; y] = [-q; b] (P x + q + A'y = 0).
TEST_P(ReferenceSolver, EqualityConstrainedQpMatchesDenseKktSolve) {
  const int n = 7;
  const int m = 3;
  std::mt19937 rng(11);
  const Eigen::MatrixXd B = randomMatrix(n, n, rng);
  const Eigen::MatrixXd Pd = B.transpose() * B + Eigen::MatrixXd::Identity(n, n);
  const Eigen::MatrixXd Ad = randomMatrix(m, n, rng);
  const Eigen::VectorXd q = randomMatrix(n, 1, rng);
  const Eigen::VectorXd b = randomMatrix(m, 1, rng);
  Problem p;
  p.n = n;
  p.m = m;
  p.P = upper(Pd);
  p.q = q;
  p.c = 0.5;
  p.A = sparse(Ad);
  p.l = b;
  p.u = b;

  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + m, n + m);
  K.topLeftCorner(n, n) = Pd;
  K.topRightCorner(n, m) = Ad.transpose();
  K.bottomLeftCorner(m, n) = Ad;
  Eigen::VectorXd rhs(n + m);
  rhs << -q, b;
  const Eigen::VectorXd sol = K.partialPivLu().solve(rhs);
  const Eigen::VectorXd x_ref = sol.head(n);
  const Eigen::VectorXd y_ref = sol.tail(m);

  const auto s = solved(GetParam(), p);
  ASSERT_EQ(s->info().status, Status::kSolved) << toString(s->info().status);
  EXPECT_LT((s->x() - x_ref).lpNorm<Eigen::Infinity>(), kSolutionTol);
  EXPECT_LT((s->y() - y_ref).lpNorm<Eigen::Infinity>(), 10 * kSolutionTol);
  EXPECT_EQ(s->w().size(), 0);
  EXPECT_NEAR(s->info().objective, p.objective(x_ref), 1e-6 * (1.0 + std::abs(p.objective(x_ref))));
  EXPECT_GT(s->info().iterations, 0);
  EXPECT_GE(s->info().solve_time, 0.0);
}

// Diagonal P and a box only: x* = clamp(-q ./ d, xl, xu) and w = -(d .* x* + q). Includes a fixed
// variable and one-sided bounds.
TEST_P(ReferenceSolver, BoxOnlyDiagonalQpMatchesClampedMinimiser) {
  const int n = 6;
  Eigen::VectorXd d(n), q(n), xl(n), xu(n);
  d << 1.0, 2.0, 0.5, 4.0, 1.5, 3.0;
  q << -3.0, 1.0, 0.2, -8.0, 0.0, 6.0;
  xl << -1.0, -kInf, -1.0, 0.0, 0.5, -1.0;
  xu << 1.0, 0.0, 1.0, kInf, 0.5, kInf;  // variable 4 fixed at 0.5
  Problem p;
  p.n = n;
  p.m = 0;
  p.P = upper(d.asDiagonal().toDenseMatrix());
  p.q = q;
  p.A.resize(0, n);
  p.A.makeCompressed();
  p.l.resize(0);
  p.u.resize(0);
  p.xl = xl;
  p.xu = xu;
  const Eigen::VectorXd x_ref = (-q.cwiseQuotient(d)).cwiseMax(xl).cwiseMin(xu);
  const Eigen::VectorXd w_ref = -(d.cwiseProduct(x_ref) + q);
  // The reference has active bounds on both sides and inactive ones, so the test exercises both
  // signs.
  ASSERT_GT(w_ref.maxCoeff(), 0.5);
  ASSERT_LT(w_ref.minCoeff(), -0.5);

  const auto s = solved(GetParam(), p);
  ASSERT_EQ(s->info().status, Status::kSolved) << toString(s->info().status);
  EXPECT_LT((s->x() - x_ref).lpNorm<Eigen::Infinity>(), kSolutionTol);
  ASSERT_EQ(s->w().size(), n);
  EXPECT_LT((s->w() - w_ref).lpNorm<Eigen::Infinity>(), 10 * kSolutionTol);
}

// An LP in the plane: the optimum is the best feasible intersection of two constraint lines.
TEST_P(ReferenceSolver, LinearProgramMatchesVertexEnumeration) {
  Problem p;
  p.n = 2;
  p.m = 3;
  p.P.resize(2, 2);
  p.P.makeCompressed();
  p.q = Eigen::Vector2d(-1.0, -2.0);
  Eigen::MatrixXd Ad(3, 2);
  Ad << 1.0, 1.0,  //
      -1.0, 2.0,   //
      3.0, 1.0;
  p.A = sparse(Ad);
  p.l = Eigen::Vector3d(-kInf, -kInf, -2.0);
  p.u = Eigen::Vector3d(4.0, 3.0, 9.0);
  p.xl = Eigen::Vector2d(-1.0, -1.0);
  p.xu = Eigen::Vector2d(5.0, 5.0);

  // Every finite side as a line a'x = b: the rows, then the box.
  std::vector<std::pair<Eigen::Vector2d, double>> lines;
  for (int i = 0; i < p.m; ++i) {
    if (std::isfinite(p.l[i])) lines.emplace_back(Ad.row(i).transpose(), p.l[i]);
    if (std::isfinite(p.u[i])) lines.emplace_back(Ad.row(i).transpose(), p.u[i]);
  }
  for (int j = 0; j < 2; ++j) {
    lines.emplace_back(Eigen::Vector2d::Unit(j), p.xl[j]);
    lines.emplace_back(Eigen::Vector2d::Unit(j), p.xu[j]);
  }
  double best = kInf;
  double second = kInf;
  Eigen::Vector2d x_ref = Eigen::Vector2d::Zero();
  for (std::size_t a = 0; a < lines.size(); ++a) {
    for (std::size_t b = a + 1; b < lines.size(); ++b) {
      Eigen::Matrix2d M;
      M << lines[a].first.transpose(), lines[b].first.transpose();
      if (std::abs(M.determinant()) < 1e-12) continue;
      const Eigen::Vector2d v = M.inverse() * Eigen::Vector2d(lines[a].second, lines[b].second);
      const Eigen::Vector3d Av = Ad * v;
      const bool feasible =
          (Av.array() >= p.l.array() - 1e-12).all() && (Av.array() <= p.u.array() + 1e-12).all() &&
          (v.array() >= p.xl.array() - 1e-12).all() && (v.array() <= p.xu.array() + 1e-12).all();
      if (!feasible) continue;
      const double f = p.q.dot(v);
      if (f < best - 1e-9) {
        second = best;
        best = f;
        x_ref = v;
      } else if (f > best + 1e-9) {
        second = std::min(second, f);
      }
    }
  }
  ASSERT_TRUE(std::isfinite(best));
  ASSERT_GT(second - best, 1e-3);  // a unique optimal vertex

  const auto s = solved(GetParam(), p);
  ASSERT_EQ(s->info().status, Status::kSolved) << toString(s->info().status);
  EXPECT_LT((s->x() - x_ref).lpNorm<Eigen::Infinity>(), kSolutionTol);
  EXPECT_NEAR(s->info().objective, best, 1e-6 * (1.0 + std::abs(best)));
  const KktResiduals r = kktResiduals(p, s->x(), s->y(), s->w());
  EXPECT_LT(r.dual,
            GetParam() == "ipopt" ? kDualTol : kNloptDualRelTol * std::max(1.0, r.scale_dual));
  EXPECT_LT(r.sign, 1e-6);
}

// Infeasible rows: x0 + x1 <= -1 and x0 + x1 >= 1.
Problem infeasibleQp() {
  Problem p;
  p.n = 2;
  p.m = 2;
  p.P = upper(Eigen::Matrix2d::Identity());
  p.q = Eigen::Vector2d(1.0, -1.0);
  Eigen::MatrixXd Ad(2, 2);
  Ad << 1.0, 1.0, 1.0, 1.0;
  p.A = sparse(Ad);
  p.l = Eigen::Vector2d(-kInf, 1.0);
  p.u = Eigen::Vector2d(-1.0, kInf);
  return p;
}

TEST_P(ReferenceSolver, InfeasibleQpIsNotSolved) {
  const Problem p = infeasibleQp();
  const auto s = solved(GetParam(), p);
  if (GetParam() == "ipopt") {
    EXPECT_EQ(s->info().status, Status::kPrimalInfeasible) << toString(s->info().status);
  } else {
    EXPECT_NE(s->info().status, Status::kSolved);
    EXPECT_NE(s->info().status, Status::kSolvedInaccurate);
  }
}

TEST_P(ReferenceSolver, NanInQIsInvalidInputAtSetupAndAtSolve) {
  Problem p = testing::randomQp(QpShape::kGeneral, 6, 4, 3);
  p.q[2] = std::numeric_limits<double>::quiet_NaN();
  auto s = make(GetParam());
  EXPECT_EQ(s->setup(p, Settings{}), Status::kInvalidInput);
  EXPECT_EQ(s->info().status, Status::kInvalidInput);
  EXPECT_EQ(s->solve(p), Status::kInvalidInput);  // never set up

  // Valid at setup, NaN in the values given to solve().
  p.q[2] = 1.0;
  ASSERT_EQ(s->setup(p, Settings{}), Status::kSolved);
  p.q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(s->solve(p), Status::kInvalidInput);
  EXPECT_EQ(s->info().status, Status::kInvalidInput);
}

TEST_P(ReferenceSolver, InvalidSettingsAndChangedPatternAreInvalidInput) {
  Problem p = testing::randomQp(QpShape::kGeneral, 6, 4, 4);
  Settings bad;
  bad.max_iterations = 0;
  auto s = make(GetParam());
  EXPECT_EQ(s->setup(p, bad), Status::kInvalidInput);
  ASSERT_EQ(s->setup(p, Settings{}), Status::kSolved);
  const Problem other = testing::randomQp(QpShape::kGeneral, 7, 4, 4);
  EXPECT_EQ(s->solve(other), Status::kInvalidInput);
}

// solve() re-reads the values: after changing q and the bounds, the result equals a fresh setup +
// solve.
TEST_P(ReferenceSolver, SolveRereadsValues) {
  Problem p = testing::randomQp(QpShape::kGeneral, 10, 8, 21);
  auto s = make(GetParam());
  ASSERT_EQ(s->setup(p, Settings{}), Status::kSolved);
  ASSERT_EQ(s->solve(p), Status::kSolved);
  const Eigen::VectorXd x_first = s->x();
  p.q *= -2.0;
  p.xu.array() += 0.5;
  ASSERT_EQ(s->solve(p), Status::kSolved);
  EXPECT_GT((s->x() - x_first).lpNorm<Eigen::Infinity>(), 1e-3);  // the change mattered
  const auto fresh = solved(GetParam(), p);
  ASSERT_EQ(fresh->info().status, Status::kSolved);
  EXPECT_LT((s->x() - fresh->x()).lpNorm<Eigen::Infinity>(), 1e-9);
}

TEST_P(ReferenceSolver, IterationLimitIsReported) {
  const Problem p = testing::randomQp(QpShape::kGeneral, 30, 30, 5);
  Settings settings;
  settings.max_iterations = 1;
  const auto s = solved(GetParam(), p, settings);
  EXPECT_EQ(s->info().status, Status::kMaxIterations) << toString(s->info().status);
}

TEST_P(ReferenceSolver, TimeLimitIsReported) {
  const Problem p = testing::randomQp(QpShape::kGeneral, 40, 40, 6);
  Settings settings;
  settings.time_limit = 1e-9;  // s: exceeded by the first iteration
  const auto s = solved(GetParam(), p, settings);
  EXPECT_EQ(s->info().status, Status::kTimeLimit) << toString(s->info().status);
}

// An LP unbounded below along x0 (no row or bound limits it): no back-end may claim a solution.
TEST_P(ReferenceSolver, UnboundedLpIsNotSolved) {
  Problem p;
  p.n = 2;
  p.m = 1;
  p.P.resize(2, 2);
  p.P.makeCompressed();
  p.q = Eigen::Vector2d(-1.0, 1.0);
  Eigen::MatrixXd Ad(1, 2);
  Ad << 0.0, 1.0;
  p.A = sparse(Ad);
  p.l = Eigen::VectorXd::Constant(1, -1.0);
  p.u = Eigen::VectorXd::Constant(1, 1.0);
  const auto s = solved(GetParam(), p);
  const Status status = s->info().status;
  EXPECT_TRUE(status == Status::kDualInfeasible || status == Status::kNumericalError)
      << toString(status);
}

INSTANTIATE_TEST_SUITE_P(Backends, ReferenceSolver, ::testing::Values("ipopt", "nlopt"),
                         [](const auto& param_info) { return param_info.param; });

TEST(NloptSolver, RefusesMoreThan2000Variables) {
  Problem p;
  p.n = 2001;
  p.m = 0;
  p.P.resize(p.n, p.n);
  p.P.makeCompressed();
  p.q = Eigen::VectorXd::Zero(p.n);
  p.A.resize(0, p.n);
  p.A.makeCompressed();
  auto s = makeNloptSolver();
  EXPECT_EQ(s->setup(p, Settings{}), Status::kInvalidInput);
  EXPECT_EQ(s->name(), "nlopt");
  EXPECT_EQ(makeIpoptSolver()->name(), "ipopt");
}

// ---- Random QPs: both back-ends, KKT residuals from the data, objectives against each other ----

struct RandomCase {
  QpShape shape;
  int n;
  unsigned seed;
};

std::string shapeName(QpShape shape) {
  switch (shape) {
    case QpShape::kGeneral:
      return "General";
    case QpShape::kEqualityOnly:
      return "EqualityOnly";
    case QpShape::kBoxOnly:
      return "BoxOnly";
    case QpShape::kDegenerate:
      return "Degenerate";
    case QpShape::kRankDeficientP:
      return "RankDeficientP";
    case QpShape::kLinear:
      return "Linear";
  }
  return "Unknown";
}

class RandomQp : public ::testing::TestWithParam<RandomCase> {};

TEST_P(RandomQp, BothBackendsSolveAndAgree) {
  const RandomCase c = GetParam();
  // Equality rows must not outnumber the variables; the general shape gets as many rows as
  // variables.
  const int m = c.shape == QpShape::kGeneral ? c.n : std::max(4, c.n / 2);
  const Problem p = testing::randomQp(c.shape, c.n, m, c.seed);
  ASSERT_EQ(p.check(), "");

  Settings settings;
  settings.eps_abs = kRandomQpEpsAbs;
  const auto ipopt = solved("ipopt", p, settings);
  ASSERT_EQ(ipopt->info().status, Status::kSolved) << toString(ipopt->info().status);
  const KktResiduals ri = kktResiduals(p, ipopt->x(), ipopt->y(), ipopt->w());
  EXPECT_LT(ri.primal, kPrimalTol);
  EXPECT_LT(ri.dual, kDualTol);
  EXPECT_LT(ri.complementarity, kDualTol);
  EXPECT_LT(ri.sign, kDualTol);
  EXPECT_NEAR(ipopt->info().objective, ri.objective, 1e-12 * (1.0 + std::abs(ri.objective)));
  EXPECT_NEAR(ipopt->info().dual_residual, ri.dual, 1e-12);

  const auto nlopt = solved("nlopt", p, settings);
  ASSERT_EQ(nlopt->info().status, Status::kSolved) << toString(nlopt->info().status);
  const KktResiduals rn = kktResiduals(p, nlopt->x(), nlopt->y(), nlopt->w());
  EXPECT_LT(rn.primal, kPrimalTol);
  EXPECT_LT(rn.dual, kNloptDualRelTol * std::max(1.0, rn.scale_dual));
  EXPECT_LT(rn.sign, kDualTol);
  EXPECT_NEAR(nlopt->info().dual_residual, rn.dual, 1e-12);

  EXPECT_NEAR(ri.objective, rn.objective, kObjectiveRelTol * std::max(1.0, std::abs(ri.objective)));
}

std::vector<RandomCase> randomCases() {
  std::vector<RandomCase> cases;
  unsigned seed = 100;
  for (const QpShape shape : {QpShape::kGeneral, QpShape::kEqualityOnly, QpShape::kBoxOnly,
                              QpShape::kDegenerate, QpShape::kRankDeficientP, QpShape::kLinear}) {
    for (const int n : {5, 12, 25, 40}) cases.push_back({shape, n, seed++});
  }
  return cases;
}

INSTANTIATE_TEST_SUITE_P(Shapes, RandomQp, ::testing::ValuesIn(randomCases()),
                         [](const auto& param_info) {
                           return shapeName(param_info.param.shape) + "_n" +
                                  std::to_string(param_info.param.n);
                         });

}  // namespace
}  // namespace locoman::qp
