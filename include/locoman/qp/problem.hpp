#pragma once
/// \file
/// \brief The one QP form of locoman, its statuses, settings and results.
///
///     minimise    1/2 x'Px + q'x + c
///     subject to  l <= A x <= u        (m rows; equalities have l = u; +-infinity for one-sided rows)
///                 xl <= x <= xu        (optional box on the variables; empty vectors mean no box)
///
/// P is symmetric positive semidefinite, only its upper triangle is stored; P and A are CSC
/// (Eigen::SparseMatrix, column-major, int indices).
///
/// Multiplier convention (OSQP's): the KKT conditions are
///     P x + q + A'y + w = 0,    y_i >= 0 where (Ax)_i = u_i,  y_i <= 0 where (Ax)_i = l_i,  y_i = 0 strictly inside,
/// and likewise w (n) for the box.

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <limits>
#include <string>
#include <string_view>

namespace locoman::qp {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

/// \brief Outcome of a solve.
enum class Status {
  kSolved,            ///< all tolerances met
  kSolvedInaccurate,  ///< stopped with residuals within 1e3 x the tolerances
  kPrimalInfeasible,  ///< a certificate of primal infeasibility was found
  kDualInfeasible,    ///< a certificate of dual infeasibility (unbounded objective) was found
  kMaxIterations,
  kTimeLimit,
  kNumericalError,    ///< factorisation failed or iterates became non-finite
  kInvalidInput,      ///< NaN data, inconsistent dimensions, l > u, ...
};

/// \brief "solved", "solved_inaccurate", "primal_infeasible", "dual_infeasible", "max_iterations", "time_limit",
/// "numerical_error", "invalid_input".
[[nodiscard]] const char* toString(Status status) noexcept;

/// \brief Solver settings common to every back-end. Defaults in class; validate() throws std::invalid_argument.
struct Settings {
  double eps_abs = 1e-6;       ///< absolute primal and dual residual tolerance
  double eps_rel = 1e-6;       ///< relative primal and dual residual tolerance (scaled by the data's norms)
  double eps_gap_abs = 1e-6;   ///< absolute duality-gap tolerance (ipm)
  double eps_gap_rel = 1e-6;   ///< relative duality-gap tolerance (ipm)
  double eps_infeasible = 1e-8;  ///< tolerance of infeasibility certificates
  int max_iterations = 200;
  double time_limit = kInf;    ///< seconds, wall clock
  bool warm_start = true;      ///< start from the previous solution / working set when the back-end can
  bool verbose = false;
  void validate() const;
};

/// \brief What a solve did. Residuals are infinity norms in the original (unscaled) problem.
struct Info {
  Status status = Status::kInvalidInput;
  int iterations = 0;
  double objective = 0.0;        ///< 1/2 x'Px + q'x + c
  double primal_residual = 0.0;  ///< max violation of l <= Ax <= u and of the box
  double dual_residual = 0.0;    ///< ||Px + q + A'y + w||_inf
  double duality_gap = 0.0;      ///< |primal objective - dual objective| (where the back-end computes it)
  double solve_time = 0.0;       ///< seconds
  double setup_time = 0.0;       ///< seconds
};

/// \brief A QP in the form above. Plain data; the builder (builder.hpp) fills its values in place.
struct Problem {
  std::string name;
  int n = 0;  ///< variables
  int m = 0;  ///< general constraint rows
  SparseMatrix P;       ///< n x n, upper triangle
  Eigen::VectorXd q;    ///< n
  double c = 0.0;       ///< objective constant
  SparseMatrix A;       ///< m x n
  Eigen::VectorXd l;    ///< m (may hold -kInf)
  Eigen::VectorXd u;    ///< m (may hold +kInf)
  Eigen::VectorXd xl;   ///< n or empty
  Eigen::VectorXd xu;   ///< n or empty

  [[nodiscard]] bool hasBox() const noexcept { return xl.size() != 0; }
  /// \brief Checks dimensions, finiteness of P, q, A and c, no NaN in bounds, l <= u, xl <= xu, P upper
  /// triangular and compressed. Returns an empty string when valid, else what is wrong and where.
  [[nodiscard]] std::string check() const;
  /// \brief The objective at x.
  [[nodiscard]] double objective(const Eigen::Ref<const Eigen::VectorXd>& x) const;
};

/// \brief Residuals of a candidate primal-dual point, computed from the problem data only (for tests and for
/// reporting). w may be empty when the problem has no box.
struct KktResiduals {
  double primal = 0.0;           ///< max violation of the constraints and the box (inf norm)
  double dual = 0.0;             ///< ||Px + q + A'y + w||_inf
  double complementarity = 0.0;  ///< max over rows of |y_i| times the distance to the bound its sign selects
  double sign = 0.0;             ///< max wrong-signed multiplier (y_i > 0 with u_i = inf, ...)
  double objective = 0.0;
  double scale_primal = 0.0;     ///< max(||Ax||, ||z||) for relative tolerances
  double scale_dual = 0.0;       ///< max(||Px||, ||q||, ||A'y||)
};
[[nodiscard]] KktResiduals kktResiduals(const Problem& p, const Eigen::Ref<const Eigen::VectorXd>& x,
                                        const Eigen::Ref<const Eigen::VectorXd>& y,
                                        const Eigen::Ref<const Eigen::VectorXd>& w);

}  // namespace locoman::qp
