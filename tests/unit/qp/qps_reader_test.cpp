// QPS reader: exact contents of small files, dimensions of every Maros-Meszaros file against the
// CSV, fixed and free format agree, MPS semantics (ranges, bounds, free rows, QMATRIX), and every
// kind of malformed input.
#include "locoman/qp/qps_reader.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "locoman/core/error.hpp"
#include "test_paths.hpp"

namespace locoman::qp {
namespace {

namespace fs = std::filesystem;

std::string readText(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

std::string joinLines(const std::vector<std::string>& lines) {
  std::string text;
  for (const auto& l : lines) text += l + "\n";
  return text;
}

// One row of maros_meszaros.csv / maros_meszaros_shared.csv.
struct CsvRow {
  std::string name;
  int n = 0, m = 0, m_eq = 0, n_bounded_vars = 0, nnz_A = 0, nnz_P_upper = 0;
  double opt_objective = 0.0;
  std::string file;
  long bytes = 0;
};

std::vector<CsvRow> readCsv(const std::string& path) {
  std::vector<CsvRow> rows;
  const auto lines = splitLines(readText(path));
  EXPECT_FALSE(lines.empty()) << path;
  if (lines.empty()) return rows;
  EXPECT_EQ(lines[0],
            "name,n,m,m_eq,n_bounded_vars,nnz_A,nnz_P_upper,opt_objective,file,bytes,sha256");
  for (std::size_t k = 1; k < lines.size(); ++k) {
    if (lines[k].empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(lines[k]);
    for (std::string cell; std::getline(ss, cell, ',');) f.push_back(cell);
    EXPECT_EQ(f.size(), 11u) << lines[k];
    if (f.size() != 11) continue;
    CsvRow r;
    r.name = f[0];
    r.n = std::stoi(f[1]);
    r.m = std::stoi(f[2]);
    r.m_eq = std::stoi(f[3]);
    r.n_bounded_vars = std::stoi(f[4]);
    r.nnz_A = std::stoi(f[5]);
    r.nnz_P_upper = std::stoi(f[6]);
    r.opt_objective = std::stod(f[7]);
    r.file = f[8];
    r.bytes = std::stol(f[9]);
    rows.push_back(r);
  }
  return rows;
}

struct Counts {
  int n, m, m_eq, n_bounded_vars, nnz_A, nnz_P_upper;
};

Counts countsOf(const Problem& p) {
  Counts c{p.n, p.m, 0, 0, static_cast<int>(p.A.nonZeros()), static_cast<int>(p.P.nonZeros())};
  for (int i = 0; i < p.m; ++i) c.m_eq += p.l[i] == p.u[i] ? 1 : 0;
  for (int j = 0; j < p.n; ++j)
    c.n_bounded_vars += (std::isfinite(p.xl[j]) || std::isfinite(p.xu[j])) ? 1 : 0;
  return c;
}

void expectMatchesCsv(const Problem& p, const CsvRow& r) {
  const Counts c = countsOf(p);
  EXPECT_EQ(p.name, r.name);
  EXPECT_EQ(c.n, r.n) << r.name;
  EXPECT_EQ(c.m, r.m) << r.name;
  EXPECT_EQ(c.m_eq, r.m_eq) << r.name;
  EXPECT_EQ(c.n_bounded_vars, r.n_bounded_vars) << r.name;
  EXPECT_EQ(c.nnz_A, r.nnz_A) << r.name;
  EXPECT_EQ(c.nnz_P_upper, r.nnz_P_upper) << r.name;
}

// Facts every Maros-Meszaros problem has, independent of any solver: valid data in locoman's form,
// a box, no explicit zeros, and a convex objective (P positive semidefinite, checked densely for
// small n).
void expectWellFormedConvex(const Problem& p) {
  EXPECT_EQ(p.check(), "") << p.name;
  EXPECT_TRUE(p.hasBox()) << p.name;
  EXPECT_TRUE(p.P.isCompressed() && p.A.isCompressed()) << p.name;
  for (int k = 0; k < p.A.nonZeros(); ++k) EXPECT_NE(p.A.valuePtr()[k], 0.0) << p.name;
  for (int k = 0; k < p.P.nonZeros(); ++k) EXPECT_NE(p.P.valuePtr()[k], 0.0) << p.name;
  EXPECT_EQ(p.objective(Eigen::VectorXd::Zero(p.n)), p.c) << p.name;
  if (p.n <= 500) {
    const SparseMatrix symmetric = p.P.selfadjointView<Eigen::Upper>();
    const Eigen::MatrixXd full = Eigen::MatrixXd(symmetric);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(full, Eigen::EigenvaluesOnly);
    const double largest = std::max(1.0, eig.eigenvalues().cwiseAbs().maxCoeff());
    // Rounding of an n x n eigen-decomposition: a few n * eps relative to the largest eigenvalue.
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-10 * largest) << p.name << " is not convex";
  }
}

std::string localData(const std::string& file) {
  return testing::sourcePath("data/maros_meszaros/" + file);
}

// The shared data set beside the source tree, or where LOCOMAN_SHARED_DATA points (a git worktree elsewhere).
std::string sharedDataDir() {
  if (const char* root = std::getenv("LOCOMAN_SHARED_DATA"); root != nullptr && *root != '\0')
    return std::string(root) + "/maros_meszaros";
  return testing::sourcePath("../shared/data/maros_meszaros");
}

// A scratch directory for generated files, unique to this process, removed when the tests end.
fs::path scratchPath() {
  return fs::temp_directory_path() / ("locoman_qps_test_" + std::to_string(::getpid()));
}

std::string scratchDir() {
  static const std::string dir = [] {
    fs::create_directories(scratchPath());
    return scratchPath().string();
  }();
  return dir;
}

class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(scratchPath(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kScratchCleanup =
    ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

std::string writeScratch(const std::string& name, const std::string& text) {
  const std::string path = scratchDir() + "/" + name;
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

// A fixed-format MPS line with fields at columns 2-3, 5-12, 15-22, 25-36, 40-47, 50-61.
std::string card(const std::string& f1, const std::string& f2, const std::string& f3 = "",
                 const std::string& f4 = "", const std::string& f5 = "",
                 const std::string& f6 = "") {
  std::string line(61, ' ');
  auto put = [&](std::size_t col, const std::string& s) { line.replace(col - 1, s.size(), s); };
  put(2, f1);
  put(5, f2);
  put(15, f3);
  put(25, f4);
  put(40, f5);
  put(50, f6);
  return line.substr(0, line.find_last_not_of(' ') + 1);
}

// Field-by-field copy of a fixed-format file in free format (single spaces, blanks inside names
// replaced by '_'). Independent of the reader: slices the columns itself.
std::string toFreeFormat(const std::string& fixed_text) {
  std::vector<std::string> out;
  std::string section;
  for (const std::string& raw : splitLines(fixed_text)) {
    if (raw.empty() || raw[0] == '*' || raw[0] != ' ') {
      if (!raw.empty() && raw[0] != ' ' && raw[0] != '*') section = raw.substr(0, raw.find(' '));
      out.push_back(raw);
      continue;
    }
    const std::string line = raw + std::string(64, ' ');
    const std::size_t starts[6] = {1, 4, 14, 24, 39, 49};
    const std::size_t ends[6] = {3, 12, 22, 36, 47, 61};
    std::string joined;
    for (int k = 0; k < 6; ++k) {
      std::string f = line.substr(starts[k], ends[k] - starts[k]);
      f.erase(0, f.find_first_not_of(' '));
      f.erase(f.find_last_not_of(' ') + 1);
      if (f.empty()) continue;
      for (char& ch : f) ch = ch == ' ' ? '_' : ch;
      joined += " " + f;
    }
    if (joined.empty()) continue;
    out.push_back(joined);
  }
  return joinLines(out);
}

void expectSameSparse(const SparseMatrix& a, const SparseMatrix& b, const std::string& what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  ASSERT_EQ(a.nonZeros(), b.nonZeros()) << what;
  for (int j = 0; j <= a.cols(); ++j) ASSERT_EQ(a.outerIndexPtr()[j], b.outerIndexPtr()[j]) << what;
  for (int k = 0; k < a.nonZeros(); ++k) {
    ASSERT_EQ(a.innerIndexPtr()[k], b.innerIndexPtr()[k]) << what;
    ASSERT_EQ(a.valuePtr()[k], b.valuePtr()[k]) << what;
  }
}

void expectSameProblem(const Problem& a, const Problem& b) {
  EXPECT_EQ(a.name, b.name);
  ASSERT_EQ(a.n, b.n);
  ASSERT_EQ(a.m, b.m);
  expectSameSparse(a.P, b.P, a.name + " P");
  expectSameSparse(a.A, b.A, a.name + " A");
  EXPECT_EQ(a.q, b.q) << a.name;
  EXPECT_EQ(a.c, b.c) << a.name;
  EXPECT_EQ(a.l, b.l) << a.name;
  EXPECT_EQ(a.u, b.u) << a.name;
  EXPECT_EQ(a.xl, b.xl) << a.name;
  EXPECT_EQ(a.xu, b.xu) << a.name;
}

// -------------------------------------------------------------------------------------------------
// Exact contents.

TEST(QpsReader, Hs21Exactly) {
  const Problem p = readQps(localData("HS21.SIF"));
  EXPECT_EQ(p.name, "HS21");
  ASSERT_EQ(p.n, 2);
  ASSERT_EQ(p.m, 1);
  const Eigen::Matrix2d P = Eigen::MatrixXd(p.P);
  EXPECT_EQ(P(0, 0), 0.02);
  EXPECT_EQ(P(1, 1), 2.0);
  EXPECT_EQ(P(0, 1), 0.0);
  EXPECT_EQ(P(1, 0), 0.0);
  EXPECT_EQ(p.P.nonZeros(), 2);
  EXPECT_EQ(p.q, Eigen::Vector2d::Zero());
  EXPECT_EQ(p.c, -100.0);  // RHS of OBJ.FUNC is +100
  const Eigen::MatrixXd A = Eigen::MatrixXd(p.A);
  EXPECT_EQ(A(0, 0), 10.0);
  EXPECT_EQ(A(0, 1), -1.0);
  EXPECT_EQ(p.l[0], 10.0);
  EXPECT_EQ(p.u[0], kInf);
  EXPECT_EQ(p.xl, Eigen::Vector2d(2.0, -50.0));
  EXPECT_EQ(p.xu, Eigen::Vector2d(50.0, 50.0));
  // 1/2 (0.02 * 3^2 + 2 * 4^2) - 100 = 16.09 - 100.
  EXPECT_NEAR(p.objective(Eigen::Vector2d(3.0, 4.0)), -83.91, 1e-12);
  // The reference optimum (2, 0): 0.01 * 4 - 100.
  EXPECT_NEAR(p.objective(Eigen::Vector2d(2.0, 0.0)), -99.96, 1e-12);
}

TEST(QpsReader, QptestExactly) {
  // Lower-case names, an L row, an UP bound, and QUADOBJ naming (c1, c2), i.e. Q(c2, c1).
  const Problem p = readQps(localData("QPTEST.SIF"));
  ASSERT_EQ(p.n, 2);
  ASSERT_EQ(p.m, 2);
  const Eigen::Matrix2d P = Eigen::MatrixXd(p.P);
  EXPECT_EQ(P, (Eigen::Matrix2d() << 8.0, 2.0, 0.0, 10.0).finished());  // upper triangle
  EXPECT_EQ(p.q, Eigen::Vector2d(1.5, -2.0));
  EXPECT_EQ(p.c, 0.0);
  EXPECT_EQ(Eigen::Matrix2d(Eigen::MatrixXd(p.A)),
            (Eigen::Matrix2d() << 2.0, 1.0, -1.0, 2.0).finished());
  EXPECT_EQ(p.l, Eigen::Vector2d(2.0, -kInf));
  EXPECT_EQ(p.u, Eigen::Vector2d(kInf, 6.0));
  EXPECT_EQ(p.xl, Eigen::Vector2d(0.0, 0.0));
  EXPECT_EQ(p.xu, Eigen::Vector2d(20.0, kInf));
  // At x = (1, -1): 1/2 (8 - 2*2 + 10) + 1.5 + 2 = 10.5.
  EXPECT_NEAR(p.objective(Eigen::Vector2d(1.0, -1.0)), 10.5, 1e-14);
}

TEST(QpsReader, Hs35modConstantAndFixedBound) {
  const Problem p = readQps(localData("HS35MOD.SIF"));
  ASSERT_EQ(p.n, 3);
  EXPECT_EQ(p.c, 9.0);  // RHS of the objective row is -9
  Eigen::Matrix3d expected;
  expected << 4, 2, 2, 0, 4, 0, 0, 0, 2;
  EXPECT_EQ(Eigen::Matrix3d(Eigen::MatrixXd(p.P)), expected);
  EXPECT_EQ(p.q, Eigen::Vector3d(-8, -6, -4));
  EXPECT_EQ(p.xl, Eigen::Vector3d(0, 0.5, 0));
  EXPECT_EQ(p.xu, Eigen::Vector3d(kInf, 0.5, kInf));
  // At (0.5, 0.5, 0.5): 1/2 x'Qx = 1/2 * 0.25 * (4 + 4 + 2 + 2*(2 + 2)) = 2.25; q'x = -9; c = 9.
  EXPECT_NEAR(p.objective(Eigen::Vector3d(0.5, 0.5, 0.5)), 2.25, 1e-14);
}

// -------------------------------------------------------------------------------------------------
// Every local file against its CSV row.

TEST(QpsReader, LocalFilesMatchCsv) {
  const auto rows = readCsv(localData("maros_meszaros.csv"));
  EXPECT_EQ(rows.size(), 17u);
  for (const CsvRow& r : rows) {
    SCOPED_TRACE(r.name);
    const std::string path = localData(r.file);
    EXPECT_EQ(static_cast<long>(fs::file_size(path)), r.bytes);
    const Problem p = readQps(path);
    expectMatchesCsv(p, r);
    expectWellFormedConvex(p);
  }
}

TEST(QpsReader, QforplanFixedFormatWithSpacesInNames) {
  const auto rows = readCsv(localData("maros_meszaros.csv"));
  const CsvRow* row = nullptr;
  for (const auto& r : rows) row = r.name == "QFORPLAN" ? &r : row;
  ASSERT_NE(row, nullptr);
  const Problem p = readQps(localData("QFORPLAN.SIF"));
  expectMatchesCsv(p, *row);
  EXPECT_EQ(p.n, 421);
  EXPECT_EQ(p.m, 161);
  // The objective is the second row of ROWS (after E LC123); the one RANGES entry (LTSYCT) makes
  // one row two-sided.
  EXPECT_GT(p.q.cwiseAbs().maxCoeff(), 0.0);
  int ranged = 0;
  for (int i = 0; i < p.m; ++i)
    ranged += (std::isfinite(p.l[i]) && std::isfinite(p.u[i]) && p.l[i] < p.u[i]) ? 1 : 0;
  EXPECT_EQ(ranged, 1);
}

TEST(QpsReader, FixedAndFreeFormatAgree) {
  // Each local file (all in fixed columns) rewritten in free format with '_' for blanks inside
  // names: the free reading must give exactly the same problem. QFORPLAN only parses by columns in
  // its original form.
  for (const CsvRow& r : readCsv(localData("maros_meszaros.csv"))) {
    SCOPED_TRACE(r.name);
    const Problem fixed = readQps(localData(r.file));
    const std::string free_text = toFreeFormat(readText(localData(r.file)));
    const Problem free = readQps(writeScratch("free_" + r.file, free_text));
    expectSameProblem(fixed, free);
  }
}

// -------------------------------------------------------------------------------------------------
// MPS semantics on a hand-made file.

std::string semanticsFile(const std::string& quad_section) {
  std::vector<std::string> l = {
      "NAME          SEMANTIC",
      "ROWS",
      card("E", "EQ"),
      card("N", "COST"),
      card("E", "EPLUS"),
      card("E", "EMINUS"),
      card("N", "FREEROW"),
      card("L", "LRANGE"),
      card("G", "GRANGE"),
      card("L", "LE"),
      card("G", "GE"),
      card("E", "EZERO"),
      "COLUMNS",
      card("", "X1", "COST", "1.5D+00", "EQ", "1."),
      card("", "X1", "FREEROW", "99.", "LE", "2."),
      card("", "X2", "EPLUS", "+2.", "EMINUS", "-3."),
      card("", "X3", "LRANGE", "4.", "GRANGE", "5."),
      card("", "X4", "GE", "6.", "EZERO", "7."),
      card("", "X4", "COST", "-1."),
      card("", "X5", "EQ", "0.", "COST", "0."),
      card("", "X6", "LE", "1."),
      card("", "X7", "LE", "1."),
      card("", "X8", "LE", "1."),
      "RHS",
      card("", "RHS", "COST", "-7.5", "EQ", "1."),
      card("", "RHS", "EPLUS", "2.", "EMINUS", "3."),
      card("", "RHS", "FREEROW", "123.", "LRANGE", "10."),
      card("", "RHS", "GRANGE", "-1.", "LE", "8."),
      card("", "RHS", "GE", "-2.", "EZERO", "5."),
      card("", "OTHER", "EQ", "1000."),  // a second RHS set: ignored
      "RANGES",
      card("", "RNG", "EPLUS", "2.", "EMINUS", "-2."),
      card("", "RNG", "LRANGE", "-3.", "GRANGE", "5."),
      card("", "RNG", "EZERO", "0."),
      "BOUNDS",
      card("UP", "BND", "X1", "-1."),  // no lower bound given: lower becomes -inf
      card("LO", "BND", "X2", "-2."),
      card("UP", "BND", "X2", "-1."),  // lower bound given: stays -2
      card("UP", "BND", "X3", "-1."),
      card("LO", "BND", "X3", "-5."),  // given after the UP: overrides the -inf
      card("MI", "BND", "X4"),
      card("FR", "BND", "X5"),
      card("FX", "BND", "X6", "3."),
      card("UP", "BND", "X7", "4."),
      card("UP", "BND", "X8", "0."),  // UP 0 with no lower: [0, 0]
      quad_section,
  };
  if (quad_section == "QMATRIX") {
    for (const auto& s :
         {card("", "X1", "X1", "2."), card("", "X1", "X2", "1."), card("", "X2", "X1", "1."),
          card("", "X3", "X4", "3."), card("", "X4", "X3", "5."), card("", "X5", "X5", "1.")}) {
      l.push_back(s);
    }
  } else {
    for (const auto& s : {card("", "X1", "X1", "2."), card("", "X2", "X1", "1."),
                          card("", "X3", "X4", "4."), card("", "X5", "X5", "1.")}) {
      l.push_back(s);
    }
  }
  l.emplace_back("ENDATA");
  return joinLines(l);
}

TEST(QpsReader, MpsSemantics) {
  const Problem p = readQps(writeScratch("semantics.qps", semanticsFile("QUADOBJ")));
  EXPECT_EQ(p.name, "SEMANTIC");
  ASSERT_EQ(p.n, 8);
  ASSERT_EQ(p.m, 8);  // FREEROW and COST are not constraints
  EXPECT_EQ(p.c, 7.5);
  Eigen::VectorXd q(8);
  q << 1.5, 0, 0, -1, 0, 0, 0, 0;
  EXPECT_EQ(p.q, q);
  // Rows in file order without the N rows: EQ EPLUS EMINUS LRANGE GRANGE LE GE EZERO.
  Eigen::VectorXd l(8), u(8);
  l << 1, 2, 1, 7, -1, -kInf, -2, 5;
  u << 1, 4, 3, 10, 4, 8, kInf, 5;
  EXPECT_EQ(p.l, l);
  EXPECT_EQ(p.u, u);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(8, 8);
  A(0, 0) = 1;
  A(5, 0) = 2;
  A(1, 1) = 2;
  A(2, 1) = -3;
  A(3, 2) = 4;
  A(4, 2) = 5;
  A(6, 3) = 6;
  A(7, 3) = 7;
  A(5, 5) = 1;
  A(5, 6) = 1;
  A(5, 7) = 1;
  EXPECT_EQ(Eigen::MatrixXd(p.A), A);
  EXPECT_EQ(p.A.nonZeros(), 11);  // the explicit 0 of X5 in EQ is dropped; FREEROW's entry too
  Eigen::VectorXd xl(8), xu(8);
  xl << -kInf, -2, -5, -kInf, -kInf, 3, 0, 0;
  xu << -1, -1, -1, kInf, kInf, 3, 4, 0;
  EXPECT_EQ(p.xl, xl);
  EXPECT_EQ(p.xu, xu);
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(8, 8);
  P(0, 0) = 2;
  P(0, 1) = 1;
  P(2, 3) = 4;
  P(4, 4) = 1;
  EXPECT_EQ(Eigen::MatrixXd(p.P), P);
  EXPECT_EQ(p.check(), "");
}

TEST(QpsReader, QmatrixHoldsBothTriangles) {
  const Problem p = readQps(writeScratch("semantics_qmatrix.qps", semanticsFile("QMATRIX")));
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(8, 8);
  P(0, 0) = 2;
  P(0, 1) = 1;
  P(2, 3) = 4;  // (3 + 5) / 2: x'Qx only sees the symmetric part
  P(4, 4) = 1;
  EXPECT_EQ(Eigen::MatrixXd(p.P), P);
  // Same problem as with QUADOBJ otherwise.
  const Problem quadobj = readQps(writeScratch("semantics.qps", semanticsFile("QUADOBJ")));
  expectSameSparse(p.P, quadobj.P, "P");
  expectSameSparse(p.A, quadobj.A, "A");
}

TEST(QpsReader, FreeFormatWithLongNamesAndNoSetNames) {
  const std::string text =
      "NAME free_problem\n"
      "ROWS\n"
      " N obj\n"
      " L a_rather_long_row_name\n"
      "COLUMNS\n"
      " a_rather_long_column_name obj 1e0 a_rather_long_row_name 2.5e-1\n"
      " y a_rather_long_row_name -1\n"
      "RHS\n"
      " a_rather_long_row_name 3\n"
      "BOUNDS\n"
      " UP y 2\n"
      " MI a_rather_long_column_name\n"
      "QUADOBJ\n"
      " y y 4\n"
      "ENDATA\n";
  const Problem p = readQps(writeScratch("free.qps", text));
  EXPECT_EQ(p.name, "free_problem");
  ASSERT_EQ(p.n, 2);
  ASSERT_EQ(p.m, 1);
  EXPECT_EQ(p.q, Eigen::Vector2d(1.0, 0.0));
  EXPECT_EQ(Eigen::MatrixXd(p.A), (Eigen::MatrixXd(1, 2) << 0.25, -1.0).finished());
  EXPECT_EQ(p.u[0], 3.0);
  EXPECT_EQ(p.l[0], -kInf);
  EXPECT_EQ(p.xl, Eigen::Vector2d(-kInf, 0.0));
  EXPECT_EQ(p.xu, Eigen::Vector2d(kInf, 2.0));
  EXPECT_EQ(Eigen::MatrixXd(p.P), (Eigen::Matrix2d() << 0, 0, 0, 4).finished());
}

// -------------------------------------------------------------------------------------------------
// Malformed input.

// A small valid fixed-format file; the bad files replace, insert or drop its lines (numbered from
// 1).
std::vector<std::string> baseLines() {
  return {
      "NAME          TINY",                        // 1
      "ROWS",                                      // 2
      card("N", "COST"),                           // 3
      card("E", "R1"),                             // 4
      card("L", "R2"),                             // 5
      "COLUMNS",                                   // 6
      card("", "X1", "COST", "1.0", "R1", "1.0"),  // 7
      card("", "X1", "R2", "2.0"),                 // 8
      card("", "X2", "R1", "1.0"),                 // 9
      "RHS",                                       // 10
      card("", "RHS", "R1", "1.0", "R2", "4.0"),   // 11
      "BOUNDS",                                    // 12
      card("UP", "BND", "X1", "3.0"),              // 13
      "QUADOBJ",                                   // 14
      card("", "X1", "X1", "2.0"),                 // 15
      card("", "X2", "X1", "1.0"),                 // 16
      "ENDATA",                                    // 17
  };
}

std::string replaced(int line, const std::string& text) {
  auto l = baseLines();
  l[static_cast<std::size_t>(line - 1)] = text;
  return joinLines(l);
}

std::string inserted(int before_line, const std::string& text) {
  auto l = baseLines();
  l.insert(l.begin() + (before_line - 1), text);
  return joinLines(l);
}

void expectParseError(const std::string& name, const std::string& text, int line,
                      const std::string& fragment) {
  const std::string path = writeScratch(name + ".qps", text);
  try {
    (void)readQps(path);
    ADD_FAILURE() << name << ": expected a ParseError";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), path) << name;
    EXPECT_EQ(e.line(), line) << name << ": " << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << name << ": " << e.what();
  }
}

TEST(QpsReaderErrors, BaseFileIsValid) {
  const Problem p = readQps(writeScratch("base.qps", joinLines(baseLines())));
  EXPECT_EQ(p.name, "TINY");
  EXPECT_EQ(p.n, 2);
  EXPECT_EQ(p.m, 2);
  EXPECT_EQ(Eigen::MatrixXd(p.P), (Eigen::Matrix2d() << 2, 1, 0, 0).finished());
  EXPECT_EQ(p.xu, Eigen::Vector2d(3.0, kInf));
  EXPECT_EQ(p.check(), "");
}

TEST(QpsReaderErrors, MissingFile) {
  const std::string path = scratchDir() + "/does_not_exist.qps";
  try {
    (void)readQps(path);
    ADD_FAILURE() << "expected a ParseError";
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)readQps(scratchDir()), ParseError);  // a directory
}

TEST(QpsReaderErrors, Truncated) {
  auto l = baseLines();
  l.pop_back();  // no ENDATA
  expectParseError("truncated", joinLines(l), 16, "expected ENDATA");
  l.resize(8);  // cut inside COLUMNS
  expectParseError("truncated_columns", joinLines(l), 8,
                   "unexpected end of file in section COLUMNS");
  expectParseError("empty", "", 0, "expected ENDATA");
}

TEST(QpsReaderErrors, UnknownSection) {
  expectParseError("unknown_section", replaced(12, "BOUNDZ"), 12, "unknown section 'BOUNDZ'");
  expectParseError("section_twice", inserted(17, "RHS"), 17,
                   "section RHS appears twice (first at line 10)");
  expectParseError("columns_first", replaced(2, "COLUMNS"), 2, "section COLUMNS before ROWS");
}

TEST(QpsReaderErrors, UnparsableNumber) {
  expectParseError("bad_number", replaced(8, card("", "X1", "R2", "2.0x")), 8,
                   "COLUMNS (column 'X1'), row 'R2': expected a number, found '2.0x'");
  expectParseError("bad_bound", replaced(13, card("UP", "BND", "X1", "1.2.3")), 13,
                   "BOUNDS UP, column 'X1': expected a number, found '1.2.3'");
  expectParseError("missing_value", replaced(13, card("UP", "BND", "X1")), 13,
                   "expected a number, found nothing");
  expectParseError("overflow", replaced(15, card("", "X1", "X1", "1e999")), 15,
                   "overflows a double");
}

TEST(QpsReaderErrors, NotFinite) {
  expectParseError("nan", replaced(11, card("", "RHS", "R1", "NaN")), 11,
                   "RHS, row 'R1': expected a finite number, found 'NaN'");
  expectParseError("inf", replaced(9, card("", "X2", "R1", "-inf")), 9,
                   "expected a finite number, found '-inf'");
}

TEST(QpsReaderErrors, UnknownNames) {
  expectParseError("unknown_quad_column", replaced(16, card("", "X3", "X1", "1.0")), 16,
                   "unknown column 'X3' in QUADOBJ (did you mean 'X1'?)");
  expectParseError("unknown_row", replaced(9, card("", "X2", "R3", "1.0")), 9,
                   "unknown row 'R3' in COLUMNS (column 'X2')");
  expectParseError("unknown_rhs_row", replaced(11, card("", "RHS", "R9", "1.0")), 11,
                   "unknown row 'R9' in RHS");
  expectParseError("unknown_bound_column", replaced(13, card("UP", "BND", "Y1", "1.0")), 13,
                   "unknown column 'Y1' in BOUNDS");
}

TEST(QpsReaderErrors, DuplicateEntriesAndNames) {
  expectParseError("duplicate_column_entry", inserted(9, card("", "X1", "R2", "5.0")), 9,
                   "duplicate entry for column 'X1', row 'R2'");
  expectParseError("duplicate_quad_entry", inserted(17, card("", "X1", "X2", "1.0")), 17,
                   "QUADOBJ: duplicate entry ('X1', 'X2') (first at line 16)");
  expectParseError("duplicate_rhs", inserted(12, card("", "RHS", "R2", "5.0")), 12,
                   "RHS: duplicate entry for row 'R2' (first at line 11)");
  expectParseError("duplicate_row", inserted(6, card("G", "R1")), 6,
                   "duplicate row name 'R1' (first at line 4)");
  expectParseError("column_again", inserted(10, card("", "X1", "R1", "5.0")), 10,
                   "column 'X1' appears again after other columns (first at line 7)");
}

TEST(QpsReaderErrors, UnsupportedBoundsAndRows) {
  expectParseError("binary", replaced(13, card("BV", "BND", "X1")), 13,
                   "integer bounds are not supported");
  expectParseError("integer", replaced(13, card("UI", "BND", "X1", "4")), 13,
                   "integer bounds are not supported");
  expectParseError("marker", inserted(9, card("", "MARKER", "'MARKER'", "", "'INTORG'")), 9,
                   "integer variables (MARKER lines) are not supported");
  expectParseError("bound_type", replaced(13, card("XX", "BND", "X1", "4")), 13,
                   "unknown bound type 'XX'");
  expectParseError("row_type", replaced(5, card("Q", "R2")), 5,
                   "unknown row type 'Q' (expected N, E, L or G)");
}

TEST(QpsReaderErrors, StructureErrors) {
  expectParseError("no_objective", replaced(3, card("G", "COST")), 2, "ROWS has no N row");
  expectParseError("data_before_section", inserted(1, card("N", "COST")), 1,
                   "data line before any section");
  expectParseError("data_in_name", inserted(2, card("N", "COST")), 2,
                   "data line in the NAME section");
  expectParseError(
      "fields_free", replaced(9, " X2 R1 1.0 R2"), 9,
      "COLUMNS: expected 3 or 5 fields (column, row, value[, row, value]), found 4 fields");
  expectParseError("header_text", replaced(10, "RHS extra"), 10,
                   "unexpected text 'extra' after section name RHS");
}

TEST(QpsReaderErrors, CorruptedFilesNeverCrash) {
  // Every truncation of a fixed-format and of a free-format file, and seeded random byte edits:
  // each read either returns a problem or throws ParseError (nothing else), and a truncated file is
  // never accepted.
  for (const std::string& original :
       {readText(localData("HS118.SIF")), toFreeFormat(readText(localData("QPTEST.SIF")))}) {
    const std::size_t endata = original.rfind("ENDATA");
    ASSERT_NE(endata, std::string::npos);
    for (std::size_t cut = 0; cut < original.size(); cut += 7) {
      const std::string path = writeScratch("cut.qps", original.substr(0, cut));
      if (cut <= endata) {
        EXPECT_THROW((void)readQps(path), ParseError) << "cut at byte " << cut;
      }
    }
    std::mt19937 rng(12345);
    const std::string alphabet = " \t\n*-+.eE0123456789NaXRC'$";
    int parsed = 0;
    int rejected = 0;
    for (int trial = 0; trial < 600; ++trial) {
      std::string text = original;
      const int edits = 1 + static_cast<int>(rng() % 3);
      for (int e = 0; e < edits; ++e) {
        text[rng() % text.size()] = alphabet[rng() % alphabet.size()];
      }
      const std::string path = writeScratch("mutated.qps", text);
      try {
        const Problem p = readQps(path);
        (void)p.check();
        ++parsed;
      } catch (const ParseError&) {
        ++rejected;
      } catch (const std::exception& e) {
        ADD_FAILURE() << "trial " << trial << ": unexpected exception " << e.what();
      }
    }
    EXPECT_GT(rejected, 0);
    EXPECT_GT(parsed, 0);  // edits inside comments or values keep the file valid
  }
}

// -------------------------------------------------------------------------------------------------
// The 80 shared files (developer machines and CI only).

TEST(QpsReader, AllSharedFilesMatchCsv) {
  const std::string dir = sharedDataDir();
  if (!fs::is_directory(dir))
    GTEST_SKIP() << dir << " not found (the shared data set is not on user machines; set LOCOMAN_SHARED_DATA to its data folder)";
  const auto rows = readCsv(dir + "/maros_meszaros_shared.csv");
  EXPECT_EQ(rows.size(), 80u);
  double total = 0.0;
  double slowest = 0.0;
  std::string slowest_name;
  for (const CsvRow& r : rows) {
    SCOPED_TRACE(r.name);
    const auto t0 = std::chrono::steady_clock::now();
    const Problem p = readQps(dir + "/" + r.file);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    total += seconds;
    if (seconds > slowest) {
      slowest = seconds;
      slowest_name = r.name;
    }
    expectMatchesCsv(p, r);
    EXPECT_EQ(p.check(), "");
    EXPECT_TRUE(p.hasBox());
  }
  std::cout << "[ timing   ] parsed " << rows.size() << " shared QPS files in " << total * 1e3
            << " ms (slowest " << slowest_name << ": " << slowest * 1e3 << " ms)\n";
  RecordProperty("total_parse_ms", std::to_string(total * 1e3));
}

}  // namespace
}  // namespace locoman::qp
