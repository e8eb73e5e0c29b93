#include "locoman/qp/builder.hpp"

#include <algorithm>
#include <set>
#include <stdexcept>

namespace locoman::qp {

namespace {
int findSlot(const SparseMatrix& M, int row, int col) {
  const int* begin = M.innerIndexPtr() + M.outerIndexPtr()[col];
  const int* end = M.innerIndexPtr() + M.outerIndexPtr()[col + 1];
  const int* it = std::lower_bound(begin, end, row);
  if (it == end || *it != row) throw std::logic_error("qp::ProblemBuilder: internal slot lookup failed");
  return static_cast<int>(it - M.innerIndexPtr());
}
}  // namespace

Block ProblemBuilder::addVariables(const std::string& name, int size) {
  if (size < 0) throw std::invalid_argument("qp::ProblemBuilder: variable block '" + name + "' has negative size");
  for (const auto& v : variables_) {
    if (v.name == name) throw std::invalid_argument("qp::ProblemBuilder: variable block '" + name + "' exists already");
  }
  const Block b{n_, size};
  variables_.push_back({name, b});
  n_ += size;
  return b;
}

CostTermId ProblemBuilder::addCostTerm(const std::string& name, std::vector<Entry> hessian, std::vector<int> gradient) {
  std::set<Entry> seen;
  for (const auto& [i, j] : hessian) {
    if (i < 0 || j < 0 || i >= n_ || j >= n_) {
      throw std::invalid_argument("qp::ProblemBuilder: cost term '" + name + "': Hessian entry (" + std::to_string(i) +
                                  ", " + std::to_string(j) + ") outside the " + std::to_string(n_) + " variables");
    }
    if (i > j) {
      throw std::invalid_argument("qp::ProblemBuilder: cost term '" + name + "': Hessian entry (" + std::to_string(i) +
                                  ", " + std::to_string(j) + ") is below the diagonal (declare row <= column)");
    }
    if (!seen.insert({i, j}).second) {
      throw std::invalid_argument("qp::ProblemBuilder: cost term '" + name + "': Hessian entry (" + std::to_string(i) +
                                  ", " + std::to_string(j) + ") declared twice");
    }
  }
  for (int g : gradient) {
    if (g < 0 || g >= n_) {
      throw std::invalid_argument("qp::ProblemBuilder: cost term '" + name + "': gradient index " + std::to_string(g) +
                                  " outside the " + std::to_string(n_) + " variables");
    }
  }
  costs_.push_back({name, std::move(hessian), std::move(gradient)});
  return CostTermId{static_cast<int>(costs_.size()) - 1};
}

ConstraintTermId ProblemBuilder::addConstraintTerm(const std::string& name, int rows, std::vector<Entry> entries) {
  if (rows < 0) throw std::invalid_argument("qp::ProblemBuilder: constraint term '" + name + "' has negative rows");
  std::set<Entry> seen;
  for (const auto& [r, j] : entries) {
    if (r < 0 || r >= rows || j < 0 || j >= n_) {
      throw std::invalid_argument("qp::ProblemBuilder: constraint term '" + name + "': entry (" + std::to_string(r) +
                                  ", " + std::to_string(j) + ") outside " + std::to_string(rows) + " rows x " +
                                  std::to_string(n_) + " variables");
    }
    if (!seen.insert({r, j}).second) {
      throw std::invalid_argument("qp::ProblemBuilder: constraint term '" + name + "': entry (" + std::to_string(r) +
                                  ", " + std::to_string(j) + ") declared twice");
    }
  }
  constraints_.push_back({name, Block{m_, rows}, std::move(entries)});
  m_ += rows;
  return ConstraintTermId{static_cast<int>(constraints_.size()) - 1};
}

StructuredProblem ProblemBuilder::build() const {
  StructuredProblem sp;
  Problem& p = sp.problem_;
  p.n = n_;
  p.m = m_;
  std::vector<Eigen::Triplet<double>> tp, ta;
  for (const auto& c : costs_) {
    for (const auto& [i, j] : c.hessian) tp.emplace_back(i, j, 0.0);
  }
  for (const auto& c : constraints_) {
    for (const auto& [r, j] : c.entries) ta.emplace_back(c.rows.offset + r, j, 0.0);
  }
  p.P.resize(n_, n_);
  p.P.setFromTriplets(tp.begin(), tp.end());
  p.P.makeCompressed();
  p.A.resize(m_, n_);
  p.A.setFromTriplets(ta.begin(), ta.end());
  p.A.makeCompressed();
  p.q = Eigen::VectorXd::Zero(n_);
  p.l = Eigen::VectorXd::Constant(m_, -kInf);
  p.u = Eigen::VectorXd::Constant(m_, kInf);
  if (box_) {
    p.xl = Eigen::VectorXd::Constant(n_, -kInf);
    p.xu = Eigen::VectorXd::Constant(n_, kInf);
  }
  for (const auto& v : variables_) sp.variables_.emplace_back(v.name, v.block);
  for (const auto& c : costs_) {
    std::vector<int> slots;
    slots.reserve(c.hessian.size());
    for (const auto& [i, j] : c.hessian) slots.push_back(findSlot(p.P, i, j));
    sp.cost_hessian_slots_.push_back(std::move(slots));
    sp.cost_gradient_index_.push_back(c.gradient);
  }
  for (const auto& c : constraints_) {
    std::vector<int> slots;
    slots.reserve(c.entries.size());
    for (const auto& [r, j] : c.entries) slots.push_back(findSlot(p.A, c.rows.offset + r, j));
    sp.constraint_slots_.push_back(std::move(slots));
    sp.constraint_rows_.push_back(c.rows);
  }
  return sp;
}

Block StructuredProblem::variables(const std::string& name) const {
  for (const auto& [n, b] : variables_) {
    if (n == name) return b;
  }
  throw std::invalid_argument("qp::StructuredProblem: no variable block named '" + name + "'");
}

void StructuredProblem::beginCost() noexcept {
  std::fill(problem_.P.valuePtr(), problem_.P.valuePtr() + problem_.P.nonZeros(), 0.0);
  problem_.q.setZero();
}

void StructuredProblem::addCost(CostTermId term, const Eigen::Ref<const Eigen::VectorXd>& hessian,
                                const Eigen::Ref<const Eigen::VectorXd>& gradient) noexcept {
  const auto& slots = cost_hessian_slots_[term.index];
  const auto& index = cost_gradient_index_[term.index];
  double* values = problem_.P.valuePtr();
  const Eigen::Index nh = std::min<Eigen::Index>(hessian.size(), static_cast<Eigen::Index>(slots.size()));
  for (Eigen::Index k = 0; k < nh; ++k) values[slots[k]] += hessian[k];
  const Eigen::Index ng = std::min<Eigen::Index>(gradient.size(), static_cast<Eigen::Index>(index.size()));
  for (Eigen::Index k = 0; k < ng; ++k) problem_.q[index[k]] += gradient[k];
}

void StructuredProblem::setConstraint(ConstraintTermId term, const Eigen::Ref<const Eigen::VectorXd>& values,
                                      const Eigen::Ref<const Eigen::VectorXd>& lower,
                                      const Eigen::Ref<const Eigen::VectorXd>& upper) noexcept {
  const auto& slots = constraint_slots_[term.index];
  double* a = problem_.A.valuePtr();
  const Eigen::Index nv = std::min<Eigen::Index>(values.size(), static_cast<Eigen::Index>(slots.size()));
  for (Eigen::Index k = 0; k < nv; ++k) a[slots[k]] = values[k];
  setBounds(term, lower, upper);
}

void StructuredProblem::setBounds(ConstraintTermId term, const Eigen::Ref<const Eigen::VectorXd>& lower,
                                  const Eigen::Ref<const Eigen::VectorXd>& upper) noexcept {
  const Block r = constraint_rows_[term.index];
  if (lower.size() == r.size) problem_.l.segment(r.offset, r.size) = lower;
  if (upper.size() == r.size) problem_.u.segment(r.offset, r.size) = upper;
}

void StructuredProblem::setBox(Block block, const Eigen::Ref<const Eigen::VectorXd>& lower,
                               const Eigen::Ref<const Eigen::VectorXd>& upper) noexcept {
  if (problem_.xl.size() != problem_.n) return;
  if (lower.size() == block.size) problem_.xl.segment(block.offset, block.size) = lower;
  if (upper.size() == block.size) problem_.xu.segment(block.offset, block.size) = upper;
}

std::vector<Entry> diagonalEntries(Block b) {
  std::vector<Entry> out;
  for (int i = 0; i < b.size; ++i) out.emplace_back(b.offset + i, b.offset + i);
  return out;
}

std::vector<Entry> denseUpperEntries(Block b) {
  std::vector<Entry> out;
  for (int j = 0; j < b.size; ++j) {
    for (int i = 0; i <= j; ++i) out.emplace_back(b.offset + i, b.offset + j);
  }
  return out;
}

std::vector<Entry> denseRowEntries(int rows, Block b) {
  std::vector<Entry> out;
  for (int r = 0; r < rows; ++r) {
    for (int j = 0; j < b.size; ++j) out.emplace_back(r, b.offset + j);
  }
  return out;
}

}  // namespace locoman::qp
