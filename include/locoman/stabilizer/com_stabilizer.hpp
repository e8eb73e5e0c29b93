#pragma once
/// \file
/// \brief The CoM-correction QP of the low-level teleoperation mode (Penco et al.'s LIP corrector): each tick,
/// choose the ZMP z (2-D) that makes the one-step Euler LIP velocity track the reference CoM velocity, with z
/// inside the current support polygon.
///
/// Per axis i (x, y), with k = g / h, T = dt, measured CoM x and velocity xdot (the MEASURED ones on both axes;
/// the authors' y axis used the desired CoM, a bug):
///
///     xdot_next = xdot + T k (x - z)                     (Euler LIP step)
///     minimise  sum_i (xdot_ref,i - xdot_next,i)^2 + lambda_i (z_i - c_i)^2
///     subject to z in the support polygon                (n_k' z <= d_k: rows coupling x and y)
///                or its bounding box                     (per-axis bounds, the paper's form)
///
/// c is the polygon's area centroid (lambda regularises the ZMP towards the middle of the support). With
/// H_i = (Tk)^2 + lambda_i the unconstrained minimiser is z*_i = ((Tk)^2 zreq_i + lambda_i c_i) / H_i, where
/// zreq = x - (xdot_ref - xdot) / (Tk) is the ZMP that tracks the reference exactly; the constrained minimiser
/// is the H-weighted projection of z* onto the polygon (the clamp of z* per axis in the bounding-box form).
///
/// The ZMP-velocity variant (the authors' LIPvelThread, a dynamic extension): the decision variable is
/// zdot, z = z_prev + T zdot, the cost regularises lambda_v,i zdot_i^2, and the polygon constrains z.
///
/// Outputs: xdot_next (the stabilised CoM velocity), x_next = x + T xdot_next, the chosen z, and the LIP ZMP of
/// the unstabilised reference x_ref - xddot_ref / k.
///
/// The QP is built once through the problem-description layer (qp::ProblemBuilder) and solved by a solver chosen
/// by name; step() is noexcept and allocation-free. A failed or inaccurate solve falls back to the closed form
/// (counted); a non-finite input or an empty polygon holds the last output with zero velocity (counted).

#include <Eigen/Core>
#include <memory>
#include <string>

#include "locoman/qp/builder.hpp"
#include "locoman/qp/solver.hpp"
#include "locoman/stabilizer/support_polygon.hpp"

namespace locoman::stabilizer {

/// \brief The decision variable of the QP.
enum class Variable {
  kZmp,          ///< z (the authors' LIPThread)
  kZmpVelocity,  ///< zdot with z = z_prev + T zdot (the authors' LIPvelThread)
};

/// \brief How the support polygon bounds the ZMP.
enum class SupportConstraint {
  kPolygon,      ///< the convex polygon itself: up to 8 rows coupling x and y (default; exact support)
  kBoundingBox,  ///< its axis-aligned bounding box per axis (the paper's decoupled form; conservative only for
                 ///< axis-aligned side-by-side feet: with rotated or staggered feet it admits ZMPs outside)
};

/// \brief "zmp" / "zmp_velocity"; "polygon" / "bounding_box". parse* return false for unknown names.
[[nodiscard]] const char* toString(Variable v) noexcept;
[[nodiscard]] const char* toString(SupportConstraint c) noexcept;
[[nodiscard]] bool parseVariable(const std::string& name, Variable& out) noexcept;
[[nodiscard]] bool parseSupportConstraint(const std::string& name, SupportConstraint& out) noexcept;

/// \brief Settings; validate() throws std::invalid_argument naming the field, expected and actual values.
struct StabilizerSettings {
  double com_height = 0.53;  ///< h, m (iCub's LIP height, field notes section 7)
  double gravity = 9.81;     ///< g, m/s^2
  double dt = 0.01;          ///< T, s: the tick of the stabiliser
  Variable variable = Variable::kZmp;
  SupportConstraint constraint = SupportConstraint::kPolygon;
  /// lambda (x, y) of the ZMP variant, 1/s^2; the (x 1 : y 2) ratio of the authors' reg_factor_zmp. Compare
  /// with (T g / h)^2 = 0.034 1/s^2 at T = 0.01 s: these defaults shift z* by 0.3 % and 0.6 % towards c.
  Eigen::Vector2d regularisation = Eigen::Vector2d(1e-4, 2e-4);
  /// lambda_v (x, y) of the ZMP-velocity variant, dimensionless; compare with (T^2 g / h)^2 = 3.4e-6 at 0.01 s.
  Eigen::Vector2d velocity_regularisation = Eigen::Vector2d(1e-8, 2e-8);
  /// CoM position feedback (1/s): xdot_ref <- xdot_ref + gain (x_ref - x). 0 is the paper's law, which tracks
  /// velocity only: the regularisation and every saturated tick leave a position error that nothing removes
  /// (2.2 cm after 600 s of a slow sway in ComStabilizer.PositionFeedbackRemovesTheDriftOfTheVelocityOnlyLaw,
  /// 3.5 mm with 1/s), and a CoM that drifts to the support's edge diverges.
  double position_gain = 1.0;
  std::string solver = "active_set";  ///< any qp::makeSolver() name
  int max_iterations = 50;            ///< of the QP solver
  /// A QP solution farther than this outside the polygon (m) is rejected: the closed form is used instead.
  double feasibility_tolerance = 1e-7;
  void validate() const;
};

/// \brief One tick's input. World ground-plane coordinates (x, y): m, m/s, m/s^2.
struct StabilizerInput {
  Eigen::Vector2d reference_com = Eigen::Vector2d::Zero();
  Eigen::Vector2d reference_com_velocity = Eigen::Vector2d::Zero();
  Eigen::Vector2d reference_com_acceleration = Eigen::Vector2d::Zero();
  Eigen::Vector2d measured_com = Eigen::Vector2d::Zero();
  Eigen::Vector2d measured_com_velocity = Eigen::Vector2d::Zero();
};

enum class StabilizerStatus {
  kSolved,    ///< the QP solution
  kFallback,  ///< the QP failed or was inaccurate: the closed form
  kHeld,      ///< invalid input (non-finite, empty polygon): the last output held, velocity zero
};
[[nodiscard]] const char* toString(StabilizerStatus s) noexcept;

struct StabilizerOutput {
  Eigen::Vector2d com_velocity = Eigen::Vector2d::Zero();  ///< xdot_next, m/s
  Eigen::Vector2d com = Eigen::Vector2d::Zero();           ///< x_next = x + T xdot_next, m
  Eigen::Vector2d zmp = Eigen::Vector2d::Zero();           ///< the chosen z, m
  Eigen::Vector2d zmp_velocity = Eigen::Vector2d::Zero();  ///< (z - z_prev) / T, m/s
  /// The LIP ZMP of the unstabilised reference, x_ref - xddot_ref / k (m): what the retargeted motion asks for.
  Eigen::Vector2d zmp_reference = Eigen::Vector2d::Zero();
  /// The ZMP that tracks xdot_ref in one step, x - (xdot_ref - xdot) / (T k) (m): z when unconstrained, lambda 0.
  Eigen::Vector2d zmp_required = Eigen::Vector2d::Zero();
  bool saturated = false;  ///< a support constraint is active (z on the polygon's boundary)
  StabilizerStatus status = StabilizerStatus::kHeld;
  qp::Status qp_status = qp::Status::kInvalidInput;
  int qp_iterations = 0;
};

struct StabilizerCounters {
  long ticks = 0;
  long solved = 0;
  long fallbacks = 0;  ///< QP failures answered by the closed form
  long held = 0;       ///< invalid inputs answered by holding
};

/// \brief The closed form of one tick (the reference of the tests and the fallback): returns z and writes
/// nothing else. `previous_zmp` is used by the ZMP-velocity variant. Allocation-free.
[[nodiscard]] Eigen::Vector2d closedFormZmp(const StabilizerSettings& settings, const StabilizerInput& input,
                                            const SupportPolygon& support,
                                            const Eigen::Vector2d& previous_zmp) noexcept;

/// \brief The CoM stabiliser. configure() allocates and may throw; step() is noexcept and allocation-free.
class ComStabilizer {
 public:
  ComStabilizer();
  ~ComStabilizer();
  ComStabilizer(ComStabilizer&&) noexcept;
  ComStabilizer& operator=(ComStabilizer&&) noexcept;

  /// \brief Builds the QP and sets up the solver. Throws std::invalid_argument for bad settings.
  void configure(const StabilizerSettings& settings);
  /// \brief Forgets the previous ZMP and the held output (the next valid tick starts afresh). Counters stay.
  void reset() noexcept;
  /// \brief One tick. Requires configure().
  void step(const StabilizerInput& input, const SupportPolygon& support, StabilizerOutput& output) noexcept;

  [[nodiscard]] const StabilizerSettings& settings() const noexcept { return settings_; }
  [[nodiscard]] const StabilizerCounters& counters() const noexcept { return counters_; }
  /// \brief The QP as last solved (for tests and inspection).
  [[nodiscard]] const qp::Problem& problem() const noexcept { return qp_.problem(); }

 private:
  void hold(const StabilizerInput& input, const SupportPolygon& support, StabilizerOutput& output) noexcept;

  StabilizerSettings settings_;
  bool configured_ = false;
  qp::StructuredProblem qp_;
  qp::CostTermId cost_;
  qp::ConstraintTermId support_rows_;
  std::unique_ptr<qp::Solver> solver_;
  Eigen::VectorXd hessian_, gradient_, a_values_, lower_, upper_;
  Eigen::Vector2d previous_zmp_ = Eigen::Vector2d::Zero();
  bool has_previous_ = false;
  Eigen::Vector2d held_com_ = Eigen::Vector2d::Zero();
  StabilizerCounters counters_;
};

}  // namespace locoman::stabilizer
