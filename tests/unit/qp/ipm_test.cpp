// The interior-point back-end: KKT conditions recomputed from the data on random QPs of several shapes, closed
// forms, infeasible and unbounded problems, bad input, and no allocation after setup.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "alloc_counter.hpp"
#include "qp/solvers.hpp"
#include "random_qp.hpp"

namespace locoman::qp {
namespace {

using testing::QpShape;
using testing::randomQp;

// The solver's own tolerance is 1e-8 here; KKT residuals recomputed independently must be within 1e-6.
constexpr double kKktTol = 1e-6;

Settings tight() {
  Settings s;
  s.eps_abs = 1e-9;
  s.eps_rel = 1e-9;
  s.eps_gap_abs = 1e-9;
  s.eps_gap_rel = 1e-9;
  return s;
}

void expectKkt(const Problem& p, const Solver& solver, const std::string& label) {
  ASSERT_EQ(solver.info().status, Status::kSolved) << label << ": " << toString(solver.info().status);
  const KktResiduals r = kktResiduals(p, solver.x(), solver.y(), solver.w());
  EXPECT_LT(r.primal, kKktTol) << label;
  EXPECT_LT(r.dual, kKktTol * (1.0 + r.scale_dual)) << label;
  EXPECT_LT(r.complementarity, kKktTol * (1.0 + std::abs(r.objective))) << label;
  EXPECT_LT(r.sign, kKktTol) << label;
  EXPECT_NEAR(solver.info().objective, r.objective, 1e-9 * (1.0 + std::abs(r.objective))) << label;
}

struct ShapeCase {
  QpShape shape;
  const char* name;
};

class IpmRandom : public ::testing::TestWithParam<ShapeCase> {};

TEST_P(IpmRandom, KktConditionsHold) {
  const ShapeCase c = GetParam();
  for (unsigned seed = 1; seed <= 8; ++seed) {
    for (const auto& [n, m] : {std::pair{10, 6}, std::pair{30, 20}, std::pair{60, 45}}) {
      const Problem p = randomQp(c.shape, n, m, seed);
      auto solver = makeIpmSolver();
      ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
      (void)solver->solve(p);
      expectKkt(p, *solver, std::string(c.name) + " seed " + std::to_string(seed) + " n " + std::to_string(n));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, IpmRandom,
                         ::testing::Values(ShapeCase{QpShape::kGeneral, "general"},
                                           ShapeCase{QpShape::kEqualityOnly, "equality"},
                                           ShapeCase{QpShape::kBoxOnly, "box"},
                                           ShapeCase{QpShape::kDegenerate, "degenerate"},
                                           ShapeCase{QpShape::kRankDeficientP, "rank_deficient"},
                                           ShapeCase{QpShape::kLinear, "linear"}),
                         [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(Ipm, EqualityQpMatchesTheKktSolve) {
  const Problem p = randomQp(QpShape::kEqualityOnly, 12, 5, 42);
  const Eigen::MatrixXd P = Eigen::MatrixXd(p.P).selfadjointView<Eigen::Upper>();
  const Eigen::MatrixXd A(p.A);
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(17, 17);
  K.topLeftCorner(12, 12) = P;
  K.topRightCorner(12, 5) = A.transpose();
  K.bottomLeftCorner(5, 12) = A;
  Eigen::VectorXd rhs(17);
  rhs << -p.q, p.l;
  const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  EXPECT_LT((solver->x() - sol.head(12)).lpNorm<Eigen::Infinity>(), 1e-7);
  EXPECT_LT((solver->y() - sol.tail(5)).lpNorm<Eigen::Infinity>(), 1e-6);
}

TEST(Ipm, DiagonalBoxQpIsTheClampedMinimiser) {
  Problem p;
  p.n = 4;
  p.m = 0;
  Eigen::Vector4d d(1.0, 2.0, 0.5, 4.0), q(-3.0, 1.0, 0.2, -10.0);
  p.P = Eigen::MatrixXd(d.asDiagonal()).sparseView();
  p.q = q;
  p.A.resize(0, 4);
  p.l.resize(0);
  p.u.resize(0);
  p.xl = Eigen::Vector4d(-1.0, -1.0, -1.0, -1.0);
  p.xu = Eigen::Vector4d(1.0, 1.0, 1.0, 1.0);
  p.P.makeCompressed();
  p.A.makeCompressed();
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  const Eigen::Vector4d expected = (-q.array() / d.array()).max(-1.0).min(1.0);
  EXPECT_LT((solver->x() - expected).lpNorm<Eigen::Infinity>(), 1e-7);
}

TEST(Ipm, InfeasibleProblemIsReported) {
  // x0 + x1 >= 2 and x0 + x1 <= 1.
  Problem p;
  p.n = 2;
  p.m = 2;
  p.P = Eigen::MatrixXd(Eigen::Matrix2d::Identity()).sparseView();
  p.q = Eigen::Vector2d(1.0, -1.0);
  Eigen::MatrixXd A(2, 2);
  A << 1.0, 1.0, 1.0, 1.0;
  p.A = A.sparseView();
  p.l = Eigen::Vector2d(2.0, -kInf);
  p.u = Eigen::Vector2d(kInf, 1.0);
  p.P.makeCompressed();
  p.A.makeCompressed();
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, Settings{}), Status::kSolved);
  EXPECT_EQ(solver->solve(p), Status::kPrimalInfeasible);
}

TEST(Ipm, UnboundedProblemIsReported) {
  // min -x0 + x1^2 subject to x0 >= 0: unbounded along +x0.
  Problem p;
  p.n = 2;
  p.m = 1;
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(2, 2);
  P(1, 1) = 1.0;
  p.P = P.sparseView();
  p.q = Eigen::Vector2d(-1.0, 0.0);
  Eigen::MatrixXd A(1, 2);
  A << 1.0, 0.0;
  p.A = A.sparseView();
  p.l = Eigen::VectorXd::Constant(1, 0.0);
  p.u = Eigen::VectorXd::Constant(1, kInf);
  p.P.makeCompressed();
  p.A.makeCompressed();
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, Settings{}), Status::kSolved);
  EXPECT_EQ(solver->solve(p), Status::kDualInfeasible);
}

TEST(Ipm, BadInputIsInvalidNeverACrash) {
  Problem p = randomQp(QpShape::kGeneral, 8, 4, 3);
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, Settings{}), Status::kSolved);
  Problem nan = p;
  nan.q[2] = std::nan("");
  EXPECT_EQ(solver->solve(nan), Status::kInvalidInput);
  Problem crossed = p;
  crossed.l[0] = 1.0;
  crossed.u[0] = 0.0;
  EXPECT_EQ(solver->solve(crossed), Status::kInvalidInput);
  Problem wrong = randomQp(QpShape::kGeneral, 9, 4, 3);
  EXPECT_EQ(solver->solve(wrong), Status::kInvalidInput);
  EXPECT_EQ(solver->solve(p), Status::kSolved);  // and it still works
  Settings bad;
  bad.max_iterations = 0;
  EXPECT_EQ(makeIpmSolver()->setup(p, bad), Status::kInvalidInput);
}

TEST(Ipm, SolveAllocatesNothingAfterSetup) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  Problem p = randomQp(QpShape::kGeneral, 40, 30, 5);
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, Settings{}), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  std::size_t allocations = 0;
  int solved = 0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 20; ++k) {
      p.q[k % p.n] += 0.01;
      solved += solver->solve(p) == Status::kSolved ? 1 : 0;
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(solved, 20);
}

// LP-derived problems without a strictly feasible interior (the failure mode of QSC205, QRECIPE,
// ...): every equality a'x = b is given as the two rows a'x <= b and a'x >= b, variant >= 1 adds
// the parallel row 2 a'x <= 2 b, x >= 0 with a third of the components of the feasible point x0 at
// zero, and the cost q = w - A'y0 with w >= 0 is dual feasible, so the optimum is finite. Variant 2
// adds a small quadratic part on every fifth variable, variant 3 on every second one. The
// multipliers of each pair are unbounded along (1, 1): exact Newton directions stall, the
// regularised mode solves. Variants 0 to 2 (at least 75% of the columns without a P entry) start in
// the regularised mode; variant 3 starts in the exact mode and often switches to the regularised
// one.
Problem implicitEqualityQp(int n, unsigned seed, int variant) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const int me = n / 3;
  const int m = 2 * me + (variant > 0 ? me : 0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, n);
  Eigen::VectorXd x0(n);
  for (int j = 0; j < n; ++j) x0[j] = j % 3 == 0 ? 0.0 : 1.0 + U(rng);
  Problem p;
  p.n = n;
  p.m = m;
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < me; ++i) {
    for (int j = 0; j < n; ++j) {
      if (U(rng) > 0.3) A(i, j) = U(rng);
    }
    A.row(me + i) = A.row(i);
    const double b = A.row(i).dot(x0);
    p.l[i] = -kInf;
    p.u[i] = b;
    p.l[me + i] = b;
    p.u[me + i] = kInf;
    if (variant > 0) {
      A.row(2 * me + i) = 2.0 * A.row(i);
      p.l[2 * me + i] = -kInf;
      p.u[2 * me + i] = 2.0 * b;
    }
  }
  p.A = A.sparseView();
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(n, n);
  if (variant >= 2) {
    for (int j = 0; j < n; j += variant == 2 ? 5 : 2) P(j, j) = 1e-3;
  }
  p.P = P.sparseView();
  Eigen::VectorXd y0(me);
  for (int i = 0; i < me; ++i) y0[i] = U(rng);
  p.q.resize(n);
  for (int j = 0; j < n; ++j) p.q[j] = (j % 2 == 0 ? 0.0 : 1.0 + U(rng)) - A.topRows(me).col(j).dot(y0);
  p.xl = Eigen::VectorXd::Zero(n);
  p.xu = Eigen::VectorXd::Constant(n, kInf);
  p.P.makeCompressed();
  p.A.makeCompressed();
  return p;
}

TEST(Ipm, ImplicitEqualitiesWithoutInteriorAreSolved) {
  for (int variant = 0; variant < 4; ++variant) {
    for (unsigned seed = 1; seed <= 8; ++seed) {
      for (int n : {8, 20, 40}) {
        const Problem p = implicitEqualityQp(n, seed, variant);
        ASSERT_TRUE(p.check().empty());
        auto solver = makeIpmSolver();
        ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
        (void)solver->solve(p);
        expectKkt(p, *solver,
                  "variant " + std::to_string(variant) + " seed " + std::to_string(seed) + " n " + std::to_string(n));
      }
    }
  }
}

TEST(Ipm, RegularisedModeAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  // LP-derived: solved in the regularised mode from the start.
  Problem p = implicitEqualityQp(40, 2, 1);
  {
    Settings verbose;
    verbose.verbose = true;
    auto probe = makeIpmSolver();
    ASSERT_EQ(probe->setup(p, verbose), Status::kSolved);
    ::testing::internal::CaptureStdout();
    const Status status = probe->solve(p);
    const std::string log = ::testing::internal::GetCapturedStdout();
    ASSERT_EQ(status, Status::kSolved);
    EXPECT_EQ(log.rfind("ipm: regularised mode\n", 0), 0u);  // the first line
    EXPECT_EQ(log.find("ipm: exact mode"), std::string::npos);
  }
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, Settings{}), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  std::size_t allocations = 0;
  int solved = 0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 10; ++k) {
      p.q[(2 * k) % p.n] += 0.01;  // raises w_j: the cost stays dual feasible
      solved += solver->solve(p) == Status::kSolved ? 1 : 0;
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(solved, 10);
}

// The switch: at these settings this problem stalls in the exact mode and is finished by the
// regularised mode, which goes on from the stalled iterate (checked on the verbose output of a
// second solver).
TEST(Ipm, SwitchToTheRegularisedModeAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  // (Seed 3 stalled until the exact mode refined against the unregularised matrix near the end; it now converges
  // in the exact mode, seed 2 still stalls.)
  Problem p = implicitEqualityQp(40, 2, 3);
  {
    Settings verbose = tight();
    verbose.verbose = true;
    auto probe = makeIpmSolver();
    ASSERT_EQ(probe->setup(p, verbose), Status::kSolved);
    ::testing::internal::CaptureStdout();
    const Status status = probe->solve(p);
    const std::string log = ::testing::internal::GetCapturedStdout();
    ASSERT_EQ(status, Status::kSolved);
    EXPECT_NE(log.find("ipm: exact mode\n"), std::string::npos);
    EXPECT_NE(log.find("ipm: exact mode stalled"), std::string::npos);
    EXPECT_NE(log.find("ipm: regularised mode from the stalled iterate"), std::string::npos);
  }
  auto solver = makeIpmSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  std::size_t allocations = 0;
  int solved = 0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 10; ++k) {
      p.q[(2 * k) % p.n] += 0.01;  // raises w_j: the cost stays dual feasible
      solved += solver->solve(p) == Status::kSolved ? 1 : 0;
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(solved, 10);
  expectKkt(p, *solver, "after the switches");
}

}  // namespace
}  // namespace locoman::qp
