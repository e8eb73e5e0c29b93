#pragma once
/// \file
/// \brief The solver interface shared by every back-end, chosen by name.
///
/// Lifecycle (structure, then values): `setup(problem, settings)` analyses the sparsity pattern and may allocate;
/// `solve(problem)` reads the current values of a problem with the same dimensions and pattern, and for the
/// online back-ends (`ipm`, `active_set`) allocates nothing and never throws.

#include <memory>
#include <string_view>
#include <vector>

#include "locoman/qp/problem.hpp"

namespace locoman::qp {

class Solver {
 public:
  virtual ~Solver() = default;
  [[nodiscard]] virtual std::string_view name() const noexcept = 0;
  /// \brief Structure and settings. Returns kInvalidInput (with info().status) for bad data or settings.
  [[nodiscard]] virtual Status setup(const Problem& problem, const Settings& settings) = 0;
  /// \brief Solves with the problem's current values (same pattern as at setup).
  [[nodiscard]] virtual Status solve(const Problem& problem) noexcept = 0;
  [[nodiscard]] virtual const Eigen::VectorXd& x() const noexcept = 0;  ///< primal solution (n)
  [[nodiscard]] virtual const Eigen::VectorXd& y() const noexcept = 0;  ///< row multipliers (m)
  [[nodiscard]] virtual const Eigen::VectorXd& w() const noexcept = 0;  ///< box multipliers (n, or empty)
  [[nodiscard]] virtual const Info& info() const noexcept = 0;
};

/// \brief "ipm", "active_set", "ipopt", "nlopt". Throws std::invalid_argument naming the known solvers.
[[nodiscard]] std::unique_ptr<Solver> makeSolver(std::string_view name);
/// \brief The names makeSolver() accepts.
[[nodiscard]] std::vector<std::string_view> solverNames();

}  // namespace locoman::qp
