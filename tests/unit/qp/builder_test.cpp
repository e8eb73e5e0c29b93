// The problem-description layer: patterns declared once, values written into slots, nothing allocated per tick.
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "locoman/qp/builder.hpp"

namespace locoman::qp {
namespace {

TEST(Builder, BuildsThePatternAndWritesValuesIntoSlots) {
  ProblemBuilder b;
  const Block u = b.addVariables("u", 3);
  const Block f = b.addVariables("footstep", 2);
  EXPECT_EQ(u.offset, 0);
  EXPECT_EQ(f.offset, 3);
  const CostTermId effort = b.addCostTerm("effort", diagonalEntries(u), {});
  const CostTermId track = b.addCostTerm("track", {{3, 3}, {3, 4}, {4, 4}, {0, 0}}, {3, 4});
  // Lower-triangular summation rows over u, plus the footstep in the last row.
  std::vector<Entry> zmp = {{0, 0}, {1, 0}, {1, 1}, {2, 0}, {2, 1}, {2, 2}, {2, 3}};
  const ConstraintTermId c = b.addConstraintTerm("zmp", 3, zmp);
  b.enableBox();
  StructuredProblem sp = b.build();
  EXPECT_EQ(sp.problem().n, 5);
  EXPECT_EQ(sp.problem().m, 3);
  EXPECT_EQ(sp.problem().P.nonZeros(), 6);  // (0,0) shared by two terms
  EXPECT_EQ(sp.problem().A.nonZeros(), 7);
  EXPECT_EQ(sp.variables("footstep").offset, 3);
  EXPECT_THROW((void)sp.variables("nope"), std::invalid_argument);

  sp.beginCost();
  sp.addCost(effort, Eigen::Vector3d(1.0, 2.0, 3.0), Eigen::VectorXd());
  sp.addCost(track, Eigen::Vector4d(10.0, -1.0, 20.0, 0.5), Eigen::Vector2d(-7.0, 8.0));
  Eigen::VectorXd a(7);
  a << 1, 1, 1, 1, 1, 1, -1;
  sp.setConstraint(c, a, Eigen::Vector3d(-1, -2, -3), Eigen::Vector3d(1, 2, 3));
  sp.setBox(f, Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(0.5, 0.5));

  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(5, 5);
  P(0, 0) = 1.5;
  P(1, 1) = 2.0;
  P(2, 2) = 3.0;
  P(3, 3) = 10.0;
  P(3, 4) = -1.0;
  P(4, 4) = 20.0;
  EXPECT_LT((Eigen::MatrixXd(sp.problem().P) - P).norm(), 1e-15);
  Eigen::MatrixXd A(3, 5);
  A << 1, 0, 0, 0, 0, 1, 1, 0, 0, 0, 1, 1, 1, -1, 0;
  EXPECT_LT((Eigen::MatrixXd(sp.problem().A) - A).norm(), 1e-15);
  EXPECT_EQ(sp.problem().q[3], -7.0);
  EXPECT_EQ(sp.problem().u[2], 3.0);
  EXPECT_EQ(sp.problem().xl[3], -0.5);
  EXPECT_EQ(sp.problem().xl[0], -kInf);
  EXPECT_TRUE(sp.problem().check().empty()) << sp.problem().check();
}

TEST(Builder, UpdatingValuesAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP();
  ProblemBuilder b;
  const Block u = b.addVariables("u", 50);
  const CostTermId cost = b.addCostTerm("cost", denseUpperEntries(u), [&] {
    std::vector<int> g(50);
    for (int i = 0; i < 50; ++i) g[i] = i;
    return g;
  }());
  const ConstraintTermId rows = b.addConstraintTerm("rows", 10, denseRowEntries(10, u));
  StructuredProblem sp = b.build();
  const Eigen::VectorXd h = Eigen::VectorXd::Ones(50 * 51 / 2);
  const Eigen::VectorXd g = Eigen::VectorXd::Ones(50);
  const Eigen::VectorXd a = Eigen::VectorXd::Ones(500);
  const Eigen::VectorXd lo = -Eigen::VectorXd::Ones(10), hi = Eigen::VectorXd::Ones(10);
  testing::ScopedAllocationCount count;
  for (int k = 0; k < 10; ++k) {
    sp.beginCost();
    sp.addCost(cost, h, g);
    sp.setConstraint(rows, a, lo, hi);
  }
  EXPECT_EQ(count.count(), 0u);
}

TEST(Builder, RejectsBadDeclarations) {
  ProblemBuilder b;
  (void)b.addVariables("x", 2);
  EXPECT_THROW((void)b.addVariables("x", 1), std::invalid_argument);
  EXPECT_THROW((void)b.addCostTerm("low", {{1, 0}}, {}), std::invalid_argument);
  EXPECT_THROW((void)b.addCostTerm("out", {{0, 2}}, {}), std::invalid_argument);
  EXPECT_THROW((void)b.addCostTerm("twice", {{0, 0}, {0, 0}}, {}), std::invalid_argument);
  EXPECT_THROW((void)b.addConstraintTerm("row", 1, {{1, 0}}), std::invalid_argument);
  EXPECT_THROW((void)b.addConstraintTerm("col", 1, {{0, 5}}), std::invalid_argument);
}

}  // namespace
}  // namespace locoman::qp
