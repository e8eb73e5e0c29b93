#pragma once
/// \file
/// \brief IS-MPC gait generation (Scianca, De Simone, Lanari, Oriolo, T-RO 2020) from reference velocities.
///
/// Every delta the generator (1) plans the candidate footsteps over T_p (timing rule, QP1, QP2:
/// footstep_planner.hpp), (2) solves the IS-MPC QP over T_c = C delta with the ZMP trajectory of both axes and the
/// positions of the footsteps that fall inside T_c as variables (cost: ZMP velocities squared plus beta times the
/// distance to the candidates; constraints: the ZMP inside the footprint box rotated by theta_j in single support
/// and the box moving from one footstep to the next in double support, x and y coupled; the kinematic box between
/// consecutive footsteps in the previous footstep's frame; the stability constraint with the selected tail), and
/// (3) integrates the first sample of the LIP exactly. A footstep is fixed from the moment its swing starts.
///
/// QP variables: the ZMP positions z_1..z_C of the horizon samples (the ZMP velocities are (z_i - z_{i-1}) / delta,
/// z_0 the current ZMP: the same optimum as with velocity variables), stored in ring order (sample s in slot
/// s mod C) so that a sample keeps its row and variable while it is in the horizon and the warm-started working set
/// carries over; the ZMP rows are then sparse (the ZMP and the footsteps of that sample's box) and the cost is
/// banded. Anticipative tail: after T_c the ZMP is conjectured at the centre of the support box of the planned
/// footsteps (the footstep variables themselves where they are variables, so the stability row involves them), held
/// after T_p; standing, it stays where the horizon leaves it. This tail is the continuation the next ticks see,
/// which keeps the QP recursively feasible (T-RO 2020, Prop. 5): no infeasible tick in 10 minutes of random
/// commands at T_p = 1.5 s (tests/unit/gait/gait_generator_test.cpp).
///
/// Start: from standing (ZMP box between the feet), a nonzero command starts an initial double support in which
/// the box moves to the first support foot. Stop: when the command is zero the next step closes the feet at the
/// nominal distance, the box then moves back between the feet, and the robot stands.
///
/// Real-time contract: configure() allocates; step() allocates nothing, never throws, and on a failed solve keeps
/// the previous ZMP plan (its next sample, counted); a failed warm-started solve is first retried from scratch.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/gait/footstep_planner.hpp"
#include "locoman/gait/lip.hpp"
#include "locoman/gait/stability.hpp"
#include "locoman/gait/swing.hpp"
#include "locoman/qp/builder.hpp"
#include "locoman/qp/solver.hpp"

namespace locoman::gait {

/// \brief The IS-MPC objective's footstep part.
/// - kCandidates (T-RO 2020): beta ||f - f_hat||^2, the footsteps pulled to QP2's candidates.
/// - kVelocity (the seed paper, Scianca et al., Humanoids 2016, Sect. V): w (v_ave - v_ref)^2 per axis, v_ave the
///   LIP's CoM velocity averaged over the first nu samples of the horizon, v_ref the command in the world frame
///   (rotated by the robot's heading, the mean yaw of the two latest footsteps); the footsteps are free within the
///   kinematic box and the ZMP rows, held to the candidates only by a small regularisation (the seed paper has
///   none; the active-set solver needs a positive definite Hessian).
enum class MpcObjective { kCandidates, kVelocity };
[[nodiscard]] bool parseObjective(std::string_view text, MpcObjective& out) noexcept;
[[nodiscard]] const char* toString(MpcObjective objective) noexcept;

struct GaitSettings {
  double com_height = 0.53;                 ///< h, m
  double gravity = 9.81;                    ///< m/s^2
  double dt = 0.01;                         ///< delta, s
  double control_horizon = 1.0;             ///< T_c, s (C = T_c / delta)
  Tail tail = Tail::kAnticipative;
  double zmp_box_x = 0.06;                  ///< d_z,x, m, centred on the sole frame
  double zmp_box_y = 0.04;                  ///< d_z,y, m
  double beta = 1e4;                        ///< weight of the footstep term (objective kCandidates)
  MpcObjective objective = MpcObjective::kCandidates;
  double velocity_weight = 1e4;             ///< w, s^2/m^2 (kVelocity; the seed paper's NAO value)
  /// nu, the samples averaged (kVelocity), <= C; 0: C, the whole control horizon. The seed paper averages the first
  /// 5 (NAO, 0.3 s steps); at iCub's 0.8 s steps that window ends before the footsteps act, and the robot drifted
  /// sideways by 0.59 m in 19 s of straight walking with 44 failed solves (docs/walking_envelope.md).
  int velocity_samples = 0;
  double velocity_footstep_weight = 1e-2;   ///< the footstep term's weight under kVelocity (replaces beta)
  double double_support_fraction = 0.4;     ///< T_ds / T_s
  double initial_double_support = 1.0;      ///< s, the first double support when starting to walk
  double swing_apex = 0.025;                ///< m
  double max_zmp_velocity = 0.5;            ///< m/s, used for the T-RO recursive-feasibility bound on T_p
  std::string solver = "active_set";
  /// m: reinitialise() resets the LIP's CoM and velocity to the measured (estimated) ones when its CoM is farther
  /// than this from the measured one; 0: never.
  double reinit_threshold = 0.0;
  FootstepPlannerSettings footsteps;
  /// \brief Throws std::invalid_argument naming the field.
  void validate() const;
  /// \brief The sufficient bound of T-RO eq. 28 on both axes: T_p >= T_c + (1/eta) log(2 v_z,max / (eta d_z)), s,
  /// d_z = min(d_z,x, d_z,y).
  [[nodiscard]] double previewBound() const;
};

enum class Support { kLeft, kRight, kDouble };
[[nodiscard]] const char* toString(Support s) noexcept;

/// \brief A footstep of the output: the world pose of that foot's sole frame and when it is in contact there.
struct Footstep {
  int index = 0;
  Side side = Side::kLeft;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  ///< m
  double theta = 0.0;                                  ///< rad
  double t_start = 0.0;                                ///< s, contact begins (0 for the initial feet)
  double t_end = -1.0;                                 ///< s, contact ends (lift-off); < 0 while in contact
};

/// \brief The generator's output for one delta.
struct GaitSample {
  double t = 0.0;                                             ///< s, time of this sample (after integration)
  Eigen::Vector3d com = Eigen::Vector3d::Zero();              ///< m, world
  Eigen::Vector3d com_velocity = Eigen::Vector3d::Zero();     ///< m/s
  Eigen::Vector3d com_acceleration = Eigen::Vector3d::Zero(); ///< m/s^2
  Eigen::Vector2d zmp = Eigen::Vector2d::Zero();              ///< m
  Support support = Support::kDouble;
  bool swinging = false;
  Side swing_side = Side::kLeft;
  SwingSample swing;                                          ///< valid while swinging
  Eigen::Vector2d zmp_box_centre = Eigen::Vector2d::Zero();   ///< m: the support region's box at this time
  double zmp_box_theta = 0.0;                                 ///< rad
  qp::Status status = qp::Status::kSolved;
  double solve_time = 0.0;                                    ///< s
  bool saturated = false;                                     ///< the command was saturated (QP1/QP2 bounds)
};

class GaitGenerator {
 public:
  GaitGenerator();
  ~GaitGenerator();
  /// \brief Sets up every QP and buffer. Feet: the initial world poses of the left and right sole frames.
  /// The CoM starts at rest above the midpoint, ZMP at the midpoint. Throws std::invalid_argument.
  void configure(const GaitSettings& settings, const Eigen::Vector3d& left_foot_xy_theta,
                 const Eigen::Vector3d& right_foot_xy_theta, std::size_t max_footsteps = 4096);
  /// \brief Advances by delta with the commands. Allocation-free, never throws.
  const GaitSample& step(const CommandSchedule& commands) noexcept;
  /// \brief Starts afresh, standing, with the feet at the given sole poses (x, y, yaw) and the CoM at rest at `com`
  /// (the ZMP under it), at time t0 (s; the commands are read at t0 onwards): what configure() leaves, without
  /// allocating. The footstep history restarts with the two feet.
  void reset(const Eigen::Vector3d& left_foot_xy_theta, const Eigen::Vector3d& right_foot_xy_theta,
             const Eigen::Vector2d& com, double t0) noexcept;
  /// \brief The LIP re-initialised from a measured (or estimated) CoM when the two drift apart: if the LIP's CoM is
  /// farther than settings().reinit_threshold (m, > 0) from `com`, its CoM and velocity become `com` and
  /// `com_velocity` (T-RO Sect. V: the IS-MPC is initialised from the measured CoM); the ZMP is kept, and the next
  /// step() re-plans from the new DCM. Returns whether it did (counted). Allocation-free, never throws; a
  /// non-finite measurement is ignored.
  bool reinitialise(const Eigen::Vector2d& com, const Eigen::Vector2d& com_velocity) noexcept;
  [[nodiscard]] int reinitialisations() const noexcept { return reinitialisations_; }
  /// \brief Standing: no step in progress or planned (a zero command after the stop's last double support).
  [[nodiscard]] bool standing() const noexcept;

  [[nodiscard]] const std::vector<Footstep>& footsteps() const noexcept { return footsteps_; }
  /// \brief The footsteps planned after the one in progress, as of the last step(), oldest first: the IS-MPC's
  /// footstep variables as solved where they fall inside T_c, QP2's candidates beyond it (none while standing or
  /// stopping). Copies at most `max` into `out` and returns how many. Allocation-free.
  int plannedFootsteps(PlannedFootstep* out, int max) const noexcept;
  [[nodiscard]] const GaitSettings& settings() const noexcept { return settings_; }
  [[nodiscard]] int controlSamples() const noexcept { return C_; }
  [[nodiscard]] int previewSamples() const noexcept { return P_; }
  [[nodiscard]] int qpFailures() const noexcept { return qp_failures_; }
  [[nodiscard]] int saturations() const noexcept { return saturations_; }
  [[nodiscard]] double time() const noexcept { return t_; }
  [[nodiscard]] const LipState& stateX() const noexcept { return x_; }
  [[nodiscard]] const LipState& stateY() const noexcept { return y_; }
  /// \brief The IS-MPC QP of the last step() (values as solved), for diagnostics and cross-checks.
  [[nodiscard]] const qp::Problem& lastProblem() const noexcept;
  /// \brief The solver's result for it (the cold retry's when the warm-started solve failed).
  [[nodiscard]] const qp::Solver& lastSolver() const noexcept;


 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  GaitSettings settings_;
  int C_ = 0, P_ = 0;
  double t_ = 0.0;
  LipState x_, y_;
  std::vector<Footstep> footsteps_;
  GaitSample sample_;
  int qp_failures_ = 0;
  int saturations_ = 0;
  int reinitialisations_ = 0;
};

}  // namespace locoman::gait
