#pragma once
/// \file
/// \brief Problem-description layer, NLP side: variable sets, constraint sets and least-squares cost terms that
/// each declare a frozen sparse Jacobian pattern once and fill values into their slots at every evaluation
/// (ifopt's vocabulary: VariableSet / ConstraintSet / CostTerm), solved by Ipopt through locoman's own
/// Ipopt::TNLP (sparse, exact Jacobian; limited-memory or Gauss-Newton Hessian) or by NLopt (SLSQP, dense,
/// for small instances).
///
///     minimise    sum_t 1/2 w_t |r_t(x)|^2          (cost terms: residual vectors)
///     subject to  gl <= g(x) <= gu                  (constraint sets, stacked in the order added)
///                 xl <= x <= xu                     (variable sets, stacked in the order added)
///
///     Nlp nlp;
///     const Block q = nlp.addVariables("q", n, lower, upper, initial);
///     nlp.addConstraintSet(std::make_shared<MyDynamics>(...));   // declares rows and pattern
///     nlp.addCostTerm(std::make_shared<MyAccelerations>(...));
///     nlp.setPrepare([&](const Eigen::VectorXd& x) { cache.update(x); });  // shared kinematics, once per x
///     nlp.freeze();                                               // patterns collected, checked, frozen
///     NlpResult r = solveIpopt(nlp, IpoptOptions{});
///
/// Jacobian entries are (row within the set, global variable index). Entries of one set must be unique; the
/// values a set writes follow the order of its declared entries. Every evaluation function may throw (an
/// exception never crosses an Ipopt or NLopt callback: it is stored, the callback reports failure, and the
/// solve functions rethrow it after the solver returned).

#include <Eigen/Core>
#include <array>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "locoman/qp/builder.hpp"

namespace locoman::qp {

/// \brief A named block of variables with its bounds and initial values.
struct VariableSet {
  std::string name;
  Block block;
  Eigen::VectorXd lower;    ///< size block.size, may hold -inf
  Eigen::VectorXd upper;    ///< may hold +inf
  Eigen::VectorXd initial;  ///< the starting point
};

/// \brief Rows gl <= g(x) <= gu with a frozen Jacobian pattern.
class ConstraintSet {
 public:
  ConstraintSet(std::string name, int rows) : name_(std::move(name)), rows_(rows) {}
  virtual ~ConstraintSet() = default;
  ConstraintSet(const ConstraintSet&) = delete;
  ConstraintSet& operator=(const ConstraintSet&) = delete;

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] int rows() const noexcept { return rows_; }

  /// \brief Structure, called once by Nlp::freeze(): appends (row in 0..rows-1, global variable) entries.
  virtual void jacobianPattern(std::vector<Entry>& entries) const = 0;
  /// \brief Row bounds (equal for equalities; +-infinity for one-sided rows). Called once.
  virtual void bounds(Eigen::Ref<Eigen::VectorXd> lower, Eigen::Ref<Eigen::VectorXd> upper) const = 0;
  /// \brief g(x) of this set's rows.
  virtual void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) = 0;
  /// \brief Jacobian values in the order of jacobianPattern().
  virtual void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> values) = 0;

  /// \brief Optional second-order part used by the Gauss-Newton Hessian: lower-triangle entries (row >= column,
  /// global variable indices) of d^2 (lambda' g) / dx^2 that the set provides (e.g. a bilinear block).
  virtual void hessianPattern(std::vector<Entry>& /*entries*/) const {}
  /// \brief Values of those entries for the multipliers `lambda` (this set's rows), added with scale 1.
  virtual void hessian(const Eigen::Ref<const Eigen::VectorXd>& /*x*/,
                       const Eigen::Ref<const Eigen::VectorXd>& /*lambda*/,
                       Eigen::Ref<Eigen::VectorXd> /*values*/) {}

 private:
  std::string name_;
  int rows_;
};

/// \brief A least-squares cost 1/2 weight |r(x)|^2 with a frozen residual-Jacobian pattern. Its Gauss-Newton
/// Hessian is weight J'J.
class CostTerm {
 public:
  CostTerm(std::string name, int residuals, double weight)
      : name_(std::move(name)), residuals_(residuals), weight_(weight) {}
  virtual ~CostTerm() = default;
  CostTerm(const CostTerm&) = delete;
  CostTerm& operator=(const CostTerm&) = delete;

  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] int residuals() const noexcept { return residuals_; }
  [[nodiscard]] double weight() const noexcept { return weight_; }

  /// \brief Structure, called once: (residual row, global variable) entries.
  virtual void jacobianPattern(std::vector<Entry>& entries) const = 0;
  virtual void residuals(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> r) = 0;
  /// \brief dr/dx values in the order of jacobianPattern().
  virtual void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> values) = 0;

 private:
  std::string name_;
  int residuals_;
  double weight_;
};

/// \brief The NLP: structure (frozen by freeze()), then evaluations into preallocated storage.
class Nlp {
 public:
  /// \brief A new variable set (names unique; sizes of the vectors = size). Throws std::invalid_argument.
  Block addVariables(const std::string& name, int size, const Eigen::VectorXd& lower, const Eigen::VectorXd& upper,
                     const Eigen::VectorXd& initial);
  /// \brief The rows of the set, [offset, offset + rows).
  Block addConstraintSet(std::shared_ptr<ConstraintSet> set);
  void addCostTerm(std::shared_ptr<CostTerm> term);
  /// \brief Called with x before the sets are evaluated at a new x (once per distinct x): shared computations.
  void setPrepare(std::function<void(const Eigen::VectorXd&)> prepare) { prepare_ = std::move(prepare); }

  /// \brief Collects and checks every pattern (range, duplicates, finite bounds ordering); builds the Gauss-Newton
  /// Hessian pattern. Throws std::invalid_argument naming the set.
  void freeze();
  [[nodiscard]] bool frozen() const noexcept { return frozen_; }

  [[nodiscard]] int numVariables() const noexcept { return n_; }
  [[nodiscard]] int numConstraints() const noexcept { return m_; }
  [[nodiscard]] const Eigen::VectorXd& variableLower() const noexcept { return xl_; }
  [[nodiscard]] const Eigen::VectorXd& variableUpper() const noexcept { return xu_; }
  [[nodiscard]] const Eigen::VectorXd& initialPoint() const noexcept { return x0_; }
  /// \brief Replaces the starting point (size n).
  void setInitialPoint(const Eigen::VectorXd& x0);
  [[nodiscard]] const Eigen::VectorXd& constraintLower() const noexcept { return gl_; }
  [[nodiscard]] const Eigen::VectorXd& constraintUpper() const noexcept { return gu_; }
  /// \brief Jacobian triplets (global row, global column), in the order of jacobianValues().
  [[nodiscard]] const std::vector<int>& jacobianRows() const noexcept { return jac_rows_; }
  [[nodiscard]] const std::vector<int>& jacobianCols() const noexcept { return jac_cols_; }
  /// \brief Gauss-Newton Hessian triplets, lower triangle (row >= col).
  [[nodiscard]] const std::vector<int>& hessianRows() const noexcept { return hess_rows_; }
  [[nodiscard]] const std::vector<int>& hessianCols() const noexcept { return hess_cols_; }

  // Evaluations (after freeze()). They call the prepare hook when x differs from the last prepared point.
  [[nodiscard]] double objective(const Eigen::Ref<const Eigen::VectorXd>& x);
  void gradient(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> grad);
  void constraints(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g);
  void jacobianValues(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> values);
  /// \brief obj_factor * sum_t w_t J_t'J_t + sum_s (second-order part of lambda_s' g_s), lower triangle values.
  void gaussNewtonHessian(const Eigen::Ref<const Eigen::VectorXd>& x, double obj_factor,
                          const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::Ref<Eigen::VectorXd> values);
  /// \brief The dense Jacobian (m x n), for small instances and tests.
  [[nodiscard]] Eigen::MatrixXd denseJacobian(const Eigen::Ref<const Eigen::VectorXd>& x);

  /// \brief Largest violation of the rows and the variable bounds at x; `where` gets what it is ("set[row]" or
  /// "variables[index]").
  [[nodiscard]] double maxViolation(const Eigen::Ref<const Eigen::VectorXd>& x, std::string* where = nullptr);
  /// \brief Per cost term: (name, 1/2 w |r|^2) at x.
  [[nodiscard]] std::vector<std::pair<std::string, double>> costBreakdown(const Eigen::Ref<const Eigen::VectorXd>& x);
  /// \brief "set[local row]" of a global constraint row; "variables name[local index]" of a variable.
  [[nodiscard]] std::string describeRow(int row) const;
  [[nodiscard]] std::string describeVariable(int index) const;

  [[nodiscard]] const std::vector<VariableSet>& variableSets() const noexcept { return variables_; }
  [[nodiscard]] const VariableSet& variables(const std::string& name) const;
  [[nodiscard]] const std::vector<std::shared_ptr<ConstraintSet>>& constraintSets() const noexcept { return sets_; }
  [[nodiscard]] const std::vector<std::shared_ptr<CostTerm>>& costTerms() const noexcept { return costs_; }
  /// \brief Global row block of constraint set i, and the offsets of each set's values in the Jacobian arrays.
  [[nodiscard]] Block setRows(int i) const noexcept { return set_rows_[i]; }
  [[nodiscard]] Block setJacobianValues(int i) const noexcept { return set_jac_[i]; }
  /// \brief Counters: prepare calls, objective, gradient, constraint, Jacobian and Hessian evaluations.
  struct Counters {
    int prepare = 0, objective = 0, gradient = 0, constraints = 0, jacobian = 0, hessian = 0;
  };
  [[nodiscard]] const Counters& counters() const noexcept { return counters_; }

 private:
  void prepare(const Eigen::Ref<const Eigen::VectorXd>& x);
  void requireFrozen(const char* what) const;
  void residualsAndJacobians(const Eigen::Ref<const Eigen::VectorXd>& x, bool jacobians);

  bool frozen_ = false;
  int n_ = 0, m_ = 0;
  std::vector<VariableSet> variables_;
  std::vector<std::shared_ptr<ConstraintSet>> sets_;
  std::vector<Block> set_rows_;
  std::vector<Block> set_jac_;
  std::vector<std::shared_ptr<CostTerm>> costs_;
  std::function<void(const Eigen::VectorXd&)> prepare_;
  Eigen::VectorXd xl_, xu_, x0_, gl_, gu_;
  std::vector<int> jac_rows_, jac_cols_;
  std::vector<int> hess_rows_, hess_cols_;
  // Cost terms: residual and Jacobian storage, patterns (per term), and the J'J accumulation map.
  struct CostData {
    std::vector<Entry> entries;
    Eigen::VectorXd r;
    Eigen::VectorXd jac;
    // Per pair (a, b) of entries in the same residual row: (slot, a, b).
    std::vector<std::array<int, 3>> pairs;
  };
  std::vector<CostData> cost_data_;
  std::vector<Block> set_hess_;  // per constraint set: its slots in the Hessian values (contiguous)
  std::vector<int> set_hess_slot_;  // per set entry: Hessian slot
  Eigen::VectorXd set_hess_values_;
  Eigen::VectorXd prepared_x_;
  bool has_prepared_ = false;
  Counters counters_;
};

/// \brief Outcome of an NLP solve.
enum class NlpStatus {
  kConverged,           ///< the solver's tolerances met
  kAcceptable,          ///< Ipopt: solved to its acceptable level; NLopt: positive return, feasible point
  kInfeasible,          ///< the solver concluded that no feasible point exists (locally)
  kMaxIterations,
  kTimeLimit,
  kInterrupted,         ///< the progress callback asked to stop (Ctrl-C)
  kEvaluationError,     ///< a function evaluation failed or returned non-finite values
  kNumericalError,      ///< restoration failed, search direction too small, ...
  kInvalidProblem,      ///< the problem or an option is invalid
};
[[nodiscard]] const char* toString(NlpStatus status) noexcept;

/// \brief One line of progress (after each iteration).
struct NlpProgress {
  int iteration = 0;
  double objective = 0.0;
  double infeasibility = 0.0;     ///< Ipopt's inf_pr (max constraint violation of the scaled problem)
  double dual_infeasibility = 0.0;
  double mu = 0.0;
  double elapsed = 0.0;           ///< s, wall clock since the solve started
};
/// \brief Return false to stop the solve (the last iterate is kept and reported as kInterrupted).
using NlpProgressCallback = std::function<bool(const NlpProgress&)>;

struct NlpResult {
  NlpStatus status = NlpStatus::kInvalidProblem;
  std::string solver_status;   ///< the back-end's own status name (e.g. Ipopt's "Solve_Succeeded")
  std::string explanation;     ///< what the status means, in words
  int iterations = 0;
  double objective = 0.0;
  double max_violation = 0.0;  ///< recomputed at x from the problem's rows and bounds
  std::string worst_row;       ///< where that violation is
  double wall_time = 0.0;      ///< s
  Eigen::VectorXd x;
  Eigen::VectorXd lambda;      ///< row multipliers (Ipopt's; empty for NLopt)
  [[nodiscard]] bool converged() const noexcept {
    return status == NlpStatus::kConverged || status == NlpStatus::kAcceptable;
  }
};

/// \brief How Ipopt gets second-order information.
enum class HessianMode {
  kLimitedMemory,  ///< Ipopt's L-BFGS (hessian_approximation limited-memory)
  kGaussNewton,    ///< exact-Hessian mode with Nlp::gaussNewtonHessian (cost J'J + the sets' second-order parts)
};
[[nodiscard]] const char* toString(HessianMode mode) noexcept;
/// \brief "limited_memory" or "gauss_newton"; throws std::invalid_argument otherwise.
[[nodiscard]] HessianMode hessianModeFromString(const std::string& name);

struct IpoptOptions {
  HessianMode hessian = HessianMode::kLimitedMemory;
  int limited_memory_max_history = 30;
  double tol = 1e-6;
  double constr_viol_tol = 1e-6;
  double acceptable_tol = 1e-4;
  int acceptable_iter = 10;
  int max_iter = 3000;
  double max_wall_time = std::numeric_limits<double>::infinity();  ///< s (checked after each iteration)
  std::string mu_strategy = "adaptive";
  std::string linear_solver = "mumps";
  /// MUMPS's fill-reducing ordering (Ipopt's mumps_pivot_order): 0 AMD, 2 AMF, 4 PORD, 6 QAMD, 7 automatic. AMD
  /// took 30-40 % less time than the automatic choice on the collocation problems (5.0 against 7.3 s, foot spread,
  /// alternated runs), PORD 4x more.
  int mumps_pivot_order = 0;
  std::string nlp_scaling_method = "gradient-based";
  int print_level = 0;            ///< Ipopt's own output on stdout (0: none)
  bool derivative_test = false;   ///< Ipopt's first-order derivative checker before the solve
  double derivative_test_tol = 1e-4;
  /// Further options by name: numbers, integers or strings as Ipopt types them (e.g. {"bound_push", "1e-4"}).
  std::map<std::string, std::string> extra;
  void validate() const;  ///< throws std::invalid_argument
  /// \brief The options as Ipopt receives them, "name value" lines (for provenance).
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> effective() const;
};

/// \brief Solves with Ipopt 3.11 (MUMPS). Rethrows an exception raised by an evaluation.
/// When derivative_test is on, `derivative_errors` (if given) receives the number of entries Ipopt flagged.
[[nodiscard]] NlpResult solveIpopt(Nlp& nlp, const IpoptOptions& options, const NlpProgressCallback& progress = {},
                                   int* derivative_errors = nullptr);

struct NloptOptions {
  std::string algorithm = "LD_SLSQP";  ///< "LD_SLSQP" or "AUGLAG_LBFGS" (AUGLAG with LD_LBFGS inside)
  double constraint_tol = 1e-8;        ///< per row
  double ftol_rel = 1e-12;
  double xtol_rel = 1e-10;
  int max_evaluations = 20000;
  double max_time = 300.0;             ///< s
  /// Solve in y = x ./ d with d_j = 1 / sqrt(H_jj) from the Gauss-Newton Hessian's diagonal at the starting point
  /// (floored at 1e-6 of its largest entry): SLSQP's and L-BFGS's first quasi-Newton model is the identity, and the
  /// collocation's curvature spans six orders of magnitude between accelerations and forces.
  bool scale_by_hessian = true;
  void validate() const;
};

/// \brief Solves with NLopt on the densified callbacks (n <= 3000). Bounds of rows become one or two inequality
/// constraints, equal bounds an equality. Rethrows an exception raised by an evaluation.
[[nodiscard]] NlpResult solveNlopt(Nlp& nlp, const NloptOptions& options);

/// \brief Ipopt's and NLopt's library versions ("3.11.9", "2.7.1").
[[nodiscard]] std::string ipoptVersion();
[[nodiscard]] std::string nloptVersion();

}  // namespace locoman::qp
