#pragma once
/// \file
/// \brief Problem-description layer: named variable blocks, cost terms and constraint terms that declare their
/// nonzero pattern once; the pattern is then frozen and each tick a term writes only values into its slots.
///
///     ProblemBuilder b;
///     const Block u = b.addVariables("zmp_velocity_x", C);
///     const CostTermId effort = b.addCostTerm("effort", diagonalEntries(u), {});
///     const ConstraintTermId zmp = b.addConstraintTerm("zmp_x", C, lowerTriangularEntries(u));
///     StructuredProblem sp = b.build();       // allocates; pattern frozen
///     // every tick, allocation-free:
///     sp.beginCost();
///     sp.addCost(effort, hessian_values, {});
///     sp.setConstraint(zmp, a_values, lower, upper);
///     solver.solve(sp.problem());

#include <string>
#include <utility>
#include <vector>

#include "locoman/qp/problem.hpp"

namespace locoman::qp {

/// \brief A contiguous range [offset, offset + size) of variables or of constraint rows.
struct Block {
  int offset = 0;
  int size = 0;
};

struct CostTermId {
  int index = -1;
};
struct ConstraintTermId {
  int index = -1;
};

/// \brief An entry (row, column) of a matrix, in global indices unless said otherwise.
using Entry = std::pair<int, int>;

class StructuredProblem;

/// \brief Declares the structure of a QP. Throws std::invalid_argument for out-of-range or duplicated entries.
class ProblemBuilder {
 public:
  /// \brief A new block of `size` variables named `name` (names must be unique).
  Block addVariables(const std::string& name, int size);
  /// \brief A cost term 1/2 x'Hx + g'x: H's nonzeros as upper-triangle entries (row <= column, global variable
  /// indices; an off-diagonal entry stands for both H_ij and H_ji), g's nonzeros as variable indices.
  /// Several terms may share entries: their values add up.
  CostTermId addCostTerm(const std::string& name, std::vector<Entry> hessian, std::vector<int> gradient);
  /// \brief `rows` new constraint rows l <= A_rows x <= u; entries are (row within the term, global variable).
  ConstraintTermId addConstraintTerm(const std::string& name, int rows, std::vector<Entry> entries);
  /// \brief Gives the problem a variable box (initially unbounded: -inf..+inf).
  void enableBox() { box_ = true; }

  [[nodiscard]] int numVariables() const noexcept { return n_; }
  [[nodiscard]] int numRows() const noexcept { return m_; }

  /// \brief Freezes the pattern. The builder can be reused to build more problems of the same structure.
  [[nodiscard]] StructuredProblem build() const;

 private:
  friend class StructuredProblem;
  struct Variables {
    std::string name;
    Block block;
  };
  struct Cost {
    std::string name;
    std::vector<Entry> hessian;
    std::vector<int> gradient;
  };
  struct Constraint {
    std::string name;
    Block rows;
    std::vector<Entry> entries;
  };
  int n_ = 0;
  int m_ = 0;
  bool box_ = false;
  std::vector<Variables> variables_;
  std::vector<Cost> costs_;
  std::vector<Constraint> constraints_;
};

/// \brief A QP with a frozen pattern and the value slots of every term.
class StructuredProblem {
 public:
  [[nodiscard]] const Problem& problem() const noexcept { return problem_; }
  /// \brief Direct access, e.g. to set q entries or the constant; the pattern must not change.
  [[nodiscard]] Problem& mutableProblem() noexcept { return problem_; }
  /// \brief The block of a named variable set (setup-time lookup; throws std::invalid_argument).
  [[nodiscard]] Block variables(const std::string& name) const;
  [[nodiscard]] Block rows(ConstraintTermId term) const noexcept { return constraint_rows_[term.index]; }

  /// \brief Zeros every P value and q (then each cost term adds its values). Allocation-free.
  void beginCost() noexcept;
  /// \brief Adds a term's values, in the order its entries were declared. Allocation-free.
  void addCost(CostTermId term, const Eigen::Ref<const Eigen::VectorXd>& hessian,
               const Eigen::Ref<const Eigen::VectorXd>& gradient) noexcept;
  /// \brief Sets a term's A values (declaration order) and its rows' bounds. Allocation-free.
  void setConstraint(ConstraintTermId term, const Eigen::Ref<const Eigen::VectorXd>& values,
                     const Eigen::Ref<const Eigen::VectorXd>& lower,
                     const Eigen::Ref<const Eigen::VectorXd>& upper) noexcept;
  /// \brief Sets only the bounds of a term's rows. Allocation-free.
  void setBounds(ConstraintTermId term, const Eigen::Ref<const Eigen::VectorXd>& lower,
                 const Eigen::Ref<const Eigen::VectorXd>& upper) noexcept;
  /// \brief Sets the box of a variable block (the builder must have enableBox()). Allocation-free.
  void setBox(Block block, const Eigen::Ref<const Eigen::VectorXd>& lower,
              const Eigen::Ref<const Eigen::VectorXd>& upper) noexcept;

 private:
  friend class ProblemBuilder;
  Problem problem_;
  std::vector<std::pair<std::string, Block>> variables_;
  std::vector<std::vector<int>> cost_hessian_slots_;
  std::vector<std::vector<int>> cost_gradient_index_;
  std::vector<std::vector<int>> constraint_slots_;
  std::vector<Block> constraint_rows_;
};

/// \brief Helpers for common patterns of a block: the diagonal, the dense upper triangle, a dense block.
[[nodiscard]] std::vector<Entry> diagonalEntries(Block b);
[[nodiscard]] std::vector<Entry> denseUpperEntries(Block b);
/// \brief Entries (row r in 0..rows-1, variable in `b`) of a dense rows x b.size block.
[[nodiscard]] std::vector<Entry> denseRowEntries(int rows, Block b);

}  // namespace locoman::qp
