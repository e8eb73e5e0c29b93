// Every back-end, reached by name through the registry, on the same problems: agreement with Ipopt on random QPs,
// and the Maros-Meszaros problems shipped in data/ against their published optimal objectives.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>

#include "locoman/qp/qps_reader.hpp"
#include "locoman/qp/solver.hpp"
#include "qp_problems.hpp"
#include "random_qp.hpp"
#include "test_paths.hpp"

namespace locoman::qp {
namespace {

using testing::QpShape;

Settings tolerance(double eps) {
  Settings s;
  s.eps_abs = s.eps_rel = s.eps_gap_abs = s.eps_gap_rel = eps;
  s.max_iterations = 500;
  return s;
}

double solveWith(const std::string& name, const Problem& p, const Settings& s, Status* status) {
  auto solver = makeSolver(name);
  EXPECT_EQ(solver->name(), name);
  *status = solver->setup(p, s);
  if (*status != Status::kInvalidInput) *status = solver->solve(p);
  return solver->info().objective;
}

TEST(Registry, KnowsEveryBackEndAndRejectsOthers) {
  for (auto name : solverNames()) EXPECT_EQ(makeSolver(name)->name(), name);
  try {
    (void)makeSolver("osqp");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown QP solver 'osqp' (known: ipm, active_set, ipopt, nlopt)"),
              std::string::npos);
  }
}

TEST(Agreement, IpmAndActiveSetAgreeWithIpoptOnRandomQps) {
  const QpShape shapes[] = {QpShape::kGeneral, QpShape::kEqualityOnly, QpShape::kBoxOnly, QpShape::kDegenerate,
                            QpShape::kRankDeficientP, QpShape::kLinear};
  int compared = 0;
  for (QpShape shape : shapes) {
    for (unsigned seed = 100; seed < 106; ++seed) {
      const Problem p = testing::randomQp(shape, 25, 15, seed);
      Status si, s;
      const double ref = solveWith("ipopt", p, tolerance(1e-9), &si);
      ASSERT_EQ(si, Status::kSolved) << "ipopt, seed " << seed;
      for (const char* name : {"ipm", "active_set"}) {
        if (shape == QpShape::kLinear && std::string(name) == "active_set") continue;  // needs curvature or proximal
        const double obj = solveWith(name, p, tolerance(1e-9), &s);
        ASSERT_EQ(s, Status::kSolved) << name << " seed " << seed;
        EXPECT_NEAR(obj, ref, 1e-6 * std::max(1.0, std::abs(ref))) << name << " seed " << seed;
        ++compared;
      }
    }
  }
  EXPECT_GE(compared, 60);
}

// The IS-MPC QP of the benchmarks (iCub, C = 100 and 200): the online solvers agree with Ipopt, and the ZMP,
// kinematic and stability rows hold at the returned point.
TEST(Agreement, IsmpcQpAgreesWithIpopt) {
  for (int C : {100, 200}) {
    auto mpc = bench::makeIsmpcQp(C);
    const Problem& p = mpc.problem.problem();
    Settings s = tolerance(1e-9);
    s.max_iterations = 2000;
    Status si;
    const double ref = solveWith("ipopt", p, s, &si);
    ASSERT_EQ(si, Status::kSolved) << C;
    for (const char* name : {"ipm", "active_set"}) {
      auto solver = makeSolver(name);
      ASSERT_EQ(solver->setup(p, s), Status::kSolved);
      ASSERT_EQ(solver->solve(p), Status::kSolved) << name << " C " << C;
      EXPECT_NEAR(solver->info().objective, ref, 1e-6 * std::abs(ref)) << name << " C " << C;
      const KktResiduals r = kktResiduals(p, solver->x(), solver->y(), solver->w());
      EXPECT_LT(r.primal, 1e-7) << name;
      EXPECT_LT(r.dual, 1e-6 * (1.0 + r.scale_dual)) << name;
    }
  }
}

std::map<std::string, double> references() {
  std::map<std::string, double> out;
  std::ifstream f(testing::sourcePath("data/maros_meszaros/maros_meszaros.csv"));
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::vector<std::string> cells;
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    if (cells.size() > 7) out[cells[0]] = std::stod(cells[7]);
  }
  return out;
}

TEST(MarosMeszaros, IpmMatchesThePublishedObjectives) {
  const auto ref = references();
  ASSERT_GE(ref.size(), 15u);
  for (const auto& [name, value] : ref) {
    const Problem p = readQps(testing::sourcePath("data/maros_meszaros/" + name + ".SIF"));
    Status s;
    const double obj = solveWith("ipm", p, tolerance(1e-6), &s);
    EXPECT_EQ(s, Status::kSolved) << name;
    EXPECT_NEAR(obj, value, 1e-6 * std::max(1.0, std::abs(value))) << name;
  }
}

TEST(MarosMeszaros, SmallProblemsWithEveryBackEnd) {
  const auto ref = references();
  for (const char* name : {"HS21", "HS35MOD", "HS51", "HS52", "HS118", "QPTEST", "ZECEVIC2", "GENHS28", "QAFIRO"}) {
    const Problem p = readQps(testing::sourcePath(std::string("data/maros_meszaros/") + name + ".SIF"));
    const double value = ref.at(name);
    for (const char* solver : {"active_set", "ipopt", "nlopt"}) {
      Status s;
      const double obj = solveWith(solver, p, tolerance(1e-8), &s);
      EXPECT_TRUE(s == Status::kSolved) << solver << " " << name << ": " << toString(s);
      EXPECT_NEAR(obj, value, 1e-5 * std::max(1.0, std::abs(value))) << solver << " " << name;
    }
  }
}

}  // namespace
}  // namespace locoman::qp
