#include "qp/sparse_ldl.hpp"

#include <suitesparse/amd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numeric>

namespace locoman::qp {

namespace {

using MatMap = Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
using ConstMatMap = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
using VecMap = Eigen::Map<Eigen::VectorXd>;

// Relaxed supernodes (the amalgamation rule of CHOLMOD's defaults): a child is merged into its parent when the merged
// supernode has at most kRelax0 columns, or at most kRelax1 / kRelax2 columns and a fraction of explicit zeros below
// kZeros0 / kZeros1, or any size and a fraction below kZeros2.
constexpr int kRelax0 = 4, kRelax1 = 16, kRelax2 = 48;
constexpr double kZeros0 = 0.8, kZeros1 = 0.1, kZeros2 = 0.05;
// The supernodal kernel is chosen where a factorisation costs at least this many multiply-adds per factor entry
// (dense blocks large enough for dense kernels to pay) and the updates between supernodes have a mean width of at
// least kMinUpdateWidth columns.
constexpr double kSupernodalFlopsPerEntry = 30.0;
constexpr double kMinUpdateWidth = 2.0;
// Updates whose multiply-adds stay below this are done by plain loops (no dense product call).
constexpr long kSmallUpdate = 256;
// Panel factorisation block width; dense products are tiled so that Eigen's packing buffers stay on the stack.
constexpr int kPanelBlock = 32;
constexpr long kTileEntries = 8192;

// C -= A B' (A: r x k, B: c x k), in tiles of at most kTileEntries per operand, so that Eigen's packed blocks stay
// below its stack-allocation limit (no heap allocation in the numeric phase).
template <class CMat, class AMat, class BMat>
void subtractProductNT(CMat&& C, const AMat& A, const BMat& B) {
  const Eigen::Index r = A.rows(), c = B.rows(), k = A.cols();
  if (r == 0 || c == 0 || k == 0) return;
  const Eigen::Index kt = std::min<Eigen::Index>(k, 64);
  const Eigen::Index rt = std::max<Eigen::Index>(1, kTileEntries / kt);
  const Eigen::Index ct = rt;
  for (Eigen::Index k0 = 0; k0 < k; k0 += kt) {
    const Eigen::Index kb = std::min(kt, k - k0);
    for (Eigen::Index c0 = 0; c0 < c; c0 += ct) {
      const Eigen::Index cb = std::min(ct, c - c0);
      for (Eigen::Index r0 = 0; r0 < r; r0 += rt) {
        const Eigen::Index rb = std::min(rt, r - r0);
        C.block(r0, c0, rb, cb).noalias() -= A.block(r0, k0, rb, kb) * B.block(c0, k0, cb, kb).transpose();
      }
    }
  }
}

}  // namespace

bool SparseLdl::analyse(int n, const int* Ap, const int* Ai, const signed char* sign, Kernel kernel) {
  n_ = n;
  flops_ = 0.0;
  lnz_ = 0;
  kx_loaded_ = false;
  if (n < 0 || (n > 0 && (Ap == nullptr || Ai == nullptr || sign == nullptr)) || (n > 0 && Ap[0] != 0)) return false;
  for (int j = 0; j < n; ++j) {
    if (Ap[j + 1] <= Ap[j] || Ai[Ap[j + 1] - 1] != j) return false;  // the diagonal last
    for (int p = Ap[j]; p < Ap[j + 1]; ++p) {
      if (Ai[p] < 0 || Ai[p] > j || (p > Ap[j] && Ai[p] <= Ai[p - 1])) return false;
    }
  }
  const int nnz = n > 0 ? Ap[n] : 0;

  // AMD, then a postorder of the elimination tree of the AMD-permuted matrix.
  std::vector<int> amd(n);
  if (n > 0) {
    double control[AMD_CONTROL], info[AMD_INFO];
    amd_defaults(control);
    const int rc = amd_order(n, Ap, Ai, amd.data(), control, info);
    if (rc != AMD_OK && rc != AMD_OK_BUT_JUMBLED) return false;
  }
  // Permuted upper triangle of a given ordering: column starts, rows ascending, source entries. The entries are
  // bucketed by permuted row first, then moved to their columns row by row (two counting sorts, no comparison sort).
  // Only the elimination tree needed (sorted false): the rows of each column in any order, one counting sort.
  std::vector<int> cp, ci, csrc, rp, rc, rsrc;
  auto permuteUpper = [&](const std::vector<int>& perm, bool sorted) {
    std::vector<int> ip(n);
    for (int k = 0; k < n; ++k) ip[perm[k]] = k;
    if (!sorted) {
      cp.assign(n + 1, 0);
      for (int j = 0; j < n; ++j) {
        for (int p = Ap[j]; p < Ap[j + 1]; ++p) ++cp[std::max(ip[Ai[p]], ip[j]) + 1];
      }
      for (int k = 0; k < n; ++k) cp[k + 1] += cp[k];
      ci.assign(nnz, 0);
      std::vector<int> next(cp.begin(), cp.end() - 1);
      for (int j = 0; j < n; ++j) {
        for (int p = Ap[j]; p < Ap[j + 1]; ++p) {
          const int a = ip[Ai[p]], b = ip[j];
          ci[next[std::max(a, b)]++] = std::min(a, b);
        }
      }
      return;
    }
    rp.assign(n + 1, 0);
    cp.assign(n + 1, 0);
    for (int j = 0; j < n; ++j) {
      for (int p = Ap[j]; p < Ap[j + 1]; ++p) {
        const int a = ip[Ai[p]], b = ip[j];
        ++rp[std::min(a, b) + 1];
        ++cp[std::max(a, b) + 1];
      }
    }
    for (int k = 0; k < n; ++k) {
      rp[k + 1] += rp[k];
      cp[k + 1] += cp[k];
    }
    rc.assign(nnz, 0);
    rsrc.assign(nnz, 0);
    {
      std::vector<int> next(rp.begin(), rp.end() - 1);
      for (int j = 0; j < n; ++j) {
        for (int p = Ap[j]; p < Ap[j + 1]; ++p) {
          const int a = ip[Ai[p]], b = ip[j];
          const int q = next[std::min(a, b)]++;
          rc[q] = std::max(a, b);
          rsrc[q] = p;
        }
      }
    }
    ci.assign(nnz, 0);
    csrc.assign(nnz, 0);
    std::vector<int> next(cp.begin(), cp.end() - 1);
    for (int r = 0; r < n; ++r) {
      for (int q = rp[r]; q < rp[r + 1]; ++q) {
        const int t = next[rc[q]]++;
        ci[t] = r;
        csrc[t] = rsrc[q];
      }
    }
  };
  // Elimination tree (Liu's algorithm with path compression) of the upper pattern (cp, ci).
  std::vector<int> parent(n), ancestor(n);
  auto etree = [&]() {
    for (int j = 0; j < n; ++j) {
      parent[j] = -1;
      ancestor[j] = -1;
      for (int q = cp[j]; q < cp[j + 1]; ++q) {
        for (int r = ci[q]; r != -1 && r < j;) {
          const int next = ancestor[r];
          ancestor[r] = j;
          if (next == -1) {
            parent[r] = j;
            break;
          }
          r = next;
        }
      }
    }
  };
  permuteUpper(amd, false);  // the tree is the same for any order of the rows within a column
  etree();
  {
    // Postorder (children in increasing order), iterative depth-first search.
    std::vector<int> head(n, -1), next(n, -1), stack, post;
    for (int j = n - 1; j >= 0; --j) {
      if (parent[j] != -1) {
        next[j] = head[parent[j]];
        head[parent[j]] = j;
      }
    }
    post.reserve(n);
    for (int root = 0; root < n; ++root) {
      if (parent[root] != -1) continue;
      stack.push_back(root);
      while (!stack.empty()) {
        const int j = stack.back();
        if (head[j] != -1) {
          const int c = head[j];
          head[j] = next[c];
          stack.push_back(c);
        } else {
          stack.pop_back();
          post.push_back(j);
        }
      }
    }
    perm_.resize(n);
    for (int k = 0; k < n; ++k) perm_[k] = amd[post[k]];
  }
  permuteUpper(perm_, true);
  etree();
  sign_.resize(n);
  for (int k = 0; k < n; ++k) sign_[k] = sign[perm_[k]];

  // Structure of L by columns (rows ascending): row k of L is the set of nodes reached from the entries of column k
  // of the upper triangle walking up the elimination tree (as LDL's symbolic phase). Two passes: counts, then rows.
  std::vector<int> count(n, 0), flag(n, -1);
  auto walk = [&](auto&& visit) {
    std::fill(flag.begin(), flag.end(), -1);
    for (int k = 0; k < n; ++k) {
      flag[k] = k;
      for (int q = cp[k]; q < cp[k + 1]; ++q) {
        for (int i = ci[q]; flag[i] != k; i = parent[i]) {
          visit(i, k);
          flag[i] = k;
        }
      }
    }
  };
  walk([&](int i, int) { ++count[i]; });
  Lp_.assign(n + 1, 0);
  for (int j = 0; j < n; ++j) Lp_[j + 1] = Lp_[j] + count[j];
  lnz_ = Lp_[n];
  for (int j = 0; j < n; ++j) flops_ += static_cast<double>(count[j]) * count[j];
  Li_.assign(std::max<long>(1, lnz_), 0);
  {
    std::vector<int> next(Lp_.begin(), Lp_.end() - 1);
    walk([&](int i, int k) { Li_[next[i]++] = k; });
  }

  const bool automatic = kernel == Kernel::kAuto;
  if (automatic) {
    kernel = lnz_ > 0 && flops_ >= kSupernodalFlopsPerEntry * static_cast<double>(lnz_) ? Kernel::kSupernodal
                                                                                       : Kernel::kSimplicial;
  }
  kernel_ = kernel;
  D_.assign(n, 0.0);
  Dinv_.assign(n, 0.0);
  y_.assign(n, 0.0);
  xp_.assign(n, 0.0);
  dest_.assign(nnz, 0);

  auto buildSimplicial = [&]() {
    kernel_ = Kernel::kSimplicial;
    Kp_ = cp;
    Ki_ = ci;
    for (int q = 0; q < nnz; ++q) dest_[csrc[q]] = q;
    Kx_.assign(nnz, 0.0);
    Lx_.assign(Li_.size(), 0.0);
    // Row patterns of L (columns ascending) and the slot of each entry in its column.
    Rp_.assign(n + 1, 0);
    for (long p = 0; p < lnz_; ++p) ++Rp_[Li_[p] + 1];
    for (int k = 0; k < n; ++k) Rp_[k + 1] += Rp_[k];
    Rcol_.assign(std::max<long>(1, lnz_), 0);
    Rslot_.assign(std::max<long>(1, lnz_), 0);
    std::vector<int> next(Rp_.begin(), Rp_.end() - 1);
    for (int j = 0; j < n; ++j) {
      for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) {
        const int t = next[Li_[p]]++;
        Rcol_[t] = j;
        Rslot_[t] = p;
      }
    }
    sup_first_.assign(1, 0);
  };
  if (kernel_ == Kernel::kSimplicial) {
    buildSimplicial();
    return true;
  }

  // Supernodal. Fundamental supernodes: j + 1 continues j's when it is j's parent and column j's structure is
  // {j + 1} plus column j + 1's.
  std::vector<int> fund_first;
  for (int j = 0; j < n; ++j) {
    if (j == 0 || !(parent[j - 1] == j && count[j - 1] == count[j] + 1)) fund_first.push_back(j);
  }
  fund_first.push_back(n);
  const int nf = static_cast<int>(fund_first.size()) - 1;
  // Relaxed amalgamation, from the last supernode backwards: merge f into the group that starts at f + 1 when the
  // parent of f's last column is that group's first column.
  std::vector<int> group_last(nf);     // for the group starting at f: its last fundamental supernode
  std::vector<double> group_nnz(nf);   // actual entries (lower, with the diagonal) of the group
  std::vector<char> starts(nf, 1);
  auto trapezoid = [](double w, double h) { return w * h - w * (w - 1) / 2; };
  for (int f = nf - 1; f >= 0; --f) {
    const int w = fund_first[f + 1] - fund_first[f];
    const int last_col = fund_first[f + 1] - 1;
    group_last[f] = f;
    group_nnz[f] = trapezoid(w, w + count[last_col]);
    if (f + 1 >= nf || parent[last_col] != fund_first[f + 1]) continue;
    const int top = group_last[f + 1];
    const int gw = fund_first[top + 1] - fund_first[f];
    const int gh = gw + count[fund_first[top + 1] - 1];
    const double storage = trapezoid(gw, gh);
    const double zeros = (storage - group_nnz[f] - group_nnz[f + 1]) / storage;
    if (gw <= kRelax0 || (gw <= kRelax1 && zeros < kZeros0) || (gw <= kRelax2 && zeros < kZeros1) ||
        zeros < kZeros2) {
      starts[f + 1] = 0;
      group_last[f] = top;
      group_nnz[f] += group_nnz[f + 1];
    }
  }
  sup_first_.clear();
  std::vector<int> sup_top;  // last fundamental supernode of each supernode
  for (int f = 0; f < nf;) {
    sup_first_.push_back(fund_first[f]);
    const int top = group_last[f];
    sup_top.push_back(top);
    f = top + 1;
  }
  sup_first_.push_back(n);
  const int ns = static_cast<int>(sup_first_.size()) - 1;
  std::vector<int> col2sup(n);
  for (int s = 0; s < ns; ++s) {
    for (int j = sup_first_[s]; j < sup_first_[s + 1]; ++j) col2sup[j] = s;
  }
  // Row lists: the supernode's columns, then the rows below of its last column.
  sup_rp_.assign(ns + 1, 0);
  for (int s = 0; s < ns; ++s) {
    const int last = sup_first_[s + 1] - 1;
    sup_rp_[s + 1] = sup_rp_[s] + (sup_first_[s + 1] - sup_first_[s]) + count[last];
  }
  sup_rows_.assign(sup_rp_[ns], 0);
  sup_off_.assign(ns + 1, 0);
  for (int s = 0; s < ns; ++s) {
    int t = sup_rp_[s];
    for (int j = sup_first_[s]; j < sup_first_[s + 1]; ++j) sup_rows_[t++] = j;
    const int last = sup_first_[s + 1] - 1;
    for (int p = Lp_[last]; p < Lp_[last + 1]; ++p) sup_rows_[t++] = Li_[p];
    const long w = sup_first_[s + 1] - sup_first_[s], h = sup_rp_[s + 1] - sup_rp_[s];
    sup_off_[s + 1] = sup_off_[s] + w * h;
  }
  Sx_.assign(std::max<long>(1, sup_off_[ns]), 0.0);
  // Input entry (row r >= column c in the permuted lower triangle) -> its place in the panel of c's supernode.
  for (int j = 0; j < n; ++j) {
    for (int q = cp[j]; q < cp[j + 1]; ++q) {
      const int c = ci[q], r = j;  // upper (c, j) = lower (j, c)
      const int s = col2sup[c];
      const int* rows = sup_rows_.data() + sup_rp_[s];
      const int h = sup_rp_[s + 1] - sup_rp_[s];
      const int lr = static_cast<int>(std::lower_bound(rows, rows + h, r) - rows);
      dest_[csrc[q]] = static_cast<int>(sup_off_[s] + static_cast<long>(c - sup_first_[s]) * h + lr);
    }
  }
  // Update schedule: the rows below descendant d's columns, grouped by the supernode they fall in.
  std::vector<int> cnt(ns + 1, 0);
  long max_w = 1, max_c = 1, max_h = 1;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> next;
    if (pass == 1) {
      upd_p_.assign(ns + 1, 0);
      for (int s = 0; s < ns; ++s) upd_p_[s + 1] = upd_p_[s] + cnt[s];
      upd_d_.assign(upd_p_[ns], 0);
      upd_lo_.assign(upd_p_[ns], 0);
      upd_hi_.assign(upd_p_[ns], 0);
      next.assign(upd_p_.begin(), upd_p_.end() - 1);
    }
    for (int d = 0; d < ns; ++d) {
      const int* rows = sup_rows_.data() + sup_rp_[d];
      const int h = sup_rp_[d + 1] - sup_rp_[d], w = sup_first_[d + 1] - sup_first_[d];
      max_h = std::max<long>(max_h, h);
      for (int t = w; t < h;) {
        const int s = col2sup[rows[t]];
        const int lo = t;
        while (t < h && rows[t] < sup_first_[s + 1]) ++t;
        if (pass == 0) {
          ++cnt[s];
          max_w = std::max<long>(max_w, static_cast<long>(h - lo) * w);
          max_c = std::max<long>(max_c, static_cast<long>(h - lo) * (t - lo));
        } else {
          const int u = next[s]++;
          upd_d_[u] = d;
          upd_lo_[u] = lo;
          upd_hi_[u] = t;
        }
      }
    }
  }
  for (int s = 0; s < ns; ++s) {
    const long w = sup_first_[s + 1] - sup_first_[s];
    max_w = std::max(max_w, std::min<long>(w, kPanelBlock) * w);
  }
  if (automatic && upd_p_[ns] > 0) {
    // The dense products pay only where the descendants are wide: with updates of mean width below
    // kMinUpdateWidth (weighted by their size) they are scattered rank-1 updates, slower than the
    // simplicial kernel (PRIMAL1, PRIMAL3: width 1).
    double scatter = 0.0, products = 0.0;
    for (int u = 0; u < upd_p_[ns]; ++u) {
      const int d = upd_d_[u];
      const double wd = sup_first_[d + 1] - sup_first_[d];
      const double r12 = sup_rp_[d + 1] - sup_rp_[d] - upd_lo_[u], r1 = upd_hi_[u] - upd_lo_[u];
      scatter += r12 * r1;
      products += wd * r12 * r1;
    }
    if (products < kMinUpdateWidth * scatter) {
      for (auto* v : {&sup_rp_, &sup_rows_, &upd_p_, &upd_d_, &upd_lo_, &upd_hi_}) std::vector<int>().swap(*v);
      std::vector<long>().swap(sup_off_);
      std::vector<double>().swap(Sx_);
      buildSimplicial();
      return true;
    }
  }
  work_.assign(std::max(max_w, max_h), 0.0);
  work2_.assign(std::max(max_c, max_h), 0.0);
  rel_.assign(n, 0);
  // The column structure is no longer needed.
  std::vector<int>().swap(Li_);
  return true;
}


bool SparseLdl::factor(const double* Ax, const int* changed, int num_changed) noexcept {
  return kernel_ == Kernel::kSimplicial ? factorSimplicial(Ax, changed, num_changed) : factorSupernodal(Ax);
}

void SparseLdl::solve(double* x) noexcept {
  if (n_ == 0) return;
  double* y = xp_.data();
  for (int k = 0; k < n_; ++k) y[k] = x[perm_[k]];
  if (kernel_ == Kernel::kSimplicial) {
    solveSimplicial(y, x);  // writes the permuted-back solution into x in its last pass
  } else {
    solveSupernodal(y);
    for (int k = 0; k < n_; ++k) x[perm_[k]] = y[k];
  }
}

// Up-looking: row k of L is the solution of the triangular system L(0:k, 0:k) D l = K(0:k, k), computed over its
// precomputed pattern in increasing column order (a topological order: L(i, j) != 0 implies j < i).
bool SparseLdl::factorSimplicial(const double* Ax, const int* changed, int num_changed) noexcept {
  const int n = n_;
  const int nnz = n > 0 ? Kp_[n] : 0;
  if (changed != nullptr && kx_loaded_) {
    for (int c = 0; c < num_changed; ++c) Kx_[dest_[changed[c]]] = Ax[changed[c]];
  } else {
    for (int p = 0; p < nnz; ++p) Kx_[dest_[p]] = Ax[p];  // a permutation of the entries (no duplicates)
    kx_loaded_ = true;
  }
  double* y = y_.data();  // zero between rows: every entry scattered into it is cleared when used
  double* Lx = Lx_.data();
  const int* rows = Li_.data();
  for (int k = 0; k < n; ++k) {
    const int q_end = Kp_[k + 1] - 1;  // the diagonal is last
    for (int q = Kp_[k]; q < q_end; ++q) y[Ki_[q]] = Kx_[q];
    double d = Kx_[q_end];
    for (int t = Rp_[k]; t < Rp_[k + 1]; ++t) {
      const int i = Rcol_[t];
      const int slot = Rslot_[t];
      const double yi = y[i];
      y[i] = 0.0;
      for (int p = Lp_[i]; p < slot; ++p) y[rows[p]] -= Lx[p] * yi;
      const double l = yi / D_[i];  // (yi * Dinv_[i] took QADLITTL from 12 to 200 iterations at 1e-8)
      d -= l * yi;
      Lx[slot] = l;
    }
    if (!pivotOk(k, d)) return false;
    D_[k] = d;
    Dinv_[k] = 1.0 / d;
  }
  return true;
}

void SparseLdl::solveSimplicial(double* x, double* out) const noexcept {
  const int n = n_;
  const int* Li = Li_.data();
  const double* Lx = Lx_.data();
  for (int j = 0; j < n; ++j) {
    const double xj = x[j];
    if (xj != 0.0) {
      for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) x[Li[p]] -= Lx[p] * xj;
    }
  }
  for (int j = n - 1; j >= 0; --j) {  // D^-1 and L' in one pass
    double s = x[j] * Dinv_[j];
    for (int p = Lp_[j]; p < Lp_[j + 1]; ++p) s -= Lx[p] * x[Li[p]];
    x[j] = s;
    out[perm_[j]] = s;
  }
}

bool SparseLdl::factorSupernodal(const double* Ax) noexcept {
  const int ns = supernodes();
  std::fill(Sx_.begin(), Sx_.end(), 0.0);
  const int nnz = static_cast<int>(dest_.size());
  for (int p = 0; p < nnz; ++p) Sx_[dest_[p]] += Ax[p];
  for (int s = 0; s < ns; ++s) {
    const int f = sup_first_[s];
    const int w = sup_first_[s + 1] - f;
    const int* rows = sup_rows_.data() + sup_rp_[s];
    const int h = sup_rp_[s + 1] - sup_rp_[s];
    double* Ls = Sx_.data() + sup_off_[s];
    for (int t = 0; t < h; ++t) rel_[rows[t]] = t;
    // Updates from the descendants: L_s(rows, cols) -= L_d(rows, :) D_d L_d(cols, :)'.
    for (int u = upd_p_[s]; u < upd_p_[s + 1]; ++u) {
      const int d = upd_d_[u], lo = upd_lo_[u], hi = upd_hi_[u];
      const int fd = sup_first_[d];
      const int wd = sup_first_[d + 1] - fd;
      const int hd = sup_rp_[d + 1] - sup_rp_[d];
      const int* rd = sup_rows_.data() + sup_rp_[d];
      const double* Ld = Sx_.data() + sup_off_[d];
      const double* Dd = D_.data() + fd;
      const int r12 = hd - lo, r1 = hi - lo;
      if (static_cast<long>(wd) * r1 * r12 <= kSmallUpdate) {
        for (int c = 0; c < r1; ++c) {
          double* col = Ls + static_cast<long>(rd[lo + c] - f) * h;
          for (int k = 0; k < wd; ++k) {
            const double* lk = Ld + static_cast<long>(k) * hd + lo;
            const double a = Dd[k] * lk[c];
            if (a == 0.0) continue;
            for (int r = c; r < r12; ++r) col[rel_[rd[lo + r]]] -= a * lk[r];
          }
        }
        continue;
      }
      ConstMatMap Lmat(Ld, hd, wd, Eigen::OuterStride<>(hd));
      MatMap W(work_.data(), r12, wd, Eigen::OuterStride<>(r12));
      W.noalias() = Lmat.bottomRows(r12) * Eigen::Map<const Eigen::VectorXd>(Dd, wd).asDiagonal();
      MatMap C(work2_.data(), r12, r1, Eigen::OuterStride<>(r12));
      C.setZero();
      subtractProductNT(C, W, Lmat.middleRows(lo, r1));  // C = -L_d(rows) D L_d(cols)'
      for (int c = 0; c < r1; ++c) {
        double* col = Ls + static_cast<long>(rd[lo + c] - f) * h;
        const double* cc = work2_.data() + static_cast<long>(c) * r12;
        for (int r = c; r < r12; ++r) col[rel_[rd[lo + r]]] += cc[r];
      }
    }
    // Dense LDL' of the h x w panel, blocked by kPanelBlock columns.
    MatMap P(Ls, h, w, Eigen::OuterStride<>(h));
    double* Ds = D_.data() + f;
    for (int b0 = 0; b0 < w; b0 += kPanelBlock) {
      const int bw = std::min(kPanelBlock, w - b0);
      if (b0 > 0) {
        MatMap W(work_.data(), bw, b0, Eigen::OuterStride<>(bw));
        W.noalias() = P.block(b0, 0, bw, b0) * Eigen::Map<const Eigen::VectorXd>(Ds, b0).asDiagonal();
        subtractProductNT(P.block(b0, b0, h - b0, bw), P.block(b0, 0, h - b0, b0), W);
      }
      for (int k = b0; k < b0 + bw; ++k) {
        if (k > b0) {
          double* t = work2_.data();
          for (int j = b0; j < k; ++j) t[j - b0] = Ds[j] * P(k, j);
          P.col(k).segment(k, h - k).noalias() -=
              P.block(k, b0, h - k, k - b0) * Eigen::Map<const Eigen::VectorXd>(t, k - b0);
        }
        const double dk = P(k, k);
        if (!pivotOk(f + k, dk)) return false;
        Ds[k] = dk;
        Dinv_[f + k] = 1.0 / dk;
        P.col(k).segment(k + 1, h - k - 1) *= 1.0 / dk;
      }
    }
  }
  return true;
}

void SparseLdl::solveSupernodal(double* x) noexcept {
  const int ns = supernodes();
  double* tmp = work_.data();
  for (int s = 0; s < ns; ++s) {
    const int f = sup_first_[s];
    const int w = sup_first_[s + 1] - f;
    const int* rows = sup_rows_.data() + sup_rp_[s];
    const int h = sup_rp_[s + 1] - sup_rp_[s];
    const double* Ls = Sx_.data() + sup_off_[s];
    if (w == 1) {
      const double xf = x[f];
      if (xf != 0.0) {
        for (int t = 1; t < h; ++t) x[rows[t]] -= Ls[t] * xf;
      }
      continue;
    }
    ConstMatMap L(Ls, h, w, Eigen::OuterStride<>(h));
    VecMap xs(x + f, w);
    L.topRows(w).triangularView<Eigen::UnitLower>().solveInPlace(xs);
    if (h > w) {
      VecMap t(tmp, h - w);
      t.noalias() = L.bottomRows(h - w) * xs;
      for (int r = 0; r < h - w; ++r) x[rows[w + r]] -= tmp[r];
    }
  }
  for (int k = 0; k < n_; ++k) x[k] *= Dinv_[k];
  for (int s = ns - 1; s >= 0; --s) {
    const int f = sup_first_[s];
    const int w = sup_first_[s + 1] - f;
    const int* rows = sup_rows_.data() + sup_rp_[s];
    const int h = sup_rp_[s + 1] - sup_rp_[s];
    const double* Ls = Sx_.data() + sup_off_[s];
    if (w == 1) {
      double v = x[f];
      for (int t = 1; t < h; ++t) v -= Ls[t] * x[rows[t]];
      x[f] = v;
      continue;
    }
    ConstMatMap L(Ls, h, w, Eigen::OuterStride<>(h));
    VecMap xs(x + f, w);
    if (h > w) {
      for (int r = 0; r < h - w; ++r) tmp[r] = x[rows[w + r]];
      xs.noalias() -= L.bottomRows(h - w).transpose() * Eigen::Map<const Eigen::VectorXd>(tmp, h - w);
    }
    L.topRows(w).transpose().triangularView<Eigen::UnitUpper>().solveInPlace(xs);
  }
}

}  // namespace locoman::qp
