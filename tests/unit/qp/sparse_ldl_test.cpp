// The sparse LDL' factorisation behind `ipm`: solutions of random quasi-definite systems of several structures
// (banded, arrow, random sparse, dense blocks that make wide supernodes, dense rows) checked against a dense
// factorisation of the same matrix, for both kernels; wrong-signed pivots are reported; refactorisation with new
// values reuses the analysis and allocates nothing.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <set>

#include "alloc_counter.hpp"
#include "qp/sparse_ldl.hpp"

namespace locoman::qp {
namespace {

// A symmetric quasi-definite matrix [H A'; A -G] with H, G positive definite, given as its upper triangle (CSC) and
// as a dense matrix.
struct QuasiDefinite {
  int n = 0;  // primal block size; the dual block is the rest
  std::vector<int> Ap, Ai;
  std::vector<double> Ax;
  std::vector<signed char> sign;
  Eigen::MatrixXd dense;
};

enum class Shape { kBanded, kArrow, kRandom, kDenseBlocks, kDenseRows };

QuasiDefinite makeMatrix(Shape shape, int n, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const int N = n + m;
  std::set<std::pair<int, int>> pattern;  // (row, col), row <= col
  auto add = [&](int i, int j) { pattern.insert({std::min(i, j), std::max(i, j)}); };
  for (int d = 0; d < N; ++d) add(d, d);
  switch (shape) {
    case Shape::kBanded:
      for (int j = 0; j < n; ++j) {
        for (int b = 1; b <= 2 && j + b < n; ++b) add(j, j + b);
      }
      for (int i = 0; i < m; ++i) {
        add(i % n, n + i);
        add((i + 1) % n, n + i);
      }
      break;
    case Shape::kArrow:
      for (int j = 0; j + 1 < n; ++j) add(j, n - 1);
      for (int i = 0; i < m; ++i) {
        for (int j = 0; j < n; j += 3) add(j, n + i);
      }
      break;
    case Shape::kRandom:
      for (int j = 0; j < n; ++j) {
        for (int k = 0; k < 2; ++k) add(j, static_cast<int>(rng() % n));
      }
      for (int i = 0; i < m; ++i) {
        for (int k = 0; k < 4; ++k) add(static_cast<int>(rng() % n), n + i);
      }
      break;
    case Shape::kDenseBlocks:  // dense diagonal blocks of 70 coupled by a chain: supernodes wider than a panel block
      for (int j = 0; j < n; ++j) {
        const int b0 = j / 70 * 70;
        for (int k = b0; k < std::min(n, b0 + 70); ++k) add(j, k);
        if (j + 70 < n) add(j, j + 70);
      }
      for (int i = 0; i < m; ++i) {
        for (int k = 0; k < 3; ++k) add(static_cast<int>(rng() % n), n + i);
      }
      break;
    case Shape::kDenseRows:
      for (int j = 0; j < n; ++j) add(j, j + 1 < n ? j + 1 : j);
      for (int i = 0; i < m; ++i) {
        if (i < 2) {
          for (int j = 0; j < n; ++j) add(j, n + i);
        } else {
          add(static_cast<int>(rng() % n), n + i);
        }
      }
      break;
  }
  QuasiDefinite q;
  q.n = n;
  q.dense = Eigen::MatrixXd::Zero(N, N);
  // Values: off-diagonal random, diagonals dominant with the block's sign.
  for (const auto& [i, j] : pattern) {
    if (i != j) q.dense(i, j) = q.dense(j, i) = U(rng);
  }
  for (int d = 0; d < N; ++d) {
    double s = 0.0;
    for (int k = 0; k < N; ++k) {
      if (k != d && ((d < n) == (k < n))) s += std::abs(q.dense(d, k));
    }
    q.dense(d, d) = (d < n ? 1.0 : -1.0) * (s + 0.1 + std::abs(U(rng)));
  }
  q.Ap.assign(N + 1, 0);
  for (const auto& e : pattern) ++q.Ap[e.second + 1];
  for (int j = 0; j < N; ++j) q.Ap[j + 1] += q.Ap[j];
  q.Ai.assign(pattern.size(), 0);
  q.Ax.assign(pattern.size(), 0.0);
  std::vector<std::vector<int>> cols(N);
  for (const auto& [i, j] : pattern) cols[j].push_back(i);
  for (int j = 0; j < N; ++j) {
    std::sort(cols[j].begin(), cols[j].end());
    for (size_t t = 0; t < cols[j].size(); ++t) {
      q.Ai[q.Ap[j] + t] = cols[j][t];
      q.Ax[q.Ap[j] + t] = q.dense(cols[j][t], j);
    }
  }
  q.sign.assign(N, 1);
  for (int d = n; d < N; ++d) q.sign[d] = -1;
  return q;
}

void expectSolves(SparseLdl& ldl, const QuasiDefinite& q, unsigned seed, const std::string& label) {
  const int N = static_cast<int>(q.dense.rows());
  ASSERT_TRUE(ldl.factor(q.Ax.data())) << label;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::VectorXd b(N);
  for (int k = 0; k < N; ++k) b[k] = U(rng);
  const Eigen::VectorXd reference = q.dense.lu().solve(b);
  Eigen::VectorXd x = b;
  ldl.solve(x.data());
  EXPECT_LT((x - reference).lpNorm<Eigen::Infinity>(), 1e-9 * (1.0 + reference.lpNorm<Eigen::Infinity>())) << label;
  EXPECT_LT((q.dense * x - b).lpNorm<Eigen::Infinity>(), 1e-10) << label;
}

struct Case {
  Shape shape;
  int n, m;
  const char* name;
};

class SparseLdlShapes : public ::testing::TestWithParam<Case> {};

TEST_P(SparseLdlShapes, BothKernelsMatchADenseSolve) {
  const Case c = GetParam();
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const QuasiDefinite q = makeMatrix(c.shape, c.n, c.m, seed);
    for (auto kernel : {SparseLdl::Kernel::kSimplicial, SparseLdl::Kernel::kSupernodal, SparseLdl::Kernel::kAuto}) {
      SparseLdl ldl;
      ASSERT_TRUE(ldl.analyse(q.n + c.m, q.Ap.data(), q.Ai.data(), q.sign.data(), kernel));
      const std::string label = std::string(c.name) + " seed " + std::to_string(seed) + " kernel " +
                                std::to_string(static_cast<int>(ldl.kernel()));
      expectSolves(ldl, q, seed, label);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Structures, SparseLdlShapes,
                         ::testing::Values(Case{Shape::kBanded, 60, 40, "banded"}, Case{Shape::kArrow, 50, 30, "arrow"},
                                           Case{Shape::kRandom, 120, 80, "random"},
                                           Case{Shape::kDenseBlocks, 300, 60, "dense_blocks"},
                                           Case{Shape::kDenseRows, 80, 20, "dense_rows"}),
                         [](const auto& test_info) { return std::string(test_info.param.name); });

TEST(SparseLdl, DenseBlocksMakeWideSupernodesAndTheAutomaticChoiceIsSupernodal) {
  const QuasiDefinite q = makeMatrix(Shape::kDenseBlocks, 300, 60, 7);
  SparseLdl ldl;
  ASSERT_TRUE(ldl.analyse(360, q.Ap.data(), q.Ai.data(), q.sign.data()));
  EXPECT_EQ(ldl.kernel(), SparseLdl::Kernel::kSupernodal);
  EXPECT_LT(ldl.supernodes(), 360 / 4);
  const QuasiDefinite band = makeMatrix(Shape::kBanded, 60, 40, 7);
  SparseLdl simple;
  ASSERT_TRUE(simple.analyse(100, band.Ap.data(), band.Ai.data(), band.sign.data()));
  EXPECT_EQ(simple.kernel(), SparseLdl::Kernel::kSimplicial);
}

TEST(SparseLdl, WrongSignedPivotIsReported) {
  for (auto kernel : {SparseLdl::Kernel::kSimplicial, SparseLdl::Kernel::kSupernodal}) {
    QuasiDefinite q = makeMatrix(Shape::kRandom, 40, 20, 3);
    SparseLdl ldl;
    ASSERT_TRUE(ldl.analyse(60, q.Ap.data(), q.Ai.data(), q.sign.data(), kernel));
    ASSERT_TRUE(ldl.factor(q.Ax.data()));
    // A dual diagonal made positive: its pivot has the wrong sign.
    q.Ax[q.Ap[50 + 1] - 1] = 1e3;
    EXPECT_FALSE(ldl.factor(q.Ax.data()));
    q.Ax[q.Ap[50 + 1] - 1] = std::nan("");
    EXPECT_FALSE(ldl.factor(q.Ax.data()));
  }
}

TEST(SparseLdl, InvalidPatternIsRejected) {
  // Column 1 without its diagonal.
  const std::vector<int> Ap = {0, 1, 2}, Ai = {0, 0};
  const std::vector<signed char> sign = {1, -1};
  SparseLdl ldl;
  EXPECT_FALSE(ldl.analyse(2, Ap.data(), Ai.data(), sign.data()));
}

TEST(SparseLdl, RefactorisationAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  for (auto kernel : {SparseLdl::Kernel::kSimplicial, SparseLdl::Kernel::kSupernodal}) {
    QuasiDefinite q = makeMatrix(Shape::kDenseBlocks, 300, 60, 5);
    SparseLdl ldl;
    ASSERT_TRUE(ldl.analyse(360, q.Ap.data(), q.Ai.data(), q.sign.data(), kernel));
    Eigen::VectorXd x = Eigen::VectorXd::Ones(360);
    std::size_t allocations = 0;
    bool ok = true;
    {
      testing::ScopedAllocationCount count;
      for (int k = 0; k < 3; ++k) {
        for (int d = 0; d < 360; ++d) q.Ax[q.Ap[d + 1] - 1] *= 1.01;
        ok = ok && ldl.factor(q.Ax.data());
        ldl.solve(x.data());
      }
      allocations = count.count();
    }
    EXPECT_TRUE(ok);
    EXPECT_EQ(allocations, 0u);
  }
}

}  // namespace
}  // namespace locoman::qp
