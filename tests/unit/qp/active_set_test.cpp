// The dense dual active-set back-end: KKT conditions recomputed from the data on random QPs of
// several shapes, closed forms, infeasible / unbounded / bad input, warm starts against cold
// solves, no allocation after setup, and two controller-shaped QPs (whole-body, IS-MPC) with their
// median warm solve times (printed, not asserted).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "qp/solvers.hpp"
#include "random_qp.hpp"

namespace locoman::qp {
namespace {

using testing::QpShape;
using testing::randomQp;

// KKT residuals recomputed independently by kktResiduals() must be within this (the solver's
// eps_abs is 1e-9).
constexpr double kKktTol = 1e-6;

Settings tight() {
  Settings s;
  s.eps_abs = 1e-9;
  s.max_iterations = 1000;
  return s;
}

void expectKkt(const Problem& p, const Solver& solver, const std::string& label) {
  ASSERT_EQ(solver.info().status, Status::kSolved)
      << label << ": " << toString(solver.info().status);
  const KktResiduals r = kktResiduals(p, solver.x(), solver.y(), solver.w());
  EXPECT_LT(r.primal, kKktTol) << label;
  EXPECT_LT(r.dual, kKktTol * (1.0 + r.scale_dual)) << label;
  EXPECT_LT(r.complementarity, kKktTol * (1.0 + std::abs(r.objective))) << label;
  EXPECT_LT(r.sign, kKktTol) << label;
  EXPECT_NEAR(solver.info().objective, r.objective, 1e-9 * (1.0 + std::abs(r.objective))) << label;
  EXPECT_NEAR(solver.info().primal_residual, r.primal, 1e-9) << label;
  EXPECT_NEAR(solver.info().dual_residual, r.dual, 1e-9 * (1.0 + r.scale_dual)) << label;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct ShapeCase {
  QpShape shape;
  const char* name;
};

class ActiveSetRandom : public ::testing::TestWithParam<ShapeCase> {};

TEST_P(ActiveSetRandom, KktConditionsHold) {
  const ShapeCase c = GetParam();
  for (unsigned seed = 1; seed <= 6; ++seed) {
    for (const auto& [n, m] :
         {std::pair{10, 5}, std::pair{25, 15}, std::pair{40, 30}, std::pair{60, 40}}) {
      const Problem p = randomQp(c.shape, n, m, seed);
      auto solver = makeActiveSetSolver();
      ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
      (void)solver->solve(p);
      expectKkt(p, *solver,
                std::string(c.name) + " seed " + std::to_string(seed) + " n " + std::to_string(n));
      EXPECT_GT(solver->info().solve_time, 0.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, ActiveSetRandom,
                         ::testing::Values(ShapeCase{QpShape::kGeneral, "general"},
                                           ShapeCase{QpShape::kEqualityOnly, "equality"},
                                           ShapeCase{QpShape::kBoxOnly, "box"},
                                           ShapeCase{QpShape::kDegenerate, "degenerate"},
                                           ShapeCase{QpShape::kRankDeficientP, "rank_deficient"},
                                           ShapeCase{QpShape::kLinear, "linear"}),
                         [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(ActiveSet, NameIsActiveSet) { EXPECT_EQ(makeActiveSetSolver()->name(), "active_set"); }

TEST(ActiveSet, EqualityQpMatchesTheKktSolve) {
  const int n = 12;
  const int m = 5;
  const Problem p = randomQp(QpShape::kEqualityOnly, n, m, 42);
  const Eigen::MatrixXd P = Eigen::MatrixXd(p.P).selfadjointView<Eigen::Upper>();
  const Eigen::MatrixXd A(p.A);
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(n + m, n + m);
  K.topLeftCorner(n, n) = P;
  K.topRightCorner(n, m) = A.transpose();
  K.bottomLeftCorner(m, n) = A;
  Eigen::VectorXd rhs(n + m);
  rhs << -p.q, p.l;
  const Eigen::VectorXd sol = K.fullPivLu().solve(rhs);
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  EXPECT_LT((solver->x() - sol.head(n)).lpNorm<Eigen::Infinity>(), 1e-9);
  EXPECT_LT((solver->y() - sol.tail(m)).lpNorm<Eigen::Infinity>(), 1e-8);
  EXPECT_EQ(solver->w().size(), 0);
  // Every row is an equality: added before the iterations, never dropped.
  EXPECT_EQ(solver->info().iterations, 0);
}

TEST(ActiveSet, BoxQpWithDiagonalPClampsTheUnconstrainedMinimiser) {
  const int n = 30;
  std::mt19937 rng(7);
  std::normal_distribution<double> N(0.0, 1.0);
  Problem p;
  p.n = n;
  p.m = 0;
  Eigen::VectorXd diag(n);
  for (int i = 0; i < n; ++i) diag[i] = 0.5 + std::abs(N(rng));
  p.P = Eigen::MatrixXd(diag.asDiagonal()).sparseView();
  p.P.makeCompressed();
  p.q.resize(n);
  for (int i = 0; i < n; ++i) p.q[i] = 2.0 * N(rng);
  p.A.resize(0, n);
  p.A.makeCompressed();
  p.l.resize(0);
  p.u.resize(0);
  p.xl = Eigen::VectorXd::Constant(n, -0.5);
  p.xu = Eigen::VectorXd::Constant(n, 0.8);
  p.xl[3] = -kInf;  // one-sided boxes
  p.xu[4] = kInf;
  const Eigen::VectorXd unconstrained = -p.q.cwiseQuotient(diag);
  const Eigen::VectorXd expected = unconstrained.cwiseMax(p.xl).cwiseMin(p.xu);
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  EXPECT_LT((solver->x() - expected).lpNorm<Eigen::Infinity>(), 1e-12);
  // w = -(P x + q): the multiplier of each clamped variable.
  const Eigen::VectorXd w_expected = -(diag.cwiseProduct(expected) + p.q);
  EXPECT_LT((solver->w() - w_expected).lpNorm<Eigen::Infinity>(), 1e-12);
  int clamped = 0;
  for (int i = 0; i < n; ++i) clamped += expected[i] != unconstrained[i] ? 1 : 0;
  EXPECT_GT(clamped, 5);
  EXPECT_EQ(solver->info().iterations, clamped);  // one add per clamped variable, no drop
}

// min 1/2 ||x||^2 s.t. rows given densely.
Problem smallQp(const Eigen::MatrixXd& A, const Eigen::VectorXd& l, const Eigen::VectorXd& u) {
  Problem p;
  p.n = static_cast<int>(A.cols());
  p.m = static_cast<int>(A.rows());
  p.P = Eigen::MatrixXd::Identity(p.n, p.n).sparseView();
  p.P.makeCompressed();
  p.q = Eigen::VectorXd::Zero(p.n);
  p.A = A.sparseView();
  p.A.makeCompressed();
  p.l = l;
  p.u = u;
  return p;
}

TEST(ActiveSet, ContradictoryRowsArePrimalInfeasible) {
  Eigen::MatrixXd A(2, 3);
  A << 1.0, 1.0, 0.0, 2.0, 2.0, 0.0;
  const Problem p =
      smallQp(A, Eigen::Vector2d(1.0, -kInf), Eigen::Vector2d(kInf, 1.0));  // x0 + x1 >= 1, <= 0.5
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  EXPECT_EQ(solver->solve(p), Status::kPrimalInfeasible);
  EXPECT_EQ(solver->info().status, Status::kPrimalInfeasible);
  // Infeasible against the box too, and a feasible solve afterwards recovers.
  Problem boxed =
      smallQp(A.topRows(1), Eigen::VectorXd::Constant(1, 3.0), Eigen::VectorXd::Constant(1, kInf));
  boxed.xl = Eigen::VectorXd::Constant(3, -1.0);
  boxed.xu = Eigen::VectorXd::Constant(3, 1.0);
  ASSERT_EQ(solver->setup(boxed, tight()), Status::kSolved);
  EXPECT_EQ(solver->solve(boxed), Status::kPrimalInfeasible);
  boxed.l[0] = 1.5;
  ASSERT_EQ(solver->solve(boxed), Status::kSolved);
  EXPECT_NEAR(solver->x()[0], 0.75, 1e-12);
  EXPECT_NEAR(solver->x()[1], 0.75, 1e-12);
}

TEST(ActiveSet, UnboundedSemidefiniteQpIsDualInfeasible) {
  // P = diag(1, 0), q = (0, -1), x0 + x1 >= 0: x1 -> +inf decreases the objective without bound.
  Problem p = smallQp(Eigen::RowVector2d(1.0, 1.0), Eigen::VectorXd::Zero(1),
                      Eigen::VectorXd::Constant(1, kInf));
  p.P = Eigen::Vector2d(1.0, 0.0).asDiagonal().toDenseMatrix().sparseView(0.0, 0.0);
  p.P.makeCompressed();
  p.q = Eigen::Vector2d(0.0, -1.0);
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  EXPECT_EQ(solver->solve(p), Status::kDualInfeasible);
  // Bounded above as well (0 <= x0 + x1 <= 2) it is solved: x1 = 2 - x0, and min 1/2 x0^2 + x0
  // gives x = (-1, 3).
  p.u[0] = 2.0;
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  expectKkt(p, *solver, "bounded semidefinite");
  EXPECT_NEAR(solver->x()[0], -1.0, 1e-6);
  EXPECT_NEAR(solver->x()[1], 3.0, 1e-6);
}

TEST(ActiveSet, BadInputIsReportedAsInvalidInput) {
  Problem p = randomQp(QpShape::kGeneral, 10, 6, 3);
  auto solver = makeActiveSetSolver();
  Settings bad_settings;
  bad_settings.max_iterations = 0;
  EXPECT_EQ(solver->setup(p, bad_settings), Status::kInvalidInput);
  EXPECT_EQ(solver->solve(p), Status::kInvalidInput);  // not set up
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  const Eigen::VectorXd x_good = solver->x();

  p.q[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver->solve(p), Status::kInvalidInput);
  EXPECT_EQ(solver->info().status, Status::kInvalidInput);
  EXPECT_EQ(solver->x(), x_good);  // the last valid solution is kept
  p.q[2] = 0.5;

  const double l0 = p.l[0];
  p.l[0] = p.u[0] + 1.0;
  EXPECT_EQ(solver->solve(p), Status::kInvalidInput);
  p.l[0] = l0;
  p.A.valuePtr()[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver->solve(p), Status::kInvalidInput);
  p.A.valuePtr()[0] = 1.0;
  EXPECT_EQ(solver->solve(p), Status::kSolved);

  Problem other = randomQp(QpShape::kGeneral, 10, 7, 3);  // another pattern
  EXPECT_EQ(solver->solve(other), Status::kInvalidInput);

  Problem crossed = randomQp(QpShape::kGeneral, 10, 6, 4);
  crossed.l[1] = crossed.u[1] + 1.0;
  EXPECT_EQ(solver->setup(crossed, tight()), Status::kInvalidInput);
  Problem nan_q = randomQp(QpShape::kGeneral, 10, 6, 4);
  nan_q.q[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(solver->setup(nan_q, tight()), Status::kInvalidInput);
}

TEST(ActiveSet, IterationLimitIsReported) {
  const Problem p = randomQp(QpShape::kGeneral, 40, 30, 5);
  Settings s = tight();
  auto reference = makeActiveSetSolver();
  ASSERT_EQ(reference->setup(p, s), Status::kSolved);
  ASSERT_EQ(reference->solve(p), Status::kSolved);
  ASSERT_GT(reference->info().iterations, 3);
  s.max_iterations = 3;
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, s), Status::kSolved);
  EXPECT_EQ(solver->solve(p), Status::kMaxIterations);
  EXPECT_EQ(solver->info().iterations, 3);
}

// Solves `p` with a fresh cold instance.
Eigen::VectorXd coldSolve(const Problem& p, int* iterations) {
  Settings s = tight();
  s.warm_start = false;
  auto cold = makeActiveSetSolver();
  EXPECT_EQ(cold->setup(p, s), Status::kSolved);
  EXPECT_EQ(cold->solve(p), Status::kSolved);
  *iterations = cold->info().iterations;
  return cold->x();
}

TEST(ActiveSet, WarmStartMatchesColdSolvesWithFewerIterations) {
  std::mt19937 rng(11);
  std::normal_distribution<double> N(0.0, 1.0);
  for (unsigned seed = 1; seed <= 5; ++seed) {
    Problem p = randomQp(QpShape::kGeneral, 40, 30, seed);
    auto warm = makeActiveSetSolver();
    ASSERT_EQ(warm->setup(p, tight()), Status::kSolved);
    ASSERT_EQ(warm->solve(p), Status::kSolved);
    const std::string label = "seed " + std::to_string(seed);
    // (1) q perturbed by 1e-3: P and A unchanged, the factorisation of the working set is re-used.
    for (int i = 0; i < p.n; ++i) p.q[i] += 1e-3 * N(rng);
    ASSERT_EQ(warm->solve(p), Status::kSolved);
    int cold_iterations = 0;
    Eigen::VectorXd x_cold = coldSolve(p, &cold_iterations);
    expectKkt(p, *warm, label + " q");
    EXPECT_LT((warm->x() - x_cold).lpNorm<Eigen::Infinity>(), 1e-8) << label;
    EXPECT_LT(warm->info().iterations, cold_iterations) << label;
    // (2) P and A perturbed too: the previous working set is re-added to a new factorisation.
    for (int t = 0; t < p.P.nonZeros(); ++t) p.P.valuePtr()[t] *= 1.0 + 1e-3 * N(rng) * 0.1;
    for (int t = 0; t < p.A.nonZeros(); ++t) p.A.valuePtr()[t] += 1e-3 * N(rng);
    for (int i = 0; i < p.m; ++i) {
      const double shift = 1e-3 * N(rng);
      p.l[i] += shift;
      p.u[i] += shift;
    }
    ASSERT_EQ(warm->solve(p), Status::kSolved);
    x_cold = coldSolve(p, &cold_iterations);
    expectKkt(p, *warm, label + " P, A, bounds");
    EXPECT_LT((warm->x() - x_cold).lpNorm<Eigen::Infinity>(), 1e-8) << label;
    EXPECT_LT(warm->info().iterations, cold_iterations) << label;
  }
}

TEST(ActiveSet, WarmStartFollowsChangesOfTheRowTypes) {
  // Between warm solves, inequality rows become equalities and back, bounds become infinite, and
  // the active side of two-sided rows flips; with P, A fixed (re-used factorisation) and with A
  // changed (re-added working set).
  Problem p = randomQp(QpShape::kGeneral, 30, 24, 9);
  auto warm = makeActiveSetSolver();
  ASSERT_EQ(warm->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(warm->solve(p), Status::kSolved);
  const Problem base = p;
  int changes = 0;
  for (int round = 0; round < 6; ++round) {
    p = base;
    for (int i = round % 3; i < p.m; i += 3) {
      ++changes;
      if (std::abs(warm->y()[i]) > 0.0 && std::isfinite(p.l[i]) && std::isfinite(p.u[i]) &&
          p.l[i] < p.u[i]) {
        p.l[i] = p.u[i] = 0.5 * (p.l[i] + p.u[i]);  // an active two-sided row becomes an equality
      } else if (p.l[i] == p.u[i]) {
        p.l[i] -= 0.3;  // an equality becomes a two-sided row
        p.u[i] += 0.3;
      } else if (warm->y()[i] > 0.0) {
        p.u[i] = kInf;  // the active upper side disappears
      } else if (warm->y()[i] < 0.0) {
        p.l[i] = -kInf;
      } else {
        --changes;
      }
    }
    if (round >= 3) {
      for (int t = 0; t < p.A.nonZeros(); t += 5) p.A.valuePtr()[t] *= 1.01;
    }
    const std::string label = "round " + std::to_string(round);
    ASSERT_EQ(warm->solve(p), Status::kSolved) << label;
    expectKkt(p, *warm, label);
    int cold_iterations = 0;
    const Eigen::VectorXd x_cold = coldSolve(p, &cold_iterations);
    EXPECT_LT((warm->x() - x_cold).lpNorm<Eigen::Infinity>(), 1e-8) << label;
  }
  EXPECT_GT(changes, 12);
}

TEST(ActiveSet, TimeLimitIsReported) {
  const Problem p = randomQp(QpShape::kGeneral, 40, 30, 6);
  Settings s = tight();
  s.time_limit = 1e-12;
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, s), Status::kSolved);
  EXPECT_EQ(solver->solve(p), Status::kTimeLimit);
}

TEST(ActiveSet, WarmStartOfTheProximalSchemeMatchesColdSolves) {
  std::mt19937 rng(12);
  std::normal_distribution<double> N(0.0, 1.0);
  Problem p = randomQp(QpShape::kRankDeficientP, 30, 20, 3);
  auto warm = makeActiveSetSolver();
  ASSERT_EQ(warm->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(warm->solve(p), Status::kSolved);
  for (int i = 0; i < p.n; ++i) p.q[i] += 1e-3 * N(rng);
  ASSERT_EQ(warm->solve(p), Status::kSolved);
  expectKkt(p, *warm, "proximal warm");
  int cold_iterations = 0;
  (void)coldSolve(p, &cold_iterations);
  EXPECT_LT(warm->info().iterations, cold_iterations);
}

TEST(ActiveSet, SolvesAllocateNothingAfterSetup) {
  if (!testing::allocationCountingAvailable())
    GTEST_SKIP() << "malloc counting unavailable under ASan";
  std::mt19937 rng(13);
  std::normal_distribution<double> N(0.0, 1.0);
  for (const QpShape shape : {QpShape::kGeneral, QpShape::kDegenerate, QpShape::kRankDeficientP}) {
    Problem p = randomQp(shape, 40, 30, 21);
    const Problem original = p;
    auto solver = makeActiveSetSolver();
    ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
    ASSERT_EQ(solver->solve(p), Status::kSolved);
    // Perturbations drawn before counting; the loop only writes values.
    std::vector<double> noise(static_cast<std::size_t>(100 * (p.n + p.m + 1)));
    for (double& v : noise) v = N(rng);
    std::size_t allocations = 0;
    int solved = 0;
    {
      testing::ScopedAllocationCount count;
      std::size_t s = 0;
      for (int tick = 0; tick < 100; ++tick) {
        for (int i = 0; i < p.n; ++i) p.q[i] = original.q[i] + 1e-2 * noise[s++];
        for (int i = 0; i < p.m; ++i) {
          const double shift = 1e-2 * noise[s++];
          p.l[i] = original.l[i] + shift;
          p.u[i] = original.u[i] + shift;
        }
        // Every tenth tick P is rescaled too (still semidefinite): a new factorisation, re-added
        // working set.
        if (tick % 10 == 5) {
          const double scale = 1.0 + 1e-3 * noise[s++];
          for (int t = 0; t < p.P.nonZeros(); ++t)
            p.P.valuePtr()[t] = original.P.valuePtr()[t] * scale;
        }
        solved += solver->solve(p) == Status::kSolved ? 1 : 0;
      }
      allocations = count.count();
    }
    EXPECT_EQ(allocations, 0u);
    EXPECT_EQ(solved, 100);
  }
}

// ---- controller-shaped QPs ----------------------------------------------------------------------

// A whole-body QP: 38 variables (joint accelerations and contact forces), P = J'J + 1e-3 I from a
// stack of task Jacobians, q = -J'r, a box on every variable, 6 contact equalities and 14 one-sided
// (friction-like) rows.
struct WholeBody {
  Problem p;
  Eigen::MatrixXd J;
  Eigen::VectorXd r;
};

WholeBody wholeBodyQp(unsigned seed) {
  const int n = 38;
  const int m = 20;
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  WholeBody wb;
  wb.J.setZero(30, n);
  for (int i = 0; i < wb.J.size(); ++i) wb.J.data()[i] = U(rng) < 0.6 ? N(rng) : 0.0;
  wb.r.resize(30);
  for (int i = 0; i < 30; ++i) wb.r[i] = 3.0 * N(rng);
  Problem& p = wb.p;
  p.name = "whole_body";
  p.n = n;
  p.m = m;
  const Eigen::MatrixXd P = wb.J.transpose() * wb.J + 1e-3 * Eigen::MatrixXd::Identity(n, n);
  p.P = P.triangularView<Eigen::Upper>().toDenseMatrix().sparseView(0.0, 0.0);
  p.P.makeCompressed();
  p.q = -wb.J.transpose() * wb.r;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(m, n);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) A(i, j) = U(rng) < 0.4 ? N(rng) : 0.0;
  }
  p.A = A.sparseView(0.0, 0.0);
  p.A.makeCompressed();
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < m; ++i) {
    if (i < 6) {
      p.l[i] = p.u[i] = 0.1 * N(rng);
    } else {
      p.l[i] = -kInf;
      p.u[i] = 0.5 * U(rng);
    }
  }
  p.xl = Eigen::VectorXd::Constant(n, -1.0);
  p.xu = Eigen::VectorXd::Constant(n, 1.0);
  return wb;
}

// An IS-MPC-like gait QP over 100 samples (dt = 0.01 s): variables are the ZMP velocities in x and
// y (200); the ZMP positions z(k) = z0 + dt sum_{j<=k} zdot(j) (a lower-triangular summation
// matrix) stay within +-2 cm / +-1.5 cm of the footstep centres (two-sided rows), and one equality
// is the x stability constraint. P is diagonal.
Problem mpcQp() {
  const int N = 100;
  const int n = 2 * N;
  const int m = 2 * N + 1;
  const double dt = 0.01;
  const double eta = std::sqrt(9.81 / 0.8);
  Problem p;
  p.name = "is_mpc";
  p.n = n;
  p.m = m;
  Eigen::VectorXd diag(n);
  for (int i = 0; i < n; ++i) diag[i] = 1.0 + 0.01 * (i % 7);
  p.P = Eigen::MatrixXd(diag.asDiagonal()).sparseView();
  p.P.makeCompressed();
  p.q = Eigen::VectorXd::Zero(n);
  // Footstep centres: a step every 25 samples, 10 cm forward, alternating +-8 cm sideways.
  Eigen::VectorXd cx(N), cy(N);
  for (int k = 0; k < N; ++k) {
    const int step = k / 25;
    cx[k] = 0.1 * step;
    cy[k] = step == 0 ? 0.0 : (step % 2 == 1 ? 0.08 : -0.08);
  }
  std::vector<Eigen::Triplet<double>> triplets;
  for (int k = 0; k < N; ++k) {
    for (int j = 0; j <= k; ++j) {
      triplets.emplace_back(k, j, dt);
      triplets.emplace_back(N + k, N + j, dt);
    }
  }
  // A feasible ZMP trajectory (the centres) fixes the stability constraint's right-hand side.
  Eigen::VectorXd zdot(N);
  for (int k = 0; k < N; ++k) zdot[k] = (cx[k] - (k == 0 ? 0.0 : cx[k - 1])) / dt;
  double rhs = 0.0;
  for (int j = 0; j < N; ++j) {
    const double weight = (1.0 - std::exp(-eta * dt)) / eta * std::exp(-eta * dt * j);
    triplets.emplace_back(2 * N, j, weight);
    rhs += weight * zdot[j];
  }
  p.A.resize(m, n);
  p.A.setFromTriplets(triplets.begin(), triplets.end());
  p.A.makeCompressed();
  p.l.resize(m);
  p.u.resize(m);
  for (int k = 0; k < N; ++k) {
    p.l[k] = cx[k] - 0.02;
    p.u[k] = cx[k] + 0.02;
    p.l[N + k] = cy[k] - 0.015;
    p.u[N + k] = cy[k] + 0.015;
  }
  p.l[2 * N] = p.u[2 * N] = rhs;
  return p;
}

struct Timing {
  double median_us = 0.0;
  double median_iterations = 0.0;
  int solved = 0;
  std::size_t allocations = 0;  // inside solve() only
};

// 1000 warm solves; before each, `perturb(tick)` changes some values of the problem.
template <typename Perturb>
Timing timeWarmSolves(Solver& solver, Problem& p, Perturb perturb) {
  std::vector<double> times, iterations;
  times.reserve(1000);
  iterations.reserve(1000);
  Timing t;
  for (int tick = 0; tick < 1000; ++tick) {
    perturb(tick);
    {
      testing::ScopedAllocationCount count;
      t.solved += solver.solve(p) == Status::kSolved ? 1 : 0;
      t.allocations += count.count();
    }
    times.push_back(1e6 * solver.info().solve_time);
    iterations.push_back(solver.info().iterations);
  }
  t.median_us = median(times);
  t.median_iterations = median(iterations);
  return t;
}

TEST(ActiveSet, WholeBodyShapedQp) {
  WholeBody wb = wholeBodyQp(17);
  Problem& p = wb.p;
  Settings s;  // defaults: eps_abs = 1e-6
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, s), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  expectKkt(p, *solver, "whole body");
  const int cold_iterations = solver->info().iterations;
  const double cold_us = 1e6 * solver->info().solve_time;
  int active = 0;
  for (int j = 0; j < p.n; ++j) active += solver->w()[j] != 0.0 ? 1 : 0;
  for (int i = 0; i < p.m; ++i) active += solver->y()[i] != 0.0 ? 1 : 0;
  EXPECT_GT(active, 6);

  const Problem base = p;
  std::mt19937 rng(3);
  std::normal_distribution<double> N(0.0, 1.0);
  // Tick-to-tick changes of the task references and contact bounds; P, A fixed.
  const Timing fixed = timeWarmSolves(*solver, p, [&](int) {
    for (int i = 0; i < p.n; ++i) p.q[i] = base.q[i] + 1e-2 * N(rng);
    for (int i = 6; i < p.m; ++i) p.u[i] = base.u[i] + 1e-3 * N(rng);
  });
  expectKkt(p, *solver, "whole body, warm, P fixed");
  // The Jacobians change too: P = J'J + 1e-3 I and A are refilled every tick (a new Cholesky
  // factorisation, the working set re-added).
  Eigen::MatrixXd Pd(p.n, p.n);
  const Timing moving = timeWarmSolves(*solver, p, [&](int tick) {
    const Eigen::MatrixXd J = wb.J * (1.0 + 1e-3 * std::sin(0.01 * tick));
    Pd.noalias() = J.transpose() * J;
    Pd.diagonal().array() += 1e-3;
    for (int j = 0; j < p.n; ++j) {
      for (SparseMatrix::InnerIterator it(p.P, j); it; ++it) it.valueRef() = Pd(it.row(), j);
    }
    for (int t = 0; t < p.A.nonZeros(); ++t)
      p.A.valuePtr()[t] = base.A.valuePtr()[t] * (1.0 + 1e-4 * N(rng));
    p.q.noalias() = -J.transpose() * wb.r;
  });
  expectKkt(p, *solver, "whole body, warm, P moving");
  EXPECT_EQ(fixed.solved, 1000);
  EXPECT_EQ(moving.solved, 1000);
  if (testing::allocationCountingAvailable()) {
    EXPECT_EQ(fixed.allocations + moving.allocations, 0u);
  }
  std::cout << "[ timing   ] whole-body QP (n 38, m 20 + box): cold " << cold_us << " us, "
            << cold_iterations << " iterations, " << active << " active; warm median "
            << fixed.median_us << " us (" << fixed.median_iterations
            << " iterations) with P, A fixed, " << moving.median_us << " us ("
            << moving.median_iterations << " iterations) with P, A changing\n";
}

TEST(ActiveSet, MpcShapedQp) {
  Problem p = mpcQp();
  Settings s;
  s.max_iterations = 1000;
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, s), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  expectKkt(p, *solver, "mpc");
  const int cold_iterations = solver->info().iterations;
  const double cold_us = 1e6 * solver->info().solve_time;
  int active = 0;
  for (int i = 0; i < p.m; ++i) active += solver->y()[i] != 0.0 ? 1 : 0;
  EXPECT_GT(active, 5);

  // Tick-to-tick: the measured ZMP drifts (every bound shifts by up to 2 mm) and the velocity
  // reference in q changes smoothly; in a second run q also gets white noise (which changes many
  // degenerate active rows).
  const Problem base = p;
  std::mt19937 rng(5);
  std::normal_distribution<double> N(0.0, 1.0);
  auto drift = [&](int tick) {
    const double shift = 2e-3 * std::sin(0.05 * tick);
    for (int i = 0; i < p.m - 1; ++i) {
      p.l[i] = base.l[i] + shift;
      p.u[i] = base.u[i] + shift;
    }
  };
  const Timing smooth = timeWarmSolves(*solver, p, [&](int tick) {
    drift(tick);
    for (int i = 0; i < p.n; ++i) p.q[i] = 1e-2 * std::sin(0.02 * tick + 0.1 * i);
  });
  expectKkt(p, *solver, "mpc, warm, smooth");
  const Timing noisy = timeWarmSolves(*solver, p, [&](int tick) {
    drift(tick);
    for (int i = 0; i < p.n; ++i) p.q[i] = 1e-3 * N(rng);
  });
  expectKkt(p, *solver, "mpc, warm, noisy");
  EXPECT_EQ(smooth.solved, 1000);
  EXPECT_EQ(noisy.solved, 1000);
  if (testing::allocationCountingAvailable()) {
    EXPECT_EQ(smooth.allocations + noisy.allocations, 0u);
  }
  std::cout << "[ timing   ] IS-MPC QP (n 200, m 201): cold " << cold_us << " us, "
            << cold_iterations << " iterations, " << active << " active; warm median "
            << smooth.median_us << " us (" << smooth.median_iterations
            << " iterations) with smooth changes, " << noisy.median_us << " us ("
            << noisy.median_iterations << " iterations) with white noise on q\n";
}

// ---- the warm paths of repeated data ---------------------------------------------------------
//
// A warm solve re-uses what did not change: P's factor (and, for a small dense P seen twice, its
// explicit inverse), the factorisation of the working set, x0 while q is the same, A P^-1 while
// A is the same. These tests change one piece of data at a time and check each solve against the
// KKT conditions recomputed from the data and against a cold solve of a fresh solver.

// A dense, well-conditioned P (eigenvalues in [1, ~6]), fully dense A, a box.
Problem denseQp(int n, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::MatrixXd B(n, n);
  for (int i = 0; i < B.size(); ++i) B.data()[i] = N(rng) / std::sqrt(static_cast<double>(n));
  const Eigen::MatrixXd P = B.transpose() * B + Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd A(m, n);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = N(rng);
  Eigen::VectorXd x0(n);
  for (int i = 0; i < n; ++i) x0[i] = 0.3 * N(rng);
  const Eigen::VectorXd z0 = A * x0;
  Problem p;
  p.name = "dense";
  p.n = n;
  p.m = m;
  p.P = P.triangularView<Eigen::Upper>().toDenseMatrix().sparseView(0.0, 0.0);
  p.P.makeCompressed();
  p.A = A.sparseView(0.0, 0.0);
  p.A.makeCompressed();
  p.q.resize(n);
  for (int i = 0; i < n; ++i) p.q[i] = 3.0 * N(rng);
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < m; ++i) {
    if (i < 3) {
      p.l[i] = p.u[i] = z0[i];
    } else {
      p.l[i] = z0[i] - 0.2;
      p.u[i] = i % 2 == 0 ? z0[i] + 0.2 : kInf;
    }
  }
  p.xl = Eigen::VectorXd::Constant(n, -1.0);
  p.xu = Eigen::VectorXd::Constant(n, 1.0);
  return p;
}

// Solves `p` with a fresh instance, warm start off, tight tolerances.
Eigen::VectorXd coldReference(const Problem& p) {
  int iterations = 0;
  return coldSolve(p, &iterations);
}

TEST(ActiveSet, RepeatedDenseDataIsReusedExactly) {
  Problem p = denseQp(30, 20, 21);
  Settings s;
  s.eps_abs = 1e-8;  // the explicit inverse of this P passes its probe (rounding ~1e-15)
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, s), Status::kSolved);
  const Problem base = p;
  std::mt19937 rng(4);
  std::normal_distribution<double> N(0.0, 1.0);
  std::vector<double> noise(4000);
  for (double& v : noise) v = N(rng);
  std::size_t next = 0;
  std::size_t allocations = 0;
  int active_changes = 0;
  Eigen::VectorXd y_previous = Eigen::VectorXd::Zero(p.m);
  for (int tick = 0; tick < 60; ++tick) {
    const std::string label = "tick " + std::to_string(tick);
    // Ticks 1-19: q moves (small steps, a large one every fifth tick: the working set changes);
    // 20-29: only the bounds move (q, P, A bit-identical); 30: A changes, then only q again;
    // 40: P changes; 50-59: nothing changes at all.
    if (tick >= 1 && tick < 20) {
      const double size = tick % 5 == 0 ? 1.0 : 1e-2;
      for (int i = 0; i < p.n; ++i) p.q[i] = base.q[i] + size * noise[next++];
    } else if (tick >= 20 && tick < 30) {
      for (int i = 3; i < p.m; ++i) {
        const double shift = 0.05 * noise[next++];
        p.l[i] = base.l[i] + shift;
        if (std::isfinite(base.u[i])) p.u[i] = base.u[i] + shift;
      }
    } else if (tick == 30) {
      for (int t = 0; t < p.A.nonZeros(); ++t) p.A.valuePtr()[t] *= 1.0 + 0.05 * noise[next++];
    } else if (tick > 30 && tick < 50) {
      for (int i = 0; i < p.n; ++i) p.q[i] += 0.05 * noise[next++];
    }
    if (tick == 40) {
      for (int t = 0; t < p.P.nonZeros(); ++t) p.P.valuePtr()[t] *= 1.0 + 0.01 * noise[next++];
    }
    const Eigen::VectorXd x_before = solver->x();
    Status status = Status::kInvalidInput;
    {
      testing::ScopedAllocationCount count;
      status = solver->solve(p);
      allocations += count.count();
    }
    ASSERT_EQ(status, Status::kSolved) << label;
    expectKkt(p, *solver, label);
    // The explicit inverse and the dense products keep the dual residual at rounding level.
    const KktResiduals r = kktResiduals(p, solver->x(), solver->y(), solver->w());
    EXPECT_LT(r.dual, 1e-10 * (1.0 + r.scale_dual)) << label;
    EXPECT_LT((solver->x() - coldReference(p)).lpNorm<Eigen::Infinity>(), 1e-6) << label;
    if (tick >= 51) {
      EXPECT_EQ(solver->info().iterations, 0) << label;
      EXPECT_LT((solver->x() - x_before).lpNorm<Eigen::Infinity>(), 1e-13) << label;
    }
    for (int i = 0; i < p.m; ++i) {
      active_changes += (solver->y()[i] != 0.0) != (y_previous[i] != 0.0) ? 1 : 0;
    }
    y_previous = solver->y();
  }
  EXPECT_GT(active_changes, 4);  // the large steps of q did change the working set
  if (testing::allocationCountingAvailable()) {
    EXPECT_EQ(allocations, 0u);
  }
}

TEST(ActiveSet, IllConditionedDensePWarmSolvesMatchColdSolves) {
  // P = V diag(1 .. 1e-8) V' (condition 1e8, still definite, no proximal iterations): x0 = -P^-1 q
  // is ~1e8 times larger than x, yet warm solves (a repeated P: the explicit-inverse candidate)
  // keep the KKT conditions and agree with cold solves.
  const int n = 24;
  const int m = 10;
  std::mt19937 rng(8);
  std::normal_distribution<double> N(0.0, 1.0);
  Eigen::MatrixXd G(n, n);
  for (int i = 0; i < G.size(); ++i) G.data()[i] = N(rng);
  const Eigen::MatrixXd V = G.householderQr().householderQ();
  Eigen::VectorXd eig(n);
  for (int i = 0; i < n; ++i) eig[i] = std::pow(10.0, -8.0 * i / (n - 1));
  const Eigen::MatrixXd Pd = V * eig.asDiagonal() * V.transpose();
  Problem p = denseQp(n, m, 5);
  p.P = Eigen::MatrixXd(Pd.triangularView<Eigen::Upper>()).sparseView(0.0, 0.0);
  p.P.makeCompressed();
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, Settings{}), Status::kSolved);
  const Eigen::VectorXd q0 = p.q;
  for (int tick = 0; tick < 12; ++tick) {
    const std::string label = "tick " + std::to_string(tick);
    for (int i = 0; i < n; ++i) p.q[i] = q0[i] * (1.0 + 0.01 * std::sin(tick + i));
    ASSERT_EQ(solver->solve(p), Status::kSolved) << label;
    expectKkt(p, *solver, label);
    const KktResiduals r = kktResiduals(p, solver->x(), solver->y(), solver->w());
    EXPECT_LT(r.dual, 1e-8 * (1.0 + r.scale_dual)) << label;
    EXPECT_LT((solver->x() - coldReference(p)).lpNorm<Eigen::Infinity>(), 1e-5) << label;
  }
}

TEST(ActiveSet, RowsWithRunsOfColumnsAndBandedP) {
  // Rows of A of every kind the row products distinguish: long runs of consecutive columns
  // (prefix sums, a band), short scattered entries, a dense row, an empty row; P diagonal, then
  // tridiagonal (the envelope Cholesky). Checked against the KKT conditions, against Ipopt's
  // objective and between warm and cold solves.
  const int n = 40;
  std::vector<Eigen::Triplet<double>> t;
  int row = 0;
  for (int i = 0; i < 12; ++i, ++row) {  // prefix sums over 0..3i+3, and variable 39
    for (int j = 0; j <= 3 * i + 3; ++j) t.emplace_back(row, j, 0.1);
    t.emplace_back(row, 39, -0.5);
  }
  for (int i = 0; i < 8; ++i, ++row) {  // a band of width 9
    for (int j = 4 * i; j < 4 * i + 9; ++j) t.emplace_back(row, j, 1.0 + 0.1 * (j % 3));
  }
  for (int i = 0; i < 6; ++i, ++row) {  // scattered entries
    for (int j = i; j < n; j += 5) t.emplace_back(row, j, (j % 2 == 0 ? 1.0 : -1.0));
  }
  for (int j = 0; j < n; ++j) t.emplace_back(row, j, std::cos(0.3 * j));  // dense
  ++row;
  ++row;  // empty row: 0 within its bounds
  const int m = row;
  Problem p;
  p.name = "runs";
  p.n = n;
  p.m = m;
  p.A.resize(m, n);
  p.A.setFromTriplets(t.begin(), t.end());
  p.A.makeCompressed();
  p.q.resize(n);
  for (int j = 0; j < n; ++j) p.q[j] = 2.0 * std::sin(0.7 * j) - 1.0;
  p.l = Eigen::VectorXd::Constant(m, -0.3);
  p.u = Eigen::VectorXd::Constant(m, 0.4);
  p.l[12] = p.u[12] = 0.1;  // an equality among the band rows
  p.u[m - 2] = kInf;
  p.xl = Eigen::VectorXd::Constant(n, -2.0);
  p.xu = Eigen::VectorXd::Constant(n, 2.0);
  const Eigen::MatrixXd A(p.A);
  for (const bool banded : {false, true}) {
    Eigen::MatrixXd Pd = Eigen::MatrixXd::Zero(n, n);
    for (int j = 0; j < n; ++j) {
      Pd(j, j) = 1.0 + 0.1 * (j % 4);
      if (banded && j > 0) Pd(j - 1, j) = Pd(j, j - 1) = 0.4;
    }
    p.P = Eigen::MatrixXd(Pd.triangularView<Eigen::Upper>()).sparseView(0.0, 0.0);
    p.P.makeCompressed();
    const std::string label = banded ? "tridiagonal P" : "diagonal P";
    auto solver = makeActiveSetSolver();
    ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
    ASSERT_EQ(solver->solve(p), Status::kSolved) << label;
    expectKkt(p, *solver, label);
    int active = 0;
    for (int i = 0; i < m; ++i) active += solver->y()[i] != 0.0 ? 1 : 0;
    EXPECT_GT(active, 3) << label;
    auto ipopt = makeIpoptSolver();
    Settings is = tight();
    is.eps_rel = 1e-9;
    ASSERT_EQ(ipopt->setup(p, is), Status::kSolved);
    ASSERT_EQ(ipopt->solve(p), Status::kSolved) << label;
    EXPECT_NEAR(solver->info().objective, ipopt->info().objective,
                1e-6 * (1.0 + std::abs(ipopt->info().objective)))
        << label;
    // Warm solves: q moves, then the bounds of the prefix rows.
    Problem moved = p;
    for (int tick = 1; tick <= 6; ++tick) {
      for (int j = 0; j < n; ++j) moved.q[j] = p.q[j] + 0.2 * std::sin(tick + 0.5 * j);
      if (tick > 3) {
        for (int i = 0; i < 12; ++i) moved.u[i] = p.u[i] - 0.05 * tick;
      }
      const std::string tl = label + " tick " + std::to_string(tick);
      ASSERT_EQ(solver->solve(moved), Status::kSolved) << tl;
      expectKkt(moved, *solver, tl);
      EXPECT_LT((solver->x() - coldReference(moved)).lpNorm<Eigen::Infinity>(), 1e-8) << tl;
      // Row values against a dense product.
      const Eigen::VectorXd ax = A * solver->x();
      EXPECT_LT(((ax.array() - moved.u.array()).max(moved.l.array() - ax.array())).maxCoeff(),
                1e-8)
          << tl;
    }
  }
}

TEST(ActiveSet, LargeWorkingSetsUseTheBlockedTriangularSolves) {
  // n = 220 with most variables clamped by the box: working sets of more than 192 sides (Eigen's
  // blocked triangular solves with R), a dense P too large for the explicit inverse.
  const int n = 220;
  const int m = 8;
  Problem p = denseQp(n, m, 31);
  for (int j = 0; j < n; ++j) p.q[j] = 20.0 * std::sin(1.3 * j + 0.2);
  auto solver = makeActiveSetSolver();
  Settings s = tight();
  ASSERT_EQ(solver->setup(p, s), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  expectKkt(p, *solver, "cold");
  int clamped = 0;
  for (int j = 0; j < n; ++j) clamped += solver->w()[j] != 0.0 ? 1 : 0;
  EXPECT_GT(clamped, 192);
  const Eigen::VectorXd q0 = p.q;
  for (int tick = 1; tick <= 3; ++tick) {
    for (int j = 0; j < n; ++j) p.q[j] = q0[j] + 0.5 * std::cos(tick + 0.7 * j);
    const std::string label = "tick " + std::to_string(tick);
    ASSERT_EQ(solver->solve(p), Status::kSolved) << label;
    expectKkt(p, *solver, label);
    EXPECT_LT((solver->x() - coldReference(p)).lpNorm<Eigen::Infinity>(), 1e-8) << label;
  }
}


// ---- working sets factorised without Q1 --------------------------------------------------------
//
// From 64 variables on, a solve whose P or A values changed since the previous solve factorises
// the re-added working set without Q1 (R'R = G_W P^-1 G_W', all sides at once) and appends sides
// from R alone. These sequences change P and A at every solve and check each warm solve against
// the KKT conditions recomputed from the data and against a cold solve of a fresh solver (whose
// first solve factorises with Q1), and that the warm solves allocate nothing.

// A gait-shaped QP: n = 2 N + 4 variables (two chains of N positions with a tridiagonal P, the
// squared differences of consecutive samples, plus 4 footstep-like variables with a diagonal
// weight), 2 N two-sided rows z_j - f in a band, two dense equality rows and a copy of the first
// one (dependent whenever both are in the working set), a box on the footsteps. Every band row
// holds both footsteps of its axis in the pattern, the one that is not its support as an explicit
// zero; the sample where the support changes moves with the phase.
Problem chainQp(int N, double phase) {
  const int n = 2 * N + 4;
  const int m = 2 * N + 3;
  Problem p;
  p.name = "chain";
  p.n = n;
  p.m = m;
  const double w = 1.0 + 0.1 * std::sin(phase);
  std::vector<Eigen::Triplet<double>> pt;
  for (int axis = 0; axis < 2; ++axis) {
    for (int j = 0; j < N; ++j) {
      const int v = axis * N + j;
      pt.emplace_back(v, v, (j + 1 < N ? 2.0 : 1.0) * w);
      if (j + 1 < N) pt.emplace_back(v, v + 1, -w);
    }
  }
  for (int f = 0; f < 4; ++f) pt.emplace_back(2 * N + f, 2 * N + f, 0.5 + 0.1 * f);
  p.P.resize(n, n);
  p.P.setFromTriplets(pt.begin(), pt.end());
  p.P.makeCompressed();
  p.q = Eigen::VectorXd::Zero(n);
  p.q[0] = -0.3 * w;  // the link to a fixed start at 0.3
  p.q[N] = 0.1 * w;
  for (int f = 0; f < 4; ++f) p.q[2 * N + f] = -(0.5 + 0.1 * f) * (0.2 * (f + 1));
  std::vector<Eigen::Triplet<double>> at;
  p.l.resize(m);
  p.u.resize(m);
  for (int axis = 0; axis < 2; ++axis) {
    for (int j = 0; j < N; ++j) {
      const int row = axis * N + j;
      const int split = N / 2 + static_cast<int>(std::lround(10.0 * std::sin(phase)));
      const int f = j < split ? 0 : 1;  // the support of this sample
      const double c = std::cos(phase + 0.01 * j);
      at.emplace_back(row, axis * N + j, c);
      for (int g = 0; g < 2; ++g) at.emplace_back(row, 2 * N + 2 * axis + g, g == f ? -c : 0.0);
      p.l[row] = -0.02;
      p.u[row] = 0.02;
    }
  }
  for (int e = 0; e < 3; ++e) {
    const int row = 2 * N + e;
    const int axis = e == 1 ? 1 : 0;
    for (int j = 0; j < N; ++j) {
      at.emplace_back(row, axis * N + j, std::exp(-0.05 * j) * (1.0 + 0.05 * std::sin(phase + j)));
    }
    p.l[row] = p.u[row] = axis == 0 ? 3.0 : -1.0;
  }
  p.A.resize(m, n);
  p.A.setFromTriplets(at.begin(), at.end());
  p.A.makeCompressed();
  p.xl = Eigen::VectorXd::Constant(n, -kInf);
  p.xu = Eigen::VectorXd::Constant(n, kInf);
  for (int f = 0; f < 4; ++f) {
    p.xl[2 * N + f] = -0.15;
    p.xu[2 * N + f] = 0.15;
  }
  return p;
}

TEST(ActiveSet, ChangingLargeProblemsFactoriseWithoutQ1) {
  std::mt19937 rng(41);
  std::normal_distribution<double> N(0.0, 1.0);
  struct Case {
    std::string name;
    Problem p;
    bool unique;  // P positive definite: compare x too
  };
  std::vector<Case> cases;
  cases.push_back({"chain", chainQp(50, 0.0), true});
  ASSERT_EQ(cases[0].p.A.nonZeros(), 2 * 50 * 3 + 3 * 50);  // the explicit zeros are stored
  cases.push_back({"general", randomQp(QpShape::kGeneral, 80, 60, 3), true});
  cases.push_back({"degenerate", randomQp(QpShape::kDegenerate, 80, 60, 4), true});
  cases.push_back({"rank_deficient", randomQp(QpShape::kRankDeficientP, 70, 40, 5), false});
  for (Case& c : cases) {
    Problem& p = c.p;
    const Problem base = p;
    auto solver = makeActiveSetSolver();
    ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
    ASSERT_EQ(solver->solve(p), Status::kSolved) << c.name;
    std::size_t allocations = 0;
    int largest = 0;
    int warm_iterations = 0, cold_iterations = 0;
    for (int tick = 1; tick <= 12; ++tick) {
      if (c.name == "chain") {
        p = chainQp(50, 0.05 * tick);  // same pattern, new values everywhere
      } else {
        const double scale = 1.0 + 0.02 * std::sin(tick);
        for (int t = 0; t < p.P.nonZeros(); ++t) p.P.valuePtr()[t] = base.P.valuePtr()[t] * scale;
        for (int t = 0; t < p.A.nonZeros(); ++t) {
          p.A.valuePtr()[t] = base.A.valuePtr()[t] + 1e-3 * N(rng);
        }
        for (int i = 0; i < p.n; ++i) p.q[i] = base.q[i] + 0.05 * N(rng);
      }
      const std::string label = c.name + " tick " + std::to_string(tick);
      {
        testing::ScopedAllocationCount count;
        ASSERT_EQ(solver->solve(p), Status::kSolved) << label;
        allocations += count.count();
      }
      expectKkt(p, *solver, label);
      auto cold = makeActiveSetSolver();
      Settings s = tight();
      s.warm_start = false;
      ASSERT_EQ(cold->setup(p, s), Status::kSolved);
      ASSERT_EQ(cold->solve(p), Status::kSolved) << label;
      EXPECT_NEAR(solver->info().objective, cold->info().objective,
                  1e-9 * (1.0 + std::abs(cold->info().objective)))
          << label;
      warm_iterations += solver->info().iterations;
      cold_iterations += cold->info().iterations;
      if (c.unique) {
        EXPECT_LT((solver->x() - cold->x()).lpNorm<Eigen::Infinity>(), 1e-7) << label;
      }
      int active = 0;
      for (int i = 0; i < p.m; ++i) active += solver->y()[i] != 0.0 ? 1 : 0;
      for (int j = 0; j < solver->w().size(); ++j) active += solver->w()[j] != 0.0 ? 1 : 0;
      largest = std::max(largest, active);
    }
    EXPECT_GT(largest, 5) << c.name;
    // The re-added working set is the previous optimal one: far fewer iterations than cold.
    EXPECT_LT(2 * warm_iterations, cold_iterations) << c.name;
    std::cout << "[ info     ] " << c.name << ": warm " << warm_iterations << ", cold "
              << cold_iterations << " iterations in 12 solves\n";
    if (testing::allocationCountingAvailable()) {
      EXPECT_EQ(allocations, 0u) << c.name;
    }
  }
}

TEST(ActiveSet, ChangesInTheLastColumnsOfPRefactoriseFromThere) {
  // A tridiagonal P whose values change only from column `from` on between solves (the factor's
  // columns before are kept): each solve against the KKT conditions and a fresh solver.
  const int n = 40;
  const int m = 12;
  Problem p = randomQp(QpShape::kGeneral, n, m, 9);
  auto band = [&](double scale, int from) {
    std::vector<Eigen::Triplet<double>> t;
    for (int j = 0; j < n; ++j) {
      const double s = j >= from ? scale : 1.0;
      t.emplace_back(j, j, 2.0 * s + 0.1 * (j % 3));
      if (j > 0) t.emplace_back(j - 1, j, -0.9 * s);
    }
    SparseMatrix P(n, n);
    P.setFromTriplets(t.begin(), t.end());
    P.makeCompressed();
    return P;
  };
  p.P = band(1.0, n);
  auto solver = makeActiveSetSolver();
  ASSERT_EQ(solver->setup(p, tight()), Status::kSolved);
  ASSERT_EQ(solver->solve(p), Status::kSolved);
  for (const auto& [scale, from] : {std::pair{1.3, 30}, std::pair{0.8, 5}, std::pair{1.1, 39},
                                    std::pair{1.1, 20}, std::pair{2.0, 0}}) {
    p.P = band(scale, from);
    const std::string label = "scale " + std::to_string(scale) + " from " + std::to_string(from);
    ASSERT_EQ(solver->solve(p), Status::kSolved) << label;
    expectKkt(p, *solver, label);
    EXPECT_LT((solver->x() - coldReference(p)).lpNorm<Eigen::Infinity>(), 1e-8) << label;
  }
}

}  // namespace
}  // namespace locoman::qp
