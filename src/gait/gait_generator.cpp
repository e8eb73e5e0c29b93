#include "locoman/gait/gait_generator.hpp"

#include "gait/kinematic_box.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

namespace locoman::gait {

namespace {

constexpr double kInfTime = 1e30;

bool isZero(const VelocityCommand& c) noexcept {
  return std::abs(c.vx) < 1e-9 && std::abs(c.vy) < 1e-9 && std::abs(c.omega) < 1e-9;
}

double wrapNear(double angle, double reference) noexcept {
  while (angle - reference > M_PI) angle -= 2.0 * M_PI;
  while (angle - reference < -M_PI) angle += 2.0 * M_PI;
  return angle;
}

// A footstep in the timeline: fixed (known pose) or the k-th MPC footstep variable (candidate pose known).
struct Ref {
  bool variable = false;
  int k = -1;
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double theta = 0.0;
};

enum class SegmentKind { kSingle, kDouble, kStand };

struct Segment {
  double t0 = 0.0, t1 = kInfTime;
  SegmentKind kind = SegmentKind::kStand;
  Ref a, b;
};

// The box at time tau: centre = fixed part + sum of weights times variable footsteps.
struct BoxAt {
  Eigen::Vector2d fixed = Eigen::Vector2d::Zero();
  int k0 = -1, k1 = -1;  // variable footsteps involved
  double w0 = 0.0, w1 = 0.0;
  double theta = 0.0;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // with the candidates for the variables
  bool standing = false;  // the box of a standing phase (it does not move any more)
};

// The same support box (same footsteps, weights and orientation).
bool sameBox(const BoxAt& a, const BoxAt& b) noexcept {
  return a.k0 == b.k0 && a.k1 == b.k1 && a.w0 == b.w0 && a.w1 == b.w1 && a.theta == b.theta &&
         a.fixed == b.fixed;
}

}  // namespace

const char* toString(Support s) noexcept {
  switch (s) {
    case Support::kLeft:
      return "left";
    case Support::kRight:
      return "right";
    case Support::kDouble:
      return "double";
  }
  return "double";
}

bool parseObjective(std::string_view text, MpcObjective& out) noexcept {
  if (text == "candidates") {
    out = MpcObjective::kCandidates;
  } else if (text == "velocity") {
    out = MpcObjective::kVelocity;
  } else {
    return false;
  }
  return true;
}

const char* toString(MpcObjective objective) noexcept {
  return objective == MpcObjective::kVelocity ? "velocity" : "candidates";
}

void GaitSettings::validate() const {
  if (!(reinit_threshold >= 0.0) || !std::isfinite(reinit_threshold)) {
    throw std::invalid_argument("gait settings: reinit_threshold must be >= 0 m and finite, got " +
                                std::to_string(reinit_threshold));
  }
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("gait settings: ") + name + " must be positive, got " + std::to_string(v));
    }
  };
  positive(com_height, "com_height");
  positive(gravity, "gravity");
  positive(dt, "dt");
  positive(control_horizon, "control_horizon");
  positive(zmp_box_x, "zmp_box_x");
  positive(zmp_box_y, "zmp_box_y");
  positive(beta, "beta");
  positive(velocity_weight, "velocity_weight");
  positive(velocity_footstep_weight, "velocity_footstep_weight");
  if (objective == MpcObjective::kVelocity) {
    const long C = std::lround(control_horizon / dt);
    if (velocity_samples < 0 || velocity_samples > C) {
      throw std::invalid_argument("gait settings: velocity_samples must be in [0, C = " + std::to_string(C) +
                                  "] (C = T_c / delta; 0: C), got " + std::to_string(velocity_samples));
    }
  }
  positive(initial_double_support, "initial_double_support");
  positive(max_zmp_velocity, "max_zmp_velocity");
  if (!(double_support_fraction > 0.0 && double_support_fraction < 1.0)) {
    throw std::invalid_argument("gait settings: double_support_fraction must be in (0, 1), got " +
                                std::to_string(double_support_fraction));
  }
  if (!(swing_apex >= 0.0)) throw std::invalid_argument("gait settings: swing_apex must be >= 0");
  footsteps.validate();
  if (footsteps.preview < control_horizon) {
    throw std::invalid_argument("gait settings: the preview T_p = " + std::to_string(footsteps.preview) +
                                " s must be at least the control horizon T_c = " + std::to_string(control_horizon) +
                                " s");
  }
}

double GaitSettings::previewBound() const {
  const double eta = std::sqrt(gravity / com_height);
  // Per axis; the smaller box side gives the longer bound.
  const double d_z = std::min(zmp_box_x, zmp_box_y);
  return control_horizon + std::max(0.0, std::log(2.0 * max_zmp_velocity / (eta * d_z)) / eta);
}

struct GaitGenerator::Impl {
  enum class Mode { kStanding, kStarting, kWalking, kStopping };
  Mode mode = Mode::kStanding;
  Lip lip;
  StabilityConstraint stability;
  FootstepPlanner planner;
  std::vector<PlannedFootstep> plan;
  int plan_count = 0;      // planned steps kept (after stop truncation)
  bool plan_closes = false;  // the last kept step is a closing step followed by a stop
  bool closing = false;      // the step in progress is the closing step
  bool swinging = false;     // in single support: the swing target is still an MPC variable (k = 0)
  Eigen::Vector2d target_candidate = Eigen::Vector2d::Zero();
  // MPC footstep variables of this tick: candidate, side, orientation, and the previous footstep's pose.
  struct Var {
    bool used = false;
    Side side = Side::kLeft;
    Eigen::Vector2d candidate = Eigen::Vector2d::Zero();
    double theta = 0.0;
    double prev_theta = 0.0;
    bool prev_fixed = true;
    Eigen::Vector2d prev_position = Eigen::Vector2d::Zero();
  };
  std::vector<Var> vars;
  // Indices into footsteps_.
  int left = 0, right = 1;  // the latest footstep of each side
  int support = 1, swing_from = 0, target = -1;
  double phase_start = 0.0, ss_end = 0.0, phase_end = 0.0;
  // Timeline.
  std::vector<Segment> segments;
  int num_segments = 0;
  // QP: [z_x (C), z_y (C), f_x (F), f_y (F)]. z holds the ZMP positions of the horizon samples
  // k+1..k+C in ring order (sample s in slot s mod C), so a row or variable keeps its index while
  // its sample stays in the horizon and the solver's warm-started working set refers to the same
  // samples from one tick to the next.
  int F = 0;
  long tick = 0;  // k: t = k delta
  qp::StructuredProblem mpc;
  qp::CostTermId cost;
  qp::ConstraintTermId zmp_rows, kinematic_rows, stability_rows[2];
  std::unique_ptr<qp::Solver> solver;
  std::unique_ptr<qp::Solver> cold_solver;  // retried from scratch when the warm solve fails
  const qp::Solver* last_solver = nullptr;
  Eigen::VectorXd decay;  // exp(-i eta delta), i = 0..P
  Eigen::VectorXd h, g, a_zmp, l_zmp, u_zmp, a_kin, l_kin, u_kin, a_stab, bound1;
  Eigen::VectorXd z_plan_x, z_plan_y, tail_x, tail_y;  // the last solved ZMP positions (ring order)
  long plan_end = -1;  // absolute index of the last sample of the last solved horizon
  bool have_previous = false;

  void buildTimeline(double t, const std::vector<Footstep>& feet, const GaitSettings& s) noexcept;
  BoxAt boxAt(double tau) const noexcept {
    int from = 0;
    return boxAt(tau, from);
  }
  // The same, for a non-decreasing sequence of times: the search for the segment starts at `from`
  // (0 at first), which is then moved to the segment found.
  BoxAt boxAt(double tau, int& from) const noexcept;
  // The ring slot of absolute sample index s.
  [[nodiscard]] static int slot(long s, int C) noexcept { return static_cast<int>(s % C); }
  // Hessian values and the ZMP part of the gradient for tick k (current ZMP z0x, z0y).
  void setCostValues(int C, const GaitSettings& s, long k, double z0x, double z0y) noexcept;
  // Stability coefficients on the ring for tick k.
  void setStabilityValues(int C, long k, double dt) noexcept;
  // The seed paper's velocity term (objective kVelocity): per axis v_ave = sum_a vel_r[a-1] z_{k+a} (a = 1..nu)
  // + vel_state . (x_c, xdot_c, x_z) (the current state; its x_z term includes the -m_0 z_k / delta of the first
  // ZMP velocity), from the exact LIP map. Two auxiliary variables hold v_ave in the heading frame (along, across),
  // tied to the ZMP variables by two equality rows, so that the rank-one terms of the average keep the Hessian
  // banded whatever nu is.
  int nu = 0;
  int vel_var = -1;  // the first auxiliary variable's index (kVelocity), after the footsteps
  Eigen::VectorXd vel_r;
  Eigen::Vector3d vel_state = Eigen::Vector3d::Zero();
  qp::ConstraintTermId velocity_rows;
  Eigen::VectorXd a_vel, b_vel;
};

void GaitGenerator::Impl::setCostValues(int C, const GaitSettings& s, long k, double z0x,
                                        double z0y) noexcept {
  const double w = 2.0 / (s.dt * s.dt);
  const int newest = slot(k + C, C), oldest = slot(k + 1, C);
  int e = 0;
  for (int axis = 0; axis < 2; ++axis) {
    for (int j = 0; j < C; ++j) h[e++] = j == newest ? w : 2.0 * w;
    // The link from slot j to slot j+1 (mod C) exists unless j is the newest sample (the ring's
    // open end).
    for (int j = 0; j + 1 < C; ++j) h[e++] = (j != newest || C == 2) ? -w : 0.0;
    if (C >= 3) h[e++] = newest != C - 1 ? -w : 0.0;
  }
  const double wf = s.objective == MpcObjective::kVelocity ? s.velocity_footstep_weight : s.beta;
  for (int j = 0; j < 2 * F; ++j) h[e++] = 2.0 * wf;
  if (s.objective == MpcObjective::kVelocity) {
    h[e++] = 2.0 * s.velocity_weight;  // the average velocity along the heading
    h[e++] = 2.0 * s.velocity_weight;  // across it
  }
  g.head(2 * C).setZero();
  g[oldest] = -w * z0x;
  g[C + oldest] = -w * z0y;
}

void GaitGenerator::Impl::setStabilityValues(int C, long k, double dt) noexcept {
  // sum_i c_i (z_{k+i+1} - z_{k+i}) / delta by parts: (c_{i-1} - c_i) / delta on z_{k+i}, i < C,
  // c_{C-1} / delta on z_{k+C}; the term -c_0 z_k / delta of the current ZMP goes to the bound.
  const Eigen::VectorXd& c = stability.coefficients();
  for (int i = 1; i <= C; ++i) a_stab[slot(k + i, C)] = (i < C ? c[i - 1] - c[i] : c[C - 1]) / dt;
  a_stab.tail(a_stab.size() - C).setZero();
}

GaitGenerator::GaitGenerator() : impl_(std::make_unique<Impl>()) {}
const qp::Problem& GaitGenerator::lastProblem() const noexcept { return impl_->mpc.problem(); }
const qp::Solver& GaitGenerator::lastSolver() const noexcept { return *impl_->last_solver; }
GaitGenerator::~GaitGenerator() = default;

void GaitGenerator::configure(const GaitSettings& settings, const Eigen::Vector3d& left_foot,
                              const Eigen::Vector3d& right_foot, std::size_t max_footsteps) {
  settings.validate();
  settings_ = settings;
  auto& d = *impl_;
  d = Impl{};
  C_ = static_cast<int>(std::lround(settings.control_horizon / settings.dt));
  P_ = static_cast<int>(std::lround(settings.footsteps.preview / settings.dt));
  d.lip = Lip(settings.com_height, settings.gravity, settings.dt);
  d.stability = StabilityConstraint(d.lip.eta(), settings.dt, C_, P_);
  FootstepPlannerSettings fs = settings.footsteps;
  fs.time_step = settings.dt;  // step timestamps on the MPC's sampling grid
  d.planner.configure(fs);
  d.plan.reserve(d.planner.maxSteps());
  d.segments.resize(2 * d.planner.maxSteps() + 8);
  footsteps_.clear();
  footsteps_.reserve(max_footsteps);
  footsteps_.push_back(Footstep{0, Side::kLeft, left_foot.head<2>(), left_foot.z(), 0.0, -1.0});
  footsteps_.push_back(Footstep{1, Side::kRight, right_foot.head<2>(), right_foot.z(), 0.0, -1.0});
  d.left = 0;
  d.right = 1;
  d.mode = Impl::Mode::kStanding;
  t_ = 0.0;
  qp_failures_ = saturations_ = 0;
  const Eigen::Vector2d mid = 0.5 * (left_foot.head<2>() + right_foot.head<2>());
  x_ = LipState{mid.x(), 0.0, mid.x()};
  y_ = LipState{mid.y(), 0.0, mid.y()};

  // The IS-MPC QP: [z_x (C), z_y (C), f_x (F), f_y (F)], z the ZMP positions of the horizon in ring
  // order (the ZMP velocities are their differences over delta; see step()).
  const double T_ss_min = (1.0 - settings.double_support_fraction) * settings.footsteps.min_step_duration;
  d.F = static_cast<int>(std::ceil(settings.control_horizon / T_ss_min)) + 2;  // + the swing target
  const int F = d.F;
  d.vars.assign(F, Impl::Var{});
  qp::ProblemBuilder b;
  const qp::Block zx = b.addVariables("zmp_x", C_);
  const qp::Block zy = b.addVariables("zmp_y", C_);
  const qp::Block fx = b.addVariables("footstep_x", F);
  const qp::Block fy = b.addVariables("footstep_y", F);
  // Cost: sum of the squared ZMP velocities = (1/delta^2) sum of the squared differences of
  // consecutive samples (a path through the ring of slots; the first sample's difference is to the
  // current ZMP), plus the footsteps. Entries per axis: the C diagonals, the links (j, j+1), then
  // the ring's closing link (0, C-1).
  std::vector<qp::Entry> hess;
  for (const qp::Block& blk : {zx, zy}) {
    for (int j = 0; j < C_; ++j) hess.emplace_back(blk.offset + j, blk.offset + j);
    for (int j = 0; j + 1 < C_; ++j) hess.emplace_back(blk.offset + j, blk.offset + j + 1);
    if (C_ >= 3) hess.emplace_back(blk.offset, blk.offset + C_ - 1);
  }
  for (const qp::Block& blk : {fx, fy}) {
    for (const auto& e : qp::diagonalEntries(blk)) hess.push_back(e);
  }
  const bool velocity = settings.objective == MpcObjective::kVelocity;
  qp::Block va;
  if (velocity) {
    va = b.addVariables("velocity_average", 2);
    d.vel_var = va.offset;
    for (const auto& e : qp::diagonalEntries(va)) hess.push_back(e);
    d.nu = settings.velocity_samples > 0 ? settings.velocity_samples : C_;
    // v_ave = (1/nu) sum_{i=1..nu} xdot_c(i), linear in the state and the ZMP velocities u_0..u_{nu-1}
    // (u_j = (z_{j+1} - z_j) / delta): its coefficients from the exact LIP map on unit inputs.
    auto average = [&](LipState s0, int unit) {
      double sum = 0.0;
      for (int i = 0; i < d.nu; ++i) {
        s0 = d.lip.step(s0, i == unit ? 1.0 : 0.0);
        sum += s0.com_velocity;
      }
      return sum / d.nu;
    };
    d.vel_state = Eigen::Vector3d(average(LipState{1.0, 0.0, 0.0}, -1), average(LipState{0.0, 1.0, 0.0}, -1),
                                  average(LipState{0.0, 0.0, 1.0}, -1));
    Eigen::VectorXd m(d.nu + 1);
    for (int j = 0; j < d.nu; ++j) m[j] = average(LipState{}, j);
    m[d.nu] = 0.0;
    // By parts: sum_j m_j (z_{j+1} - z_j) / delta = sum_{a=1..nu} (m_{a-1} - m_a) / delta z_a - m_0 z_0 / delta.
    d.vel_r.resize(d.nu);
    for (int a = 1; a <= d.nu; ++a) d.vel_r[a - 1] = (m[a - 1] - m[a]) / settings.dt;
    d.vel_state[2] -= m[0] / settings.dt;
  }
  const int n_vars = 2 * C_ + 2 * F + (velocity ? 2 : 0);
  std::vector<int> grad;
  for (int j = 0; j < n_vars; ++j) grad.push_back(j);
  d.cost = b.addCostTerm("zmp_velocity_and_footsteps", hess, grad);
  // ZMP rows of slot j: rows 2j (along the box) and 2j+1 (across): z_x[j], z_y[j] and the footstep
  // variables.
  std::vector<qp::Entry> zmp;
  for (int j = 0; j < C_; ++j) {
    for (int r = 0; r < 2; ++r) {
      const int row = 2 * j + r;
      zmp.emplace_back(row, zx.offset + j);
      zmp.emplace_back(row, zy.offset + j);
      for (int k = 0; k < F; ++k) zmp.emplace_back(row, fx.offset + k);
      for (int k = 0; k < F; ++k) zmp.emplace_back(row, fy.offset + k);
    }
  }
  d.zmp_rows = b.addConstraintTerm("zmp_in_support", 2 * C_, zmp);
  const std::vector<qp::Entry> kin = detail::kinematicBoxPattern(fx, fy, F);
  d.kinematic_rows = b.addConstraintTerm("kinematic_box", 2 * F, kin);
  for (int axis = 0; axis < 2; ++axis) {
    std::vector<qp::Entry> st;
    const qp::Block& z = axis == 0 ? zx : zy;
    const qp::Block& f = axis == 0 ? fx : fy;
    for (int j = 0; j < C_; ++j) st.emplace_back(0, z.offset + j);
    for (int k = 0; k < F; ++k) st.emplace_back(0, f.offset + k);  // the tail's footsteps
    d.stability_rows[axis] = b.addConstraintTerm(axis == 0 ? "stability_x" : "stability_y", 1, st);
  }
  if (velocity) {
    // Row r (0: along the heading, 1: across): v_r - (R(heading)' (r'z_x, r'z_y))_r = (R' c0)_r.
    std::vector<qp::Entry> vel;
    for (int r = 0; r < 2; ++r) {
      for (int j = 0; j < C_; ++j) vel.emplace_back(r, zx.offset + j);
      for (int j = 0; j < C_; ++j) vel.emplace_back(r, zy.offset + j);
      vel.emplace_back(r, va.offset + r);
    }
    d.velocity_rows = b.addConstraintTerm("velocity_average", 2, vel);
    d.a_vel = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(vel.size()));
    d.b_vel = Eigen::VectorXd::Zero(2);
  }
  d.mpc = b.build();
  d.h = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(hess.size()));
  d.g = Eigen::VectorXd::Zero(n_vars);
  d.a_zmp = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(zmp.size()));
  d.l_zmp = Eigen::VectorXd::Zero(2 * C_);
  d.u_zmp = Eigen::VectorXd::Zero(2 * C_);
  d.a_kin = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(kin.size()));
  d.l_kin = Eigen::VectorXd::Zero(2 * F);
  d.u_kin = Eigen::VectorXd::Zero(2 * F);
  d.a_stab = Eigen::VectorXd::Zero(C_ + F);
  d.decay = Eigen::VectorXd::Zero(P_ + 1);
  for (int i = 0; i <= P_; ++i) d.decay[i] = std::exp(-i * d.lip.eta() * settings.dt);
  d.bound1 = Eigen::VectorXd::Zero(1);
  d.z_plan_x = Eigen::VectorXd::Zero(C_);
  d.z_plan_y = Eigen::VectorXd::Zero(C_);
  d.tail_x = Eigen::VectorXd::Zero(P_ - C_);
  d.tail_y = Eigen::VectorXd::Zero(P_ - C_);
  d.tick = 0;
  d.plan_end = -1;
  // Values that make the problem valid for setup(): the ring at tick 0, free rows.
  d.setCostValues(C_, settings, 0, 0.0, 0.0);
  d.setStabilityValues(C_, 0, settings.dt);
  for (int axis = 0; axis < 2; ++axis) d.mpc.setConstraint(d.stability_rows[axis], d.a_stab, d.bound1, d.bound1);
  d.mpc.setConstraint(d.zmp_rows, d.a_zmp, Eigen::VectorXd::Constant(2 * C_, -qp::kInf),
                      Eigen::VectorXd::Constant(2 * C_, qp::kInf));
  d.mpc.setConstraint(d.kinematic_rows, d.a_kin, Eigen::VectorXd::Constant(2 * F, -qp::kInf),
                      Eigen::VectorXd::Constant(2 * F, qp::kInf));
  if (velocity) {
    for (int r = 0; r < 2; ++r) d.a_vel[r * (2 * C_ + 1) + 2 * C_] = 1.0;
    d.mpc.setConstraint(d.velocity_rows, d.a_vel, d.b_vel, d.b_vel);
  }
  d.solver = qp::makeSolver(settings.solver);
  qp::Settings qs;
  qs.warm_start = true;
  qs.max_iterations = 4 * (2 * C_ + 2 * F);
  d.cold_solver = qp::makeSolver(settings.solver);
  qp::Settings cold = qs;
  cold.warm_start = false;
  if (d.solver->setup(d.mpc.problem(), qs) != qp::Status::kSolved ||
      d.cold_solver->setup(d.mpc.problem(), cold) != qp::Status::kSolved) {
    throw std::invalid_argument("gait: the IS-MPC QP could not be set up with solver '" + settings.solver + "'");
  }
  d.last_solver = d.solver.get();
  sample_ = GaitSample{};
  sample_.com = Eigen::Vector3d(x_.com, y_.com, settings.com_height);
  sample_.zmp = mid;
}

void GaitGenerator::reset(const Eigen::Vector3d& left_foot, const Eigen::Vector3d& right_foot,
                          const Eigen::Vector2d& com, double t0) noexcept {
  auto& d = *impl_;
  footsteps_.clear();  // keeps the reserved capacity
  footsteps_.push_back(Footstep{0, Side::kLeft, left_foot.head<2>(), left_foot.z(), t0, -1.0});
  footsteps_.push_back(Footstep{1, Side::kRight, right_foot.head<2>(), right_foot.z(), t0, -1.0});
  d.left = 0;
  d.right = 1;
  d.support = 1;
  d.swing_from = 0;
  d.target = -1;
  d.mode = Impl::Mode::kStanding;
  d.plan_count = 0;
  d.plan_closes = false;
  d.closing = false;
  d.swinging = false;
  d.num_segments = 0;
  d.phase_start = d.ss_end = d.phase_end = t0;
  d.tick = 0;
  d.plan_end = -1;
  d.have_previous = false;
  t_ = t0;
  x_ = LipState{com.x(), 0.0, com.x()};
  y_ = LipState{com.y(), 0.0, com.y()};
  sample_ = GaitSample{};
  sample_.t = t0;
  sample_.com = Eigen::Vector3d(x_.com, y_.com, settings_.com_height);
  sample_.zmp = com;
}

bool GaitGenerator::reinitialise(const Eigen::Vector2d& com, const Eigen::Vector2d& com_velocity) noexcept {
  if (!(settings_.reinit_threshold > 0.0) || !com.allFinite() || !com_velocity.allFinite()) return false;
  if (std::hypot(x_.com - com.x(), y_.com - com.y()) <= settings_.reinit_threshold) return false;
  x_.com = com.x();
  y_.com = com.y();
  x_.com_velocity = com_velocity.x();
  y_.com_velocity = com_velocity.y();
  ++reinitialisations_;
  return true;
}

bool GaitGenerator::standing() const noexcept { return impl_->mode == Impl::Mode::kStanding; }

int GaitGenerator::plannedFootsteps(PlannedFootstep* out, int max) const noexcept {
  const int n = std::min(max, impl_->plan_count);
  for (int j = 0; j < n; ++j) out[j] = impl_->plan[static_cast<std::size_t>(j)];
  return std::max(n, 0);
}

void GaitGenerator::Impl::buildTimeline(double t, const std::vector<Footstep>& feet, const GaitSettings& s) noexcept {
  num_segments = 0;
  auto fixed = [&](int idx) {
    Ref r;
    r.position = feet[idx].position;
    r.theta = feet[idx].theta;
    return r;
  };
  auto midpoint = [&](int i0, int i1) {
    Ref r;
    r.position = 0.5 * (feet[i0].position + feet[i1].position);
    r.theta = 0.5 * (feet[i0].theta + wrapNear(feet[i1].theta, feet[i0].theta));
    return r;
  };
  auto add = [&](double t0, double t1, SegmentKind kind, const Ref& a, const Ref& b) {
    if (num_segments >= static_cast<int>(segments.size())) return;
    segments[num_segments++] = Segment{t0, t1, kind, a, b};
  };
  Ref anchor;
  double anchor_time = t;
  switch (mode) {
    case Mode::kStanding:
      add(t, kInfTime, SegmentKind::kStand, midpoint(left, right), Ref{});
      return;
    case Mode::kStopping: {
      const Ref mid = midpoint(left, right);
      add(phase_start, phase_end, SegmentKind::kDouble, fixed(support), mid);
      add(phase_end, kInfTime, SegmentKind::kStand, mid, Ref{});
      return;
    }
    case Mode::kStarting:
      add(phase_start, phase_end, SegmentKind::kDouble, midpoint(left, right), fixed(support));
      anchor = fixed(support);
      anchor_time = phase_end;
      break;
    case Mode::kWalking: {
      Ref tgt = fixed(target);
      if (swinging) {
        tgt.variable = true;
        tgt.k = 0;
      }
      add(phase_start, ss_end, SegmentKind::kSingle, fixed(support), Ref{});
      add(ss_end, phase_end, SegmentKind::kDouble, fixed(support), tgt);
      if (closing) {
        Ref mid = midpoint(left, right);  // with the target's current position
        const double t_stop = phase_end + s.double_support_fraction * s.footsteps.nominal_step_duration;
        add(phase_end, t_stop, SegmentKind::kDouble, tgt, mid);
        add(t_stop, kInfTime, SegmentKind::kStand, mid, Ref{});
        return;
      }
      anchor = tgt;
      anchor_time = phase_end;
      break;
    }
  }
  Ref prev = anchor;
  double t_prev = anchor_time;
  const int offset = (mode == Mode::kWalking && swinging) ? 1 : 0;
  for (int j = 0; j < plan_count; ++j) {
    Ref next;
    next.position = plan[j].position;
    next.theta = wrapNear(plan[j].theta, prev.theta);
    if (j + offset < F) {
      next.variable = true;
      next.k = j + offset;
    }
    const double ss = t_prev + std::round((1.0 - s.double_support_fraction) * (plan[j].t_step - t_prev) / s.dt) * s.dt;
    add(t_prev, ss, SegmentKind::kSingle, prev, Ref{});
    add(ss, plan[j].t_step, SegmentKind::kDouble, prev, next);
    prev = next;
    t_prev = plan[j].t_step;
  }
  if (plan_closes && plan_count > 0) {
    // The closing step lands: the box moves to the midpoint of the two last footsteps, then the robot stands.
    Ref before = plan_count >= 2 ? Ref{} : anchor;
    if (plan_count >= 2) {
      before.position = plan[plan_count - 2].position;
      before.theta = plan[plan_count - 2].theta;
    }
    Ref mid;
    mid.position = 0.5 * (prev.position + before.position);
    mid.theta = 0.5 * (prev.theta + wrapNear(before.theta, prev.theta));
    const double t_stop = t_prev + s.double_support_fraction * s.footsteps.nominal_step_duration;
    add(t_prev, t_stop, SegmentKind::kDouble, prev, mid);
    add(t_stop, kInfTime, SegmentKind::kStand, mid, Ref{});
  } else {
    add(t_prev, kInfTime, SegmentKind::kSingle, prev, Ref{});
  }
}

BoxAt GaitGenerator::Impl::boxAt(double tau, int& from) const noexcept {
  BoxAt out;
  // The segments are in time order (non-decreasing t1): the first one ending after tau is at or
  // after the one of an earlier time.
  int sidx = num_segments - 1;
  for (int i = std::max(0, from); i < num_segments; ++i) {
    if (tau < segments[i].t1) {
      sidx = i;
      break;
    }
  }
  from = sidx;
  const Segment& sg = segments[std::max(0, sidx)];
  auto accumulate = [&](const Ref& r, double w) {
    if (w == 0.0) return;
    out.centre += w * r.position;
    if (r.variable) {
      if (out.k0 < 0) {
        out.k0 = r.k;
        out.w0 = w;
      } else {
        out.k1 = r.k;
        out.w1 = w;
      }
    } else {
      out.fixed += w * r.position;
    }
  };
  if (sg.kind == SegmentKind::kDouble) {
    const double lambda = std::clamp((tau - sg.t0) / std::max(1e-9, sg.t1 - sg.t0), 0.0, 1.0);
    accumulate(sg.a, 1.0 - lambda);
    accumulate(sg.b, lambda);
    out.theta = (1.0 - lambda) * sg.a.theta + lambda * wrapNear(sg.b.theta, sg.a.theta);
  } else {
    accumulate(sg.a, 1.0);
    out.theta = sg.a.theta;
  }
  out.standing = sg.kind == SegmentKind::kStand;
  return out;
}

const GaitSample& GaitGenerator::step(const CommandSchedule& commands) noexcept {
  auto& d = *impl_;
  const auto& s = settings_;
  const double t = t_;
  const VelocityCommand& cmd = commands.at(t);
  const auto t_start_solve = std::chrono::steady_clock::now();

  // ---- Phase transitions at the beginning of the tick.
  if (d.mode == Impl::Mode::kStanding && !isZero(cmd)) {
    d.mode = Impl::Mode::kStarting;
    // The foot opposite to the lateral/turning direction supports first.
    const bool left_first = cmd.vy > 1e-9 || (std::abs(cmd.vy) <= 1e-9 && cmd.omega >= 0.0);
    d.support = left_first ? d.right : d.left;
    d.swing_from = left_first ? d.left : d.right;
    d.phase_start = t;
    d.phase_end = t + s.initial_double_support;
    d.plan_count = 0;
  }
  if (d.mode == Impl::Mode::kStopping && t >= d.phase_end - 1e-9) d.mode = Impl::Mode::kStanding;
  if ((d.mode == Impl::Mode::kStarting || d.mode == Impl::Mode::kWalking) && t >= d.phase_end - 1e-9) {
    if (d.mode == Impl::Mode::kWalking) {
      // The target landed at ss_end; the previous support lifts now and the target supports.
      d.swing_from = d.support;
      d.support = d.target;
    }
    if (d.plan_count == 0 || (d.mode == Impl::Mode::kWalking && d.closing)) {
      d.closing = false;
      d.mode = Impl::Mode::kStopping;
      d.phase_start = t;
      d.phase_end = t + s.double_support_fraction * s.footsteps.nominal_step_duration;
    } else if (footsteps_.size() < footsteps_.capacity()) {
      // Lift-off: the first planned footstep becomes fixed.
      const PlannedFootstep& f = d.plan[0];
      const double ss = t + std::round((1.0 - s.double_support_fraction) * (f.t_step - t) / s.dt) * s.dt;
      footsteps_[d.swing_from].t_end = t;
      Footstep fs;
      fs.index = static_cast<int>(footsteps_.size());
      fs.side = f.side;
      fs.position = f.position;
      fs.theta = f.theta;
      fs.t_start = ss;
      footsteps_.push_back(fs);  // within the reserved capacity: no allocation
      d.target = fs.index;
      if (f.side == Side::kLeft) {
        d.left = fs.index;
      } else {
        d.right = fs.index;
      }
      d.closing = d.plan_closes && d.plan_count == 1;
      d.swinging = true;
      d.target_candidate = f.position;
      d.mode = Impl::Mode::kWalking;
      d.phase_start = t;
      d.ss_end = ss;
      d.phase_end = f.t_step;
    } else {
      d.mode = Impl::Mode::kStopping;  // history full: stop safely
      d.phase_start = t;
      d.phase_end = t + s.double_support_fraction * s.footsteps.nominal_step_duration;
    }
  }

  // The swing target is an MPC variable until touch-down.
  if (d.mode == Impl::Mode::kWalking && d.swinging && t >= d.ss_end - 1e-9) d.swinging = false;

  // ---- Footstep plan over the preview.
  d.plan_count = 0;
  d.plan_closes = false;
  sample_.saturated = false;
  if (d.mode == Impl::Mode::kStarting || d.mode == Impl::Mode::kWalking) {
    const int anchor = d.mode == Impl::Mode::kStarting ? d.support : d.target;
    PlannedFootstep a;
    a.side = footsteps_[anchor].side;
    a.position = footsteps_[anchor].position;
    a.theta = footsteps_[anchor].theta;
    a.t_step = d.phase_end;
    const VelocityCommand& c_next = commands.at(d.phase_end);
    const double next = d.phase_end + d.planner.stepDuration(c_next);
    const PlanInfo pi = d.planner.plan(commands, a, t, next, d.plan);
    if (pi.orientation_saturated || pi.position_saturated) {
      sample_.saturated = true;
      ++saturations_;
    }
    // Stop rule: keep the first step that starts under a zero command (it closes the feet), drop the rest.
    int keep = pi.num_steps;
    double t_prev = d.phase_end;
    for (int j = 0; j < pi.num_steps; ++j) {
      if (isZero(commands.at(t_prev))) {
        keep = j + 1;
        d.plan_closes = true;
        break;
      }
      t_prev = d.plan[j].t_step;
    }
    if (d.closing) {
      // The step in progress is the closing step: no further steps; the robot stops after it.
      keep = 0;
      d.plan_closes = false;
    }
    d.plan_count = keep;
  }
  d.buildTimeline(t, footsteps_, s);

  // ---- IS-MPC QP values.
  const int F = d.F;
  {
    // The footstep variables of this tick.
    for (auto& v : d.vars) v.used = false;
    int k = 0;
    const bool walking = d.mode == Impl::Mode::kWalking;
    Eigen::Vector2d prev_pos = Eigen::Vector2d::Zero();
    double prev_theta = 0.0;
    if (walking && d.swinging) {
      auto& v = d.vars[0];
      const Footstep& tg = footsteps_[d.target];
      v = Impl::Var{true, tg.side, d.target_candidate, tg.theta, footsteps_[d.support].theta, true,
                    footsteps_[d.support].position};
      prev_pos = tg.position;
      prev_theta = tg.theta;
      k = 1;
    } else if (d.mode == Impl::Mode::kStarting || walking) {
      const Footstep& a = footsteps_[d.mode == Impl::Mode::kStarting ? d.support : d.target];
      prev_pos = a.position;
      prev_theta = a.theta;
    }
    const bool first_fixed = k == 0;
    for (int j = 0; j < d.plan_count && k < F; ++j, ++k) {
      auto& v = d.vars[k];
      v = Impl::Var{true, d.plan[j].side, d.plan[j].position, d.plan[j].theta, prev_theta, j == 0 && first_fixed,
                    prev_pos};
      prev_theta = d.plan[j].theta;
      prev_pos = d.plan[j].position;
    }
  }
  d.g.setZero();
  const double wf = s.objective == MpcObjective::kVelocity ? s.velocity_footstep_weight : s.beta;
  for (int k = 0; k < F; ++k) {
    const Eigen::Vector2d cand = d.vars[k].used ? d.vars[k].candidate : Eigen::Vector2d::Zero();
    d.g[2 * C_ + k] = -2.0 * wf * cand.x();
    d.g[2 * C_ + F + k] = -2.0 * wf * cand.y();
  }
  const long k_now = d.tick;
  d.setCostValues(C_, s, k_now, x_.zmp, y_.zmp);
  if (s.objective == MpcObjective::kVelocity) {
    // The average velocity in the heading frame (the mean yaw of the two latest footsteps), where the command is
    // given: cost w (v_r - cmd_r)^2, rows v_r = (R' v_ave)_r.
    const double yl = footsteps_[d.left].theta;
    const double heading = 0.5 * (yl + wrapNear(footsteps_[d.right].theta, yl));
    const double c = std::cos(heading), sn = std::sin(heading);
    d.g[d.vel_var] = -2.0 * s.velocity_weight * cmd.vx;
    d.g[d.vel_var + 1] = -2.0 * s.velocity_weight * cmd.vy;
    const double c0x = d.vel_state.dot(Eigen::Vector3d(x_.com, x_.com_velocity, x_.zmp));
    const double c0y = d.vel_state.dot(Eigen::Vector3d(y_.com, y_.com_velocity, y_.zmp));
    const double rot[2][2] = {{c, sn}, {-sn, c}};  // R(heading)'
    for (int r = 0; r < 2; ++r) {
      const int base = r * (2 * C_ + 1);
      d.a_vel.segment(base, 2 * C_).setZero();
      for (int a = 1; a <= d.nu; ++a) {
        const int p = Impl::slot(k_now + a, C_);
        d.a_vel[base + p] = -rot[r][0] * d.vel_r[a - 1];
        d.a_vel[base + C_ + p] = -rot[r][1] * d.vel_r[a - 1];
      }
      d.b_vel[r] = rot[r][0] * c0x + rot[r][1] * c0y;
    }
    d.mpc.setConstraint(d.velocity_rows, d.a_vel, d.b_vel, d.b_vel);
  }
  d.mpc.beginCost();
  d.mpc.addCost(d.cost, d.h, d.g);
  // ZMP rows of sample k+i+1 (slot (k+i+1) mod C): R(theta)' (z - centre) in the box, the centre a
  // fixed part plus weights times footstep variables.
  const int row_len = 2 + 2 * F;
  const double dz[2] = {s.zmp_box_x, s.zmp_box_y};
  double theta_prev = 0.0, cs = 1.0, sn = 0.0;  // the orientation repeats over a single support
  int segment = 0;
  for (int i = 0; i < C_; ++i) {
    const int j = Impl::slot(k_now + i + 1, C_);
    const BoxAt box = d.boxAt(t + (i + 1) * s.dt, segment);
    if (i == 0 || box.theta != theta_prev) {
      cs = std::cos(box.theta);
      sn = std::sin(box.theta);
      theta_prev = box.theta;
    }
    for (int r = 0; r < 2; ++r) {
      const double ax = r == 0 ? cs : -sn;
      const double ay = r == 0 ? sn : cs;
      int e = (2 * j + r) * row_len;
      d.a_zmp[e++] = ax;
      d.a_zmp[e++] = ay;
      for (int k = 0; k < F; ++k) d.a_zmp[e++] = -ax * (k == box.k0 ? box.w0 : (k == box.k1 ? box.w1 : 0.0));
      for (int k = 0; k < F; ++k) d.a_zmp[e++] = -ay * (k == box.k0 ? box.w0 : (k == box.k1 ? box.w1 : 0.0));
      const double offset = ax * box.fixed.x() + ay * box.fixed.y();
      d.l_zmp[2 * j + r] = offset - 0.5 * dz[r];
      d.u_zmp[2 * j + r] = offset + 0.5 * dz[r];
    }
  }
  d.mpc.setConstraint(d.zmp_rows, d.a_zmp, d.l_zmp, d.u_zmp);
  // Kinematic rows between consecutive footsteps, in the previous footstep's frame (the first one's previous is
  // fixed: the support or the anchor).
  int e = 0;
  for (int k = 0; k < F; ++k) {
    const auto& v = d.vars[k];
    detail::kinematicBoxRows(k, v.used, v.side, v.prev_theta, v.theta, v.prev_fixed, v.prev_position, s.footsteps, d.a_kin, e,
                             d.l_kin, d.u_kin);
  }
  d.mpc.setConstraint(d.kinematic_rows, d.a_kin, d.l_kin, d.u_kin);
  // Stability with the selected tail. Anticipative: the ZMP after T_c is the conjectured one, the
  // centre of the support box of the footsteps between T_c and T_p (the MPC's own footstep
  // variables where they are ones), held after T_p; by parts, sum_{i<P} c_i (zbar_{i+1} - zbar_i) /
  // delta = eta / (1 - c_1) (x_u - x_z) with zbar the horizon's ZMP, then the tail's, so that the
  // tail is the continuation the next ticks will see.
  d.setStabilityValues(C_, k_now, s.dt);
  const double eta = d.lip.eta();
  double rhs_x = 0.0, rhs_y = 0.0;
  if (s.tail == Tail::kAnticipative) {
    const Eigen::Ref<const Eigen::VectorXd> none = d.tail_x.head(0);
    rhs_x = d.stability.rhs(Tail::kTruncated, x_.dcm(eta), x_.zmp, none);
    rhs_y = d.stability.rhs(Tail::kTruncated, y_.dcm(eta), y_.zmp, none);
    if (P_ > C_) {
      const int last = Impl::slot(k_now + C_, C_);
      d.a_stab[last] = (d.decay[C_ - 1] - d.decay[C_]) / s.dt;
      int segment_tail = 0;
      const BoxAt end = d.boxAt(t + C_ * s.dt, segment_tail);
      bool holding = true;
      for (int i = C_ + 1; i <= P_; ++i) {
        const double w = (i < P_ ? d.decay[i - 1] - d.decay[i] : d.decay[P_ - 1]) / s.dt;
        const BoxAt box = d.boxAt(t + i * s.dt, segment_tail);
        holding = holding && end.standing && sameBox(box, end);
        if (holding) {
          d.a_stab[last] += w;  // standing: the ZMP stays where the horizon leaves it
          continue;
        }
        rhs_x -= w * box.fixed.x();
        rhs_y -= w * box.fixed.y();
        if (box.k0 >= 0) d.a_stab[C_ + box.k0] += w * box.w0;
        if (box.k1 >= 0) d.a_stab[C_ + box.k1] += w * box.w1;
      }
    }
  } else {
    rhs_x = d.stability.rhs(s.tail, x_.dcm(eta), x_.zmp, d.tail_x);
    rhs_y = d.stability.rhs(s.tail, y_.dcm(eta), y_.zmp, d.tail_y);
  }
  d.bound1[0] = rhs_x + x_.zmp / s.dt;
  d.mpc.setConstraint(d.stability_rows[0], d.a_stab, d.bound1, d.bound1);
  d.bound1[0] = rhs_y + y_.zmp / s.dt;
  d.mpc.setConstraint(d.stability_rows[1], d.a_stab, d.bound1, d.bound1);

  // ---- Solve; on failure keep the previous plan (its ZMP at the next sample while it reaches that
  // far). A warm start can end on a numerically degenerate working set (a false infeasibility
  // certificate on the nearly parallel ZMP rows); the same problem is then solved once more from
  // scratch.
  qp::Status st = d.solver->solve(d.mpc.problem());
  d.last_solver = d.solver.get();
  if (st != qp::Status::kSolved) {
    st = d.cold_solver->solve(d.mpc.problem());
    d.last_solver = d.cold_solver.get();
  }
  const int next = Impl::slot(k_now + 1, C_);
  double z_next_x = x_.zmp, z_next_y = y_.zmp;
  if (st == qp::Status::kSolved) {
    const Eigen::VectorXd& sol = d.last_solver->x();
    d.z_plan_x = sol.head(C_);
    d.z_plan_y = sol.segment(C_, C_);
    d.plan_end = k_now + C_;
    z_next_x = sol[next];
    z_next_y = sol[C_ + next];
    int k = 0;
    if (d.mode == Impl::Mode::kWalking && d.swinging) {
      footsteps_[d.target].position = Eigen::Vector2d(sol[2 * C_], sol[2 * C_ + F]);
      k = 1;
    }
    for (int j = 0; j < d.plan_count && k < F; ++j, ++k) d.plan[j].position = Eigen::Vector2d(sol[2 * C_ + k], sol[2 * C_ + F + k]);
    d.have_previous = true;
  } else {
    ++qp_failures_;
    if (d.have_previous && k_now + 1 <= d.plan_end) {
      z_next_x = d.z_plan_x[next];
      z_next_y = d.z_plan_y[next];
    }
  }
  const double ux0 = (z_next_x - x_.zmp) / s.dt, uy0 = (z_next_y - y_.zmp) / s.dt;
  ++d.tick;

  // ---- Integrate the first sample exactly.
  x_ = d.lip.step(x_, ux0);
  y_ = d.lip.step(y_, uy0);
  t_ = t + s.dt;

  sample_.t = t_;
  sample_.com = Eigen::Vector3d(x_.com, y_.com, s.com_height);
  sample_.com_velocity = Eigen::Vector3d(x_.com_velocity, y_.com_velocity, 0.0);
  sample_.com_acceleration = Eigen::Vector3d(d.lip.comAcceleration(x_), d.lip.comAcceleration(y_), 0.0);
  sample_.zmp = Eigen::Vector2d(x_.zmp, y_.zmp);
  sample_.status = st;
  sample_.solve_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start_solve).count();
  const BoxAt box = d.boxAt(t_);
  sample_.zmp_box_centre = box.k0 < 0 ? box.fixed : box.centre;
  sample_.zmp_box_theta = box.theta;
  sample_.swinging = false;
  sample_.support = Support::kDouble;
  if (d.mode == Impl::Mode::kWalking && t_ < d.ss_end - 1e-9) {
    const Footstep& from = footsteps_[d.swing_from];
    const Footstep& to = footsteps_[d.target];
    sample_.swinging = true;
    sample_.swing_side = to.side;
    sample_.support = footsteps_[d.support].side == Side::kLeft ? Support::kLeft : Support::kRight;
    const SwingTrajectory sw(from.position, from.theta, to.position, to.theta, d.phase_start, d.ss_end, s.swing_apex);
    sample_.swing = sw.at(t_);
  }
  return sample_;
}

}  // namespace locoman::gait
