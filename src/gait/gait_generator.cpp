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
};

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

void GaitSettings::validate() const {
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
  return control_horizon + std::max(0.0, std::log(2.0 * max_zmp_velocity / (eta * zmp_box_x)) / eta);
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
  // QP.
  int F = 0;
  qp::StructuredProblem mpc;
  qp::CostTermId cost;
  qp::ConstraintTermId zmp_rows, kinematic_rows, stability_rows[2];
  std::unique_ptr<qp::Solver> solver;
  Eigen::VectorXd h, g, a_zmp, l_zmp, u_zmp, a_kin, l_kin, u_kin, a_stab, bound1;
  Eigen::VectorXd u_prev_x, u_prev_y, tail_x, tail_y;
  bool have_previous = false;

  void buildTimeline(double t, const std::vector<Footstep>& feet, const GaitSettings& s) noexcept;
  BoxAt boxAt(double tau) const noexcept;
};

GaitGenerator::GaitGenerator() : impl_(std::make_unique<Impl>()) {}
const qp::Problem& GaitGenerator::lastProblem() const noexcept { return impl_->mpc.problem(); }
const qp::Solver& GaitGenerator::lastSolver() const noexcept { return *impl_->solver; }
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

  // The IS-MPC QP: [u_x (C), u_y (C), f_x (F), f_y (F)].
  const double T_ss_min = (1.0 - settings.double_support_fraction) * settings.footsteps.min_step_duration;
  d.F = static_cast<int>(std::ceil(settings.control_horizon / T_ss_min)) + 2;  // + the swing target
  const int F = d.F;
  d.vars.assign(F, Impl::Var{});
  qp::ProblemBuilder b;
  const qp::Block ux = b.addVariables("zmp_velocity_x", C_);
  const qp::Block uy = b.addVariables("zmp_velocity_y", C_);
  const qp::Block fx = b.addVariables("footstep_x", F);
  const qp::Block fy = b.addVariables("footstep_y", F);
  std::vector<qp::Entry> hess;
  for (const qp::Block& blk : {ux, uy, fx, fy}) {
    for (const auto& e : qp::diagonalEntries(blk)) hess.push_back(e);
  }
  std::vector<int> grad;
  for (int k = 0; k < F; ++k) grad.push_back(fx.offset + k);
  for (int k = 0; k < F; ++k) grad.push_back(fy.offset + k);
  d.cost = b.addCostTerm("zmp_velocity_and_footsteps", hess, grad);
  std::vector<qp::Entry> zmp;
  for (int i = 0; i < C_; ++i) {
    for (int r = 0; r < 2; ++r) {
      const int row = 2 * i + r;
      for (int j = 0; j <= i; ++j) zmp.emplace_back(row, ux.offset + j);
      for (int j = 0; j <= i; ++j) zmp.emplace_back(row, uy.offset + j);
      for (int k = 0; k < F; ++k) zmp.emplace_back(row, fx.offset + k);
      for (int k = 0; k < F; ++k) zmp.emplace_back(row, fy.offset + k);
    }
  }
  d.zmp_rows = b.addConstraintTerm("zmp_in_support", 2 * C_, zmp);
  const std::vector<qp::Entry> kin = detail::kinematicBoxPattern(fx, fy, F);
  d.kinematic_rows = b.addConstraintTerm("kinematic_box", 2 * F, kin);
  for (int axis = 0; axis < 2; ++axis) {
    std::vector<qp::Entry> st;
    const qp::Block& u = axis == 0 ? ux : uy;
    for (int i = 0; i < C_; ++i) st.emplace_back(0, u.offset + i);
    d.stability_rows[axis] = b.addConstraintTerm(axis == 0 ? "stability_x" : "stability_y", 1, st);
  }
  d.mpc = b.build();
  d.h = Eigen::VectorXd::Zero(2 * C_ + 2 * F);
  d.g = Eigen::VectorXd::Zero(2 * F);
  d.a_zmp = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(zmp.size()));
  d.l_zmp = Eigen::VectorXd::Zero(2 * C_);
  d.u_zmp = Eigen::VectorXd::Zero(2 * C_);
  d.a_kin = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(kin.size()));
  d.l_kin = Eigen::VectorXd::Zero(2 * F);
  d.u_kin = Eigen::VectorXd::Zero(2 * F);
  d.a_stab = d.stability.coefficients();
  d.bound1 = Eigen::VectorXd::Zero(1);
  d.u_prev_x = Eigen::VectorXd::Zero(C_);
  d.u_prev_y = Eigen::VectorXd::Zero(C_);
  d.tail_x = Eigen::VectorXd::Zero(P_ - C_);
  d.tail_y = Eigen::VectorXd::Zero(P_ - C_);
  for (int axis = 0; axis < 2; ++axis) d.mpc.setConstraint(d.stability_rows[axis], d.a_stab, d.bound1, d.bound1);
  d.mpc.setConstraint(d.zmp_rows, d.a_zmp, Eigen::VectorXd::Constant(2 * C_, -qp::kInf),
                      Eigen::VectorXd::Constant(2 * C_, qp::kInf));
  d.mpc.setConstraint(d.kinematic_rows, d.a_kin, Eigen::VectorXd::Constant(2 * F, -qp::kInf),
                      Eigen::VectorXd::Constant(2 * F, qp::kInf));
  d.h.head(2 * C_).setConstant(2.0);
  d.h.tail(2 * F).setConstant(2.0 * settings.beta);
  d.mpc.beginCost();
  d.mpc.addCost(d.cost, d.h, d.g);
  d.solver = qp::makeSolver(settings.solver);
  qp::Settings qs;
  qs.warm_start = true;
  qs.max_iterations = 4 * (2 * C_ + 2 * F);
  if (d.solver->setup(d.mpc.problem(), qs) != qp::Status::kSolved) {
    throw std::invalid_argument("gait: the IS-MPC QP could not be set up with solver '" + settings.solver + "'");
  }
  sample_ = GaitSample{};
  sample_.com = Eigen::Vector3d(x_.com, y_.com, settings.com_height);
  sample_.zmp = mid;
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

BoxAt GaitGenerator::Impl::boxAt(double tau) const noexcept {
  BoxAt out;
  int sidx = num_segments - 1;
  for (int i = 0; i < num_segments; ++i) {
    if (tau < segments[i].t1) {
      sidx = i;
      break;
    }
  }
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
    const double next = d.phase_end + d.planner.stepDuration(std::hypot(c_next.vx, c_next.vy));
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
  for (int k = 0; k < F; ++k) {
    const Eigen::Vector2d cand = d.vars[k].used ? d.vars[k].candidate : Eigen::Vector2d::Zero();
    d.g[k] = -2.0 * s.beta * cand.x();
    d.g[F + k] = -2.0 * s.beta * cand.y();
  }
  d.mpc.beginCost();
  d.mpc.addCost(d.cost, d.h, d.g);
  int e = 0;
  const double dz[2] = {s.zmp_box_x, s.zmp_box_y};
  for (int i = 0; i < C_; ++i) {
    const BoxAt box = d.boxAt(t + (i + 1) * s.dt);
    const double cs = std::cos(box.theta), sn = std::sin(box.theta);
    for (int r = 0; r < 2; ++r) {
      const double ax = r == 0 ? cs : -sn;
      const double ay = r == 0 ? sn : cs;
      for (int j = 0; j <= i; ++j) d.a_zmp[e++] = ax * s.dt;
      for (int j = 0; j <= i; ++j) d.a_zmp[e++] = ay * s.dt;
      for (int k = 0; k < F; ++k) d.a_zmp[e++] = -ax * (k == box.k0 ? box.w0 : (k == box.k1 ? box.w1 : 0.0));
      for (int k = 0; k < F; ++k) d.a_zmp[e++] = -ay * (k == box.k0 ? box.w0 : (k == box.k1 ? box.w1 : 0.0));
      const double offset = ax * (box.fixed.x() - x_.zmp) + ay * (box.fixed.y() - y_.zmp);
      d.l_zmp[2 * i + r] = offset - 0.5 * dz[r];
      d.u_zmp[2 * i + r] = offset + 0.5 * dz[r];
    }
  }
  d.mpc.setConstraint(d.zmp_rows, d.a_zmp, d.l_zmp, d.u_zmp);
  // Kinematic rows between consecutive footsteps, in the previous footstep's frame (the first one's previous is
  // fixed: the support or the anchor).
  e = 0;
  for (int k = 0; k < F; ++k) {
    const auto& v = d.vars[k];
    detail::kinematicBoxRows(k, v.used, v.side, v.prev_theta, v.prev_fixed, v.prev_position, s.footsteps, d.a_kin, e,
                             d.l_kin, d.u_kin);
  }
  d.mpc.setConstraint(d.kinematic_rows, d.a_kin, d.l_kin, d.u_kin);
  // Stability with the selected tail; the anticipative one uses the conjectured ZMP (box centres of the candidates).
  if (s.tail == Tail::kAnticipative) {
    Eigen::Vector2d c_prev = d.boxAt(t + C_ * s.dt).centre;
    for (int i = C_; i < P_; ++i) {
      const Eigen::Vector2d c_next = d.boxAt(t + (i + 1) * s.dt).centre;
      d.tail_x[i - C_] = (c_next.x() - c_prev.x()) / s.dt;
      d.tail_y[i - C_] = (c_next.y() - c_prev.y()) / s.dt;
      c_prev = c_next;
    }
  }
  const double eta = d.lip.eta();
  d.bound1[0] = d.stability.rhs(s.tail, x_.dcm(eta), x_.zmp, d.tail_x);
  d.mpc.setBounds(d.stability_rows[0], d.bound1, d.bound1);
  d.bound1[0] = d.stability.rhs(s.tail, y_.dcm(eta), y_.zmp, d.tail_y);
  d.mpc.setBounds(d.stability_rows[1], d.bound1, d.bound1);

  // ---- Solve; on failure keep the previous plan shifted by one sample.
  const qp::Status st = d.solver->solve(d.mpc.problem());
  double ux0 = 0.0, uy0 = 0.0;
  if (st == qp::Status::kSolved) {
    const Eigen::VectorXd& sol = d.solver->x();
    ux0 = sol[0];
    uy0 = sol[C_];
    for (int i = 0; i < C_; ++i) {
      d.u_prev_x[i] = sol[i];
      d.u_prev_y[i] = sol[C_ + i];
    }
    int k = 0;
    if (d.mode == Impl::Mode::kWalking && d.swinging) {
      footsteps_[d.target].position = Eigen::Vector2d(sol[2 * C_], sol[2 * C_ + F]);
      k = 1;
    }
    for (int j = 0; j < d.plan_count && k < F; ++j, ++k) d.plan[j].position = Eigen::Vector2d(sol[2 * C_ + k], sol[2 * C_ + F + k]);
    d.have_previous = true;
  } else {
    ++qp_failures_;
    if (d.have_previous) {
      ux0 = C_ > 1 ? d.u_prev_x[1] : 0.0;
      uy0 = C_ > 1 ? d.u_prev_y[1] : 0.0;
      for (int i = 0; i + 1 < C_; ++i) {
        d.u_prev_x[i] = d.u_prev_x[i + 1];
        d.u_prev_y[i] = d.u_prev_y[i + 1];
      }
      d.u_prev_x[C_ - 1] = 0.0;
      d.u_prev_y[C_ - 1] = 0.0;
    }
  }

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
