// Ipopt back-end of the NLP description (include/locoman/qp/nlp.hpp): locoman's own Ipopt::TNLP.
//
// - Sparse exact Jacobian: the triplets frozen by Nlp::freeze(), values filled by the constraint sets.
// - Hessian: `limited_memory` sets hessian_approximation limited-memory (nnz_h_lag = 0, eval_h never called);
//   `gauss_newton` runs Ipopt's exact-Hessian mode on Nlp::gaussNewtonHessian(): the cost's J'J plus whatever
//   second-order parts the constraint sets provide (kinematic curvature dropped, as Crocoddyl's Ipopt interface).
// - Exceptions never cross a callback: each body runs in guarded(), which stores the first exception and returns
//   false ("evaluation failed"); solveIpopt() rethrows it once Ipopt has returned.
// - Progress and interruption: intermediate_callback() reports each iteration to the callback; a false return
//   (Ctrl-C) or the wall-time limit stops Ipopt, whose finalize_solution() still delivers the last iterate.
// - No ipopt.opt file is read (Initialize() gets an empty stream), so results depend on the options given only.
// - bound_relax_factor is left at Ipopt's default (1e-8): the collocation's fixed variables are then handled as
//   Ipopt's make_parameter does (removed), and the reported violation is recomputed from the unrelaxed bounds.

// Ipopt 3.11's IpSmartPtr.hpp includes <cstddef> only under HAVE_CSTDDEF (pkg-config passes it too).
#ifndef HAVE_CSTDDEF
#define HAVE_CSTDDEF
#endif
#include <coin/IpIpoptApplication.hpp>
#include <coin/IpIpoptData.hpp>
#include <coin/IpSolveStatistics.hpp>
#include <coin/IpTNLP.hpp>
#include <coin/IpoptConfig.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <exception>
#include <sstream>
#include <stdexcept>

#include "locoman/qp/nlp.hpp"

namespace locoman::qp {

namespace {

constexpr double kIpoptInf = 1e19;

double toIpoptBound(double value) { return std::clamp(value, -kIpoptInf, kIpoptInf); }

/// Collects Ipopt's journal output (for the derivative checker's verdict).
class StringJournal final : public Ipopt::Journal {
 public:
  explicit StringJournal(std::string* out) : Ipopt::Journal("locoman_string", Ipopt::J_WARNING), out_(out) {}

 protected:
  void PrintImpl(Ipopt::EJournalCategory /*category*/, Ipopt::EJournalLevel /*level*/, const char* str) override {
    *out_ += str;
  }
  void PrintfImpl(Ipopt::EJournalCategory /*category*/, Ipopt::EJournalLevel /*level*/, const char* pformat,
                  va_list ap) override {
    char buf[2048];
    va_list copy;
    va_copy(copy, ap);
    std::vsnprintf(buf, sizeof buf, pformat, copy);
    va_end(copy);
    *out_ += buf;
  }
  void FlushBufferImpl() override {}

 private:
  std::string* out_;
};

class NlpAdapter final : public Ipopt::TNLP {
 public:
  NlpAdapter(Nlp& nlp, const IpoptOptions& options, const NlpProgressCallback& progress,
             std::chrono::steady_clock::time_point start)
      : nlp_(nlp), options_(options), progress_(progress), start_(start) {
    x_ = nlp.initialPoint();
    lambda_ = Eigen::VectorXd::Zero(nlp.numConstraints());
  }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    return guarded([&] {
      n = nlp_.numVariables();
      m = nlp_.numConstraints();
      nnz_jac_g = static_cast<Ipopt::Index>(nlp_.jacobianRows().size());
      nnz_h_lag = options_.hessian == HessianMode::kGaussNewton
                      ? static_cast<Ipopt::Index>(nlp_.hessianRows().size())
                      : 0;
      index_style = C_STYLE;
      return true;
    });
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m, Ipopt::Number* g_l,
                       Ipopt::Number* g_u) override {
    return guarded([&] {
      for (Ipopt::Index j = 0; j < n; ++j) {
        x_l[j] = toIpoptBound(nlp_.variableLower()[j]);
        x_u[j] = toIpoptBound(nlp_.variableUpper()[j]);
      }
      for (Ipopt::Index i = 0; i < m; ++i) {
        g_l[i] = toIpoptBound(nlp_.constraintLower()[i]);
        g_u[i] = toIpoptBound(nlp_.constraintUpper()[i]);
      }
      return true;
    });
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_L,
                          Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda, Ipopt::Number* lambda) override {
    return guarded([&] {
      if (init_x) std::copy(nlp_.initialPoint().data(), nlp_.initialPoint().data() + n, x);
      if (init_z) {
        std::fill(z_L, z_L + n, 0.0);
        std::fill(z_U, z_U + n, 0.0);
      }
      if (init_lambda) std::fill(lambda, lambda + m, 0.0);
      return true;
    });
  }

  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/, Ipopt::Number& obj_value) override {
    return guarded([&] {
      obj_value = nlp_.objective(Eigen::Map<const Eigen::VectorXd>(x, n));
      return std::isfinite(obj_value);
    });
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/, Ipopt::Number* grad_f) override {
    return guarded([&] {
      Eigen::Map<Eigen::VectorXd> g(grad_f, n);
      nlp_.gradient(Eigen::Map<const Eigen::VectorXd>(x, n), g);
      return g.allFinite();
    });
  }

  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/, Ipopt::Index m, Ipopt::Number* g) override {
    return guarded([&] {
      Eigen::Map<Eigen::VectorXd> gv(g, m);
      nlp_.constraints(Eigen::Map<const Eigen::VectorXd>(x, n), gv);
      return gv.allFinite();
    });
  }

  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/, Ipopt::Index /*m*/, Ipopt::Index nele_jac,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override {
    return guarded([&] {
      if (static_cast<size_t>(nele_jac) != nlp_.jacobianRows().size()) return false;
      if (values == nullptr) {
        std::copy(nlp_.jacobianRows().begin(), nlp_.jacobianRows().end(), iRow);
        std::copy(nlp_.jacobianCols().begin(), nlp_.jacobianCols().end(), jCol);
        return true;
      }
      Eigen::Map<Eigen::VectorXd> v(values, nele_jac);
      nlp_.jacobianValues(Eigen::Map<const Eigen::VectorXd>(x, n), v);
      return v.allFinite();
    });
  }

  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool /*new_x*/, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool /*new_lambda*/, Ipopt::Index nele_hess, Ipopt::Index* iRow,
              Ipopt::Index* jCol, Ipopt::Number* values) override {
    return guarded([&] {
      if (static_cast<size_t>(nele_hess) != nlp_.hessianRows().size()) return false;
      if (values == nullptr) {
        std::copy(nlp_.hessianRows().begin(), nlp_.hessianRows().end(), iRow);
        std::copy(nlp_.hessianCols().begin(), nlp_.hessianCols().end(), jCol);
        return true;
      }
      Eigen::Map<Eigen::VectorXd> v(values, nele_hess);
      if (lambda != nullptr) {
        nlp_.gaussNewtonHessian(Eigen::Map<const Eigen::VectorXd>(x, n), obj_factor,
                                Eigen::Map<const Eigen::VectorXd>(lambda, m), v);
      } else {
        const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m);
        nlp_.gaussNewtonHessian(Eigen::Map<const Eigen::VectorXd>(x, n), obj_factor, zero, v);
      }
      return v.allFinite();
    });
  }

  bool intermediate_callback(Ipopt::AlgorithmMode /*mode*/, Ipopt::Index iter, Ipopt::Number obj_value,
                             Ipopt::Number inf_pr, Ipopt::Number inf_du, Ipopt::Number mu, Ipopt::Number /*d_norm*/,
                             Ipopt::Number /*regularization_size*/, Ipopt::Number /*alpha_du*/,
                             Ipopt::Number /*alpha_pr*/, Ipopt::Index /*ls_trials*/,
                             const Ipopt::IpoptData* /*ip_data*/,
                             Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    return guarded([&] {
      NlpProgress p;
      p.iteration = iter;
      p.objective = obj_value;
      p.infeasibility = inf_pr;
      p.dual_infeasibility = inf_du;
      p.mu = mu;
      p.elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
      iterations_ = iter;
      if (p.elapsed > options_.max_wall_time) {
        time_limit_ = true;
        return false;
      }
      if (progress_ && !progress_(p)) {
        interrupted_ = true;
        return false;
      }
      return true;
    });
  }

  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* /*z_L*/, const Ipopt::Number* /*z_U*/, Ipopt::Index m,
                         const Ipopt::Number* /*g*/, const Ipopt::Number* lambda, Ipopt::Number /*obj_value*/,
                         const Ipopt::IpoptData* /*ip_data*/, Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    solver_return_ = status;
    if (x != nullptr && n == x_.size()) std::copy(x, x + n, x_.data());
    if (lambda != nullptr && m == lambda_.size()) std::copy(lambda, lambda + m, lambda_.data());
    finalized_ = true;
  }

  [[nodiscard]] const Eigen::VectorXd& x() const noexcept { return x_; }
  [[nodiscard]] const Eigen::VectorXd& lambda() const noexcept { return lambda_; }
  [[nodiscard]] bool interrupted() const noexcept { return interrupted_; }
  [[nodiscard]] bool timeLimit() const noexcept { return time_limit_; }
  [[nodiscard]] int iterations() const noexcept { return iterations_; }
  [[nodiscard]] bool finalized() const noexcept { return finalized_; }
  [[nodiscard]] std::exception_ptr error() const noexcept { return error_; }

 private:
  template <typename Body>
  bool guarded(Body&& body) noexcept {
    try {
      return body();
    } catch (...) {
      if (!error_) error_ = std::current_exception();
      return false;
    }
  }

  Nlp& nlp_;
  const IpoptOptions& options_;
  const NlpProgressCallback& progress_;
  std::chrono::steady_clock::time_point start_;
  Eigen::VectorXd x_, lambda_;
  bool interrupted_ = false, time_limit_ = false, finalized_ = false;
  int iterations_ = 0;
  Ipopt::SolverReturn solver_return_ = Ipopt::UNASSIGNED;
  std::exception_ptr error_;
};

struct StatusText {
  NlpStatus status;
  const char* name;
  const char* explanation;
};

StatusText describe(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded:
      return {NlpStatus::kConverged, "Solve_Succeeded", "converged to a point satisfying the tolerances"};
    case Ipopt::Solved_To_Acceptable_Level:
      return {NlpStatus::kAcceptable, "Solved_To_Acceptable_Level",
              "converged to the acceptable tolerances (not the desired ones) for acceptable_iter iterations"};
    case Ipopt::Infeasible_Problem_Detected:
      return {NlpStatus::kInfeasible, "Infeasible_Problem_Detected",
              "Ipopt converged to a point of (locally) minimal constraint violation that is not feasible: the "
              "constraints cannot all be met near this start (an unreachable target, a spread the legs cannot "
              "make, contradictory bounds)"};
    case Ipopt::Search_Direction_Becomes_Too_Small:
      return {NlpStatus::kNumericalError, "Search_Direction_Becomes_Too_Small",
              "the search direction became too small to make progress; the point may be nearly optimal but the "
              "tolerances were not reached"};
    case Ipopt::Diverging_Iterates:
      return {NlpStatus::kNumericalError, "Diverging_Iterates", "the iterates diverged (|x| beyond 1e20)"};
    case Ipopt::User_Requested_Stop:
      return {NlpStatus::kInterrupted, "User_Requested_Stop", "stopped on request; the last iterate is kept"};
    case Ipopt::Feasible_Point_Found:
      return {NlpStatus::kAcceptable, "Feasible_Point_Found", "a feasible point was found (square problem)"};
    case Ipopt::Maximum_Iterations_Exceeded:
      return {NlpStatus::kMaxIterations, "Maximum_Iterations_Exceeded",
              "stopped at max_iter before convergence; the last iterate is kept"};
    case Ipopt::Restoration_Failed:
      return {NlpStatus::kInfeasible, "Restoration_Failed",
              "the restoration phase could not find a less infeasible point: the constraints are probably "
              "infeasible near this start"};
    case Ipopt::Error_In_Step_Computation:
      return {NlpStatus::kNumericalError, "Error_In_Step_Computation",
              "the linear solver could not compute a step (singular or badly scaled KKT system)"};
    case Ipopt::Maximum_CpuTime_Exceeded:
      return {NlpStatus::kTimeLimit, "Maximum_CpuTime_Exceeded", "the time limit was reached"};
    case Ipopt::Not_Enough_Degrees_Of_Freedom:
      return {NlpStatus::kInvalidProblem, "Not_Enough_Degrees_Of_Freedom",
              "more equality constraints than free variables"};
    case Ipopt::Invalid_Problem_Definition:
      return {NlpStatus::kInvalidProblem, "Invalid_Problem_Definition", "the problem definition is invalid"};
    case Ipopt::Invalid_Option:
      return {NlpStatus::kInvalidProblem, "Invalid_Option", "an option is invalid"};
    case Ipopt::Invalid_Number_Detected:
      return {NlpStatus::kEvaluationError, "Invalid_Number_Detected",
              "an evaluation returned NaN or infinity (or failed)"};
    case Ipopt::Unrecoverable_Exception:
    case Ipopt::NonIpopt_Exception_Thrown:
    case Ipopt::Internal_Error:
      return {NlpStatus::kNumericalError, "Internal_Error", "Ipopt failed internally"};
    case Ipopt::Insufficient_Memory:
      return {NlpStatus::kNumericalError, "Insufficient_Memory", "out of memory"};
  }
  return {NlpStatus::kNumericalError, "Unknown", "unknown Ipopt status"};
}

std::string number(double v) {
  std::ostringstream o;
  o.precision(12);
  o << v;
  return o.str();
}

}  // namespace

void IpoptOptions::validate() const {
  auto positive = [](double v, const char* what) {
    if (!(v > 0.0)) throw std::invalid_argument(std::string("ipopt options: ") + what + " must be positive");
  };
  positive(tol, "tol");
  positive(constr_viol_tol, "constr_viol_tol");
  positive(acceptable_tol, "acceptable_tol");
  positive(derivative_test_tol, "derivative_test_tol");
  positive(max_wall_time, "max_wall_time");
  if (max_iter < 0) throw std::invalid_argument("ipopt options: max_iter must be >= 0");
  if (acceptable_iter < 0) throw std::invalid_argument("ipopt options: acceptable_iter must be >= 0");
  if (limited_memory_max_history < 1) throw std::invalid_argument("ipopt options: limited_memory_max_history >= 1");
}

std::vector<std::pair<std::string, std::string>> IpoptOptions::effective() const {
  std::vector<std::pair<std::string, std::string>> o;
  o.emplace_back("hessian_approximation", hessian == HessianMode::kLimitedMemory ? "limited-memory" : "exact");
  if (hessian == HessianMode::kLimitedMemory) {
    o.emplace_back("limited_memory_max_history", std::to_string(limited_memory_max_history));
  } else {
    o.emplace_back("locoman_hessian", "gauss-newton (cost J'J + constraint sets' second-order parts)");
  }
  o.emplace_back("tol", number(tol));
  o.emplace_back("constr_viol_tol", number(constr_viol_tol));
  o.emplace_back("acceptable_tol", number(acceptable_tol));
  o.emplace_back("acceptable_iter", std::to_string(acceptable_iter));
  o.emplace_back("max_iter", std::to_string(max_iter));
  o.emplace_back("mu_strategy", mu_strategy);
  o.emplace_back("linear_solver", linear_solver);
  if (linear_solver == "mumps") o.emplace_back("mumps_pivot_order", std::to_string(mumps_pivot_order));
  o.emplace_back("nlp_scaling_method", nlp_scaling_method);
  if (std::isfinite(max_wall_time)) o.emplace_back("locoman_max_wall_time", number(max_wall_time));
  for (const auto& [k, v] : extra) o.emplace_back(k, v);
  return o;
}

NlpResult solveIpopt(Nlp& nlp, const IpoptOptions& options, const NlpProgressCallback& progress,
                     int* derivative_errors) {
  options.validate();
  if (!nlp.frozen()) nlp.freeze();
  const auto start = std::chrono::steady_clock::now();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  Ipopt::SmartPtr<Ipopt::OptionsList> opt = app->Options();
  bool ok = opt->SetStringValue("sb", "yes");
  ok = ok && opt->SetIntegerValue("print_level", options.print_level);
  ok = ok && opt->SetNumericValue("tol", options.tol);
  ok = ok && opt->SetNumericValue("constr_viol_tol", options.constr_viol_tol);
  ok = ok && opt->SetNumericValue("acceptable_tol", options.acceptable_tol);
  ok = ok && opt->SetIntegerValue("acceptable_iter", options.acceptable_iter);
  ok = ok && opt->SetIntegerValue("max_iter", options.max_iter);
  ok = ok && opt->SetStringValue("mu_strategy", options.mu_strategy);
  ok = ok && opt->SetStringValue("linear_solver", options.linear_solver);
  if (options.linear_solver == "mumps") ok = ok && opt->SetIntegerValue("mumps_pivot_order", options.mumps_pivot_order);
  ok = ok && opt->SetStringValue("nlp_scaling_method", options.nlp_scaling_method);
  ok = ok && opt->SetNumericValue("nlp_lower_bound_inf", -kIpoptInf);
  ok = ok && opt->SetNumericValue("nlp_upper_bound_inf", kIpoptInf);
  if (options.hessian == HessianMode::kLimitedMemory) {
    ok = ok && opt->SetStringValue("hessian_approximation", "limited-memory");
    ok = ok && opt->SetIntegerValue("limited_memory_max_history", options.limited_memory_max_history);
  } else {
    ok = ok && opt->SetStringValue("hessian_approximation", "exact");
  }
  if (options.derivative_test) {
    ok = ok && opt->SetStringValue("derivative_test", "first-order");
    ok = ok && opt->SetNumericValue("derivative_test_tol", options.derivative_test_tol);
    ok = ok && opt->SetStringValue("derivative_test_print_all", "no");
    // At the starting point itself: Ipopt otherwise checks at a random point up to 10 away from it (clamped to
    // the bounds), far outside the region where the problem's curvature is moderate and its forward differences
    // (perturbation 1e-8) are accurate to derivative_test_tol.
    ok = ok && opt->SetNumericValue("point_perturbation_radius", 0.0);
  }
  for (const auto& [name, value] : options.extra) {
    // Ipopt types its options: try a number, then an integer, then a string.
    char* end = nullptr;
    const long as_int = std::strtol(value.c_str(), &end, 10);
    const bool is_int = end != value.c_str() && *end == '\0';
    const double as_num = std::strtod(value.c_str(), &end);
    const bool is_num = end != value.c_str() && *end == '\0';
    bool set = false;
    if (is_int) set = opt->SetIntegerValue(name, static_cast<Ipopt::Index>(as_int), true, true);
    if (!set && is_num) set = opt->SetNumericValue(name, as_num, true, true);
    if (!set) set = opt->SetStringValue(name, value, true, true);
    if (!set) throw std::invalid_argument("ipopt options: Ipopt rejects option '" + name + "' = '" + value + "'");
  }
  if (!ok) throw std::invalid_argument("ipopt options: Ipopt rejected an option (see IpoptOptions)");
  std::string journal_text;
  if (options.derivative_test) {
    Ipopt::SmartPtr<Ipopt::Journal> j = new StringJournal(&journal_text);
    j->SetAllPrintLevels(Ipopt::J_WARNING);
    app->Jnlst()->AddJournal(j);
  }
  std::istringstream no_options_file;
  if (app->Initialize(no_options_file) != Ipopt::Solve_Succeeded) {
    throw std::invalid_argument("ipopt options: Ipopt failed to initialise with these options");
  }
  auto* adapter = new NlpAdapter(nlp, options, progress, start);
  const Ipopt::SmartPtr<Ipopt::TNLP> tnlp = adapter;
  const Ipopt::ApplicationReturnStatus status = app->OptimizeTNLP(tnlp);
  if (adapter->error()) std::rethrow_exception(adapter->error());

  NlpResult r;
  StatusText st = describe(status);
  if (status == Ipopt::User_Requested_Stop && adapter->timeLimit()) {
    st = {NlpStatus::kTimeLimit, "User_Requested_Stop", "the wall-time limit was reached; the last iterate is kept"};
  }
  r.status = st.status;
  r.solver_status = st.name;
  r.explanation = st.explanation;
  const Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics();
  r.iterations = Ipopt::IsValid(stats) ? stats->IterationCount() : adapter->iterations();
  r.x = adapter->x();
  r.lambda = adapter->lambda();
  r.objective = nlp.objective(r.x);
  r.max_violation = nlp.maxViolation(r.x, &r.worst_row);
  r.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (derivative_errors != nullptr) {
    *derivative_errors = -1;
    int count = 0;
    if (journal_text.find("No errors detected by derivative checker") != std::string::npos) {
      *derivative_errors = 0;
    } else if (const auto pos = journal_text.find("Derivative checker detected"); pos != std::string::npos &&
               std::sscanf(journal_text.c_str() + pos, "Derivative checker detected %d error", &count) == 1) {
      *derivative_errors = count;
    }
  }
  return r;
}

std::string ipoptVersion() {
#ifdef IPOPT_VERSION
  return IPOPT_VERSION;
#else
  return "3.11";
#endif
}

}  // namespace locoman::qp
