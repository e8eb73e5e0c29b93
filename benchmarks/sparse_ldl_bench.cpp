// One refactorisation and one solve of ipm's KKT matrix [P + D_x, A'; A, -D_y] (quasi-definite values on the pattern
// ipm builds) for the Maros-Meszaros problems of a folder ($LOCOMAN_MM_DIR, default data/maros_meszaros): locoman's
// SparseLdl (the kernel analyse() picks) against SuiteSparse LDL, the kernel of the earlier ipm and the algorithm of
// PIQP's sparse LDL', on the same matrix with the same AMD ordering in the same loop. Counters: median_us / p99_us
// (SparseLdl factor + solve), ldl_median_us, ratio_to_ldl, supernodal (1 if that kernel was chosen), flops (multiply-adds
// of one factorisation).
#include <benchmark/benchmark.h>

#include <suitesparse/amd.h>
extern "C" {  // ldl.h has no C++ guards
#include <suitesparse/ldl.h>
}

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_stats.hpp"
#include "locoman/qp/qps_reader.hpp"
#include "qp/sparse_ldl.hpp"

namespace {

namespace qp = locoman::qp;
using locoman::bench::LatencyRecorder;

struct Kkt {
  int n = 0;
  std::vector<int> Ap, Ai;  // upper triangle, rows ascending, diagonal last
  std::vector<double> Ax;
  std::vector<signed char> sign;
};

// The pattern of ipm's KKT (P's upper triangle and A' above the diagonal) with diagonally dominant values of the
// quasi-definite signs.
Kkt makeKkt(const qp::Problem& p) {
  Kkt k;
  k.n = p.n + p.m;
  std::vector<std::vector<std::pair<int, double>>> cols(k.n);
  for (int j = 0; j < p.n; ++j) {
    for (qp::SparseMatrix::InnerIterator it(p.P, j); it; ++it) {
      if (it.row() != j) cols[j].emplace_back(static_cast<int>(it.row()), it.value());
    }
    for (qp::SparseMatrix::InnerIterator it(p.A, j); it; ++it) cols[p.n + it.row()].emplace_back(j, it.value());
  }
  std::vector<double> offdiag(k.n, 0.0);
  k.Ap.assign(k.n + 1, 0);
  for (int j = 0; j < k.n; ++j) {
    std::sort(cols[j].begin(), cols[j].end());
    for (const auto& [i, v] : cols[j]) {
      k.Ai.push_back(i);
      k.Ax.push_back(v);
      offdiag[i] += std::abs(v);
      offdiag[j] += std::abs(v);
    }
    k.Ai.push_back(j);
    k.Ax.push_back(0.0);
    k.Ap[j + 1] = static_cast<int>(k.Ai.size());
  }
  k.sign.assign(k.n, 1);
  for (int j = 0; j < k.n; ++j) {
    if (j >= p.n) k.sign[j] = -1;
    k.Ax[k.Ap[j + 1] - 1] = k.sign[j] * (1.0 + offdiag[j]);
  }
  return k;
}

// SuiteSparse LDL on the AMD-permuted upper triangle, as the earlier ipm called it.
struct Ldl {
  int n = 0;
  std::vector<int> perm, Bp, Bi, Lp, parent, lnz, flag, pattern, Li;
  std::vector<double> Bx, D, Y, Lx, x;
  bool setup(const Kkt& k) {
    n = k.n;
    perm.assign(n, 0);
    double control[AMD_CONTROL], info[AMD_INFO];
    amd_defaults(control);
    if (amd_order(n, k.Ap.data(), k.Ai.data(), perm.data(), control, info) < AMD_OK) return false;
    std::vector<int> ip(n);
    for (int t = 0; t < n; ++t) ip[perm[t]] = t;
    std::vector<std::vector<std::pair<int, double>>> cols(n);
    for (int j = 0; j < n; ++j) {
      for (int q = k.Ap[j]; q < k.Ap[j + 1]; ++q) {
        const int a = ip[k.Ai[q]], b = ip[j];
        cols[std::max(a, b)].emplace_back(std::min(a, b), k.Ax[q]);
      }
    }
    Bp.assign(n + 1, 0);
    for (int j = 0; j < n; ++j) {
      std::sort(cols[j].begin(), cols[j].end());
      for (const auto& [i, v] : cols[j]) {
        Bi.push_back(i);
        Bx.push_back(v);
      }
      Bp[j + 1] = static_cast<int>(Bi.size());
    }
    Lp.assign(n + 1, 0);
    parent.assign(n, 0);
    lnz.assign(n, 0);
    flag.assign(n, 0);
    pattern.assign(n, 0);
    D.assign(n, 0.0);
    Y.assign(n, 0.0);
    x.assign(n, 1.0);
    ldl_symbolic(n, Bp.data(), Bi.data(), Lp.data(), parent.data(), lnz.data(), flag.data(), nullptr, nullptr);
    Li.assign(std::max(1, Lp[n]), 0);
    Lx.assign(std::max(1, Lp[n]), 0.0);
    return true;
  }
  bool factorSolve() {
    const int rank = ldl_numeric(n, Bp.data(), Bi.data(), Bx.data(), Lp.data(), parent.data(), lnz.data(), Li.data(),
                                 Lx.data(), D.data(), Y.data(), pattern.data(), flag.data(), nullptr, nullptr);
    ldl_lsolve(n, x.data(), Lp.data(), Li.data(), Lx.data());
    ldl_dsolve(n, x.data(), D.data());
    ldl_ltsolve(n, x.data(), Lp.data(), Li.data(), Lx.data());
    return rank == n;
  }
};

void BM_KktFactorSolve(benchmark::State& state, const std::string& file) {
  const qp::Problem p = qp::readQps(file);
  const Kkt k = makeKkt(p);
  qp::SparseLdl ldl;
  Ldl reference;
  if (!ldl.analyse(k.n, k.Ap.data(), k.Ai.data(), k.sign.data()) || !reference.setup(k)) {
    state.SkipWithError("analysis failed");
    return;
  }
  std::vector<double> x(k.n, 1.0);
  LatencyRecorder rec, ref;
  int failures = 0;
  for (auto _ : state) {
    rec.start();
    const bool ok = ldl.factor(k.Ax.data());
    ldl.solve(x.data());
    rec.stop();
    ref.start();
    const bool ref_ok = reference.factorSolve();
    ref.stop();
    if (!ok || !ref_ok) ++failures;
    std::fill(x.begin(), x.end(), 1.0);
    std::fill(reference.x.begin(), reference.x.end(), 1.0);
  }
  const double median = rec.median(), ref_median = ref.median();
  rec.report(state);
  ref.report(state, "ldl_");
  state.counters["ratio_to_ldl"] = ref_median > 0.0 ? median / ref_median : 0.0;
  state.counters["supernodal"] = ldl.kernel() == qp::SparseLdl::Kernel::kSupernodal ? 1 : 0;
  state.counters["flops"] = ldl.flops();
  state.counters["failures"] = failures;
}

}  // namespace

int main(int argc, char** argv) {
  const char* dir = std::getenv("LOCOMAN_MM_DIR");
  const std::string folder = dir != nullptr ? dir : std::string(LOCOMAN_SOURCE_DIR) + "/data/maros_meszaros";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(folder)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".SIF" || ext == ".QPS") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    benchmark::RegisterBenchmark(("BM_KktFactorSolve/" + f.stem().string()).c_str(), BM_KktFactorSolve, f.string())
        ->MinTime(0.2);
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
