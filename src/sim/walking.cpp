#include "locoman/sim/walking.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "sim/closed_loop.hpp"

namespace locoman::sim {

using detail::flatten;
using detail::soleFramesOf;
using detail::yawOf;

namespace {

Eigen::Matrix3d yawRotation(double yaw) { return Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

}  // namespace

bool insideSupport(const Eigen::Vector2d& point, const model::SoleGeometry& sole, bool left,
                   const Eigen::Isometry3d& world_T_left, bool right, const Eigen::Isometry3d& world_T_right,
                   double tolerance) noexcept {
  std::array<Eigen::Vector2d, 8> pts;
  int n = 0;
  const bool in[2] = {left, right};
  const Eigen::Isometry3d* T[2] = {&world_T_left, &world_T_right};
  for (int side = 0; side < 2; ++side) {
    if (!in[side]) continue;
    const Eigen::Vector2d c = sole.centreFor(side == 0);
    for (double sx : {-0.5, 0.5}) {
      for (double sy : {-0.5, 0.5}) {
        const Eigen::Vector3d corner(c.x() + sx * sole.length, c.y() + sy * sole.width, 0.0);
        pts[n++] = (*T[side] * corner).head<2>();
      }
    }
  }
  if (n == 0) return false;
  // Andrew's monotone chain, then the point against every edge (counter-clockwise hull).
  for (int i = 1; i < n; ++i) {  // insertion sort by (x, y): at most 8 points
    const Eigen::Vector2d key = pts[i];
    int j = i - 1;
    while (j >= 0 && (pts[j].x() > key.x() || (pts[j].x() == key.x() && pts[j].y() > key.y()))) {
      pts[j + 1] = pts[j];
      --j;
    }
    pts[j + 1] = key;
  }
  std::array<Eigen::Vector2d, 16> hull;
  int k = 0;
  for (int i = 0; i < n; ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (int i = n - 2, t = k + 1; i >= 0; --i) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  const int m = k - 1;
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector2d e = hull[i + 1] - hull[i];
    const double len = e.norm();
    if (len <= 0.0) continue;
    if (cross(hull[i], hull[i + 1], point) / len < -tolerance) return false;
  }
  return true;
}

void WalkSettings::validate(const model::RobotModel& model) const {
  gait.validate();
  wbc.validate();
  soleFramesOf(sim, frames).validate();
  if (home.size() != model.nq() || !home.allFinite()) {
    throw std::invalid_argument("walk: the home posture must be a finite vector of size " +
                                std::to_string(model.nq()));
  }
  const double ratio = wbc.dt / sim.time_step;
  if (std::abs(ratio - std::round(ratio)) > 1e-9 || std::round(ratio) < 1) {
    throw std::invalid_argument("walk: the control period (" + std::to_string(wbc.dt) +
                                " s) must be a whole number of physics steps (" + std::to_string(sim.time_step) +
                                " s)");
  }
  const double gait_ratio = gait.dt / wbc.dt;
  if (std::abs(gait_ratio - std::round(gait_ratio)) > 1e-9 || std::round(gait_ratio) < 1) {
    throw std::invalid_argument("walk: the gait period (" + std::to_string(gait.dt) +
                                " s) must be a whole number of control periods (" + std::to_string(wbc.dt) + " s)");
  }
  if (!(stabilizer_velocity_filter >= 0.0) || !std::isfinite(stabilizer_velocity_filter)) {
    throw std::invalid_argument("walk: stabilizer_velocity_filter must be >= 0 s and finite");
  }
  if (!(stabilizer_max_correction > 0.0) || !std::isfinite(stabilizer_max_correction)) {
    throw std::invalid_argument("walk: stabilizer_max_correction must be positive and finite");
  }
  if (!(fall.min_base_height > 0.0) || !(fall.max_base_tilt > 0.0)) {
    throw std::invalid_argument("walk: fall thresholds must be positive");
  }
}

std::string WalkSummary::text() const {
  std::ostringstream o;
  o.precision(6);
  o << "duration_s: " << duration << "\n"
    << "distance_walked_m: " << distance << "\n"
    << "displacement_m: [" << displacement.x() << ", " << displacement.y() << "]\n"
    << "commanded_unicycle_end: [" << unicycle_end.x() << ", " << unicycle_end.y() << ", " << unicycle_end.z()
    << "]\n"
    << "commanded_path_m: " << unicycle_path << "\n"
    << "end_error_m: " << end_error << "\n";
  detail::writeCommonSummary(o, *this);
  o << "gait_qp_failures: " << gait_failures << "\n"
    << "gait_saturations: " << gait_saturations << "\n";
  return o.str();
}

struct WalkingSimulation::Impl {
  const model::RobotModel& model;
  WalkSettings s;
  gait::CommandSchedule commands;
  gait::GaitGenerator gait;
  std::unique_ptr<wbc::WholeBodyController> wbc;
  std::unique_ptr<Simulator> sim;
  model::KinematicsData kin, kin_des;
  int nq = 0, nv = 0, nj = 0;
  int steps_per_tick = 10;
  int ticks_per_gait = 1;
  int tick_count = 0;
  double z0 = 0.0;             // sole frame height above the ground when flat on it
  double com_z_offset = 0.0;   // world CoM z - gait CoM z
  model::FrameId sole[2] = {-1, -1};
  int task_com = -1, task_foot[2] = {-1, -1}, task_posture = -1;
  struct FrameTask {
    int task;
    model::FrameId frame;
    Eigen::Isometry3d walk_T_frame;  // home pose in the walking frame
  };
  std::vector<FrameTask> frame_tasks;
  gait::GaitSample ref;        // the gait reference at the current time
  bool planned_contact[2] = {true, true};
  bool touched_down[2] = {false, false};
  Eigen::Isometry3d contact_pose[2];
  Eigen::VectorXd q, v, q_des, v_des;
  stabilizer::ComStabilizer stab;
  stabilizer::StabilizerOutput stab_out;
  stabilizer::SupportPolygon polygon;
  stabilizer::FootRectangle foot_rect;
  Eigen::Vector2d com_cmd = Eigen::Vector2d::Zero();           // stabilised CoM command (use_stabilizer)
  Eigen::Vector2d measured_velocity = Eigen::Vector2d::Zero();  // low-passed measured CoM velocity
  WalkSample sample;
  detail::LoopMonitor monitor;  // physics period, logged state, fall checks, summary statistics
  // Walking statistics.
  Eigen::Vector2d start_xy = Eigen::Vector2d::Zero(), last_xy = Eigen::Vector2d::Zero();
  double start_heading = 0.0;
  double distance = 0.0;

  Impl(const model::RobotModel& m, const WalkSettings& settings, gait::CommandSchedule c)
      : model(m), s(settings), commands(std::move(c)) {}

  [[nodiscard]] double footYaw(int side) const {
    const gait::Side want = side == 0 ? gait::Side::kLeft : gait::Side::kRight;
    if (ref.swinging && ref.swing_side == want) return ref.swing.yaw;
    const auto& steps = gait.footsteps();
    for (auto it = steps.rbegin(); it != steps.rend(); ++it) {
      if (it->side == want && it->t_start <= ref.t + 1e-9) return it->theta;
    }
    return side == 0 ? s.left_foot.z() : s.right_foot.z();
  }

  [[nodiscard]] Eigen::Isometry3d walkingFrame() const {
    Eigen::Isometry3d W = Eigen::Isometry3d::Identity();
    const double yl = footYaw(0), yr = footYaw(1);
    const double yaw = yl + 0.5 * std::remainder(yr - yl, 2.0 * M_PI);
    W.linear() = yawRotation(yaw);
    W.translation() << ref.com.x(), ref.com.y(), 0.0;
    return W;
  }
};

WalkingSimulation::WalkingSimulation(const model::RobotModel& model, const WalkSettings& settings,
                                     gait::CommandSchedule commands)
    : impl_(std::make_unique<Impl>(model, settings, std::move(commands))) {
  settings.validate(model);
  Impl& d = *impl_;
  d.nq = model.nq();
  d.nv = model.nv();
  d.nj = model.nj();
  d.steps_per_tick = static_cast<int>(std::lround(settings.wbc.dt / settings.sim.time_step));
  d.ticks_per_gait = static_cast<int>(std::lround(settings.gait.dt / settings.wbc.dt));
  d.z0 = settings.sole.face_below_frame;
  d.kin = model.createData();
  d.kin_des = model.createData();
  d.sole[0] = model.frameId(settings.frames.left_sole);
  d.sole[1] = model.frameId(settings.frames.right_sole);

  // The home posture placed on the ground: soles z0 above it.
  d.q = settings.home;
  d.v = Eigen::VectorXd::Zero(d.nv);
  d.q_des = d.q;
  d.v_des = d.v;
  d.kin.update(model, d.q, d.v);
  const double sole_z = 0.5 * (d.kin.framePose(model, d.sole[0]).translation().z() +
                               d.kin.framePose(model, d.sole[1]).translation().z());
  d.q[2] += d.z0 - sole_z;
  d.kin.update(model, d.q, d.v);

  d.gait.configure(settings.gait, settings.left_foot, settings.right_foot);
  d.com_z_offset = d.kin.com().z() - settings.gait.com_height;
  d.ref = gait::GaitSample{};
  d.ref.t = 0.0;
  d.ref.com = Eigen::Vector3d(d.gait.stateX().com, d.gait.stateY().com, settings.gait.com_height);
  d.ref.com_velocity = Eigen::Vector3d(d.gait.stateX().com_velocity, d.gait.stateY().com_velocity, 0.0);
  d.ref.zmp = Eigen::Vector2d(d.gait.stateX().zmp, d.gait.stateY().zmp);
  d.ref.support = gait::Support::kDouble;

  d.com_cmd = d.ref.com.head<2>();
  d.wbc = std::make_unique<wbc::WholeBodyController>(model, settings.wbc);
  d.foot_rect.length = settings.sole.length;
  d.foot_rect.width = settings.sole.width;
  d.foot_rect.centre = settings.sole.centre;
  d.foot_rect.margin = settings.stabilizer_margin;
  stabilizer::StabilizerSettings ss = settings.stabilizer;
  ss.com_height = settings.gait.com_height;
  ss.gravity = settings.gait.gravity;
  ss.dt = settings.wbc.dt;
  d.stab.configure(ss);
  d.task_com = d.wbc->taskIndex("com");
  d.task_foot[0] = d.wbc->taskIndex("left_foot");
  d.task_foot[1] = d.wbc->taskIndex("right_foot");
  d.task_posture = d.wbc->taskIndex("posture");
  if (d.wbc->task(d.task_com).type != "com") throw std::invalid_argument("walk: task 'com' must be of type com");
  if (d.wbc->task(d.task_posture).type != "posture") {
    throw std::invalid_argument("walk: task 'posture' must be of type posture");
  }
  for (int side = 0; side < 2; ++side) {
    const auto& t = d.wbc->task(d.task_foot[side]);
    const std::string& want = side == 0 ? settings.frames.left_sole : settings.frames.right_sole;
    if (t.type != "pose" || t.frame != want) {
      throw std::invalid_argument("walk: task '" + t.name + "' must be a pose task on frame '" + want + "'");
    }
  }
  // Home poses of the other frame tasks in the walking frame at home.
  const Eigen::Isometry3d W_home = d.walkingFrame();
  for (int i = 0; i < d.wbc->numTasks(); ++i) {
    const auto& t = d.wbc->task(i);
    if (i == d.task_foot[0] || i == d.task_foot[1] || t.frame.empty()) continue;
    const model::FrameId f = model.frameId(t.frame);
    d.frame_tasks.push_back({i, f, W_home.inverse() * d.kin.framePose(model, f)});
  }
  d.wbc->setPostureTarget(d.task_posture, d.q.tail(d.nj));
  d.wbc->setEnabled(d.task_foot[0], false);
  d.wbc->setEnabled(d.task_foot[1], false);

  d.sim = std::make_unique<Simulator>(model, soleFramesOf(settings.sim, settings.frames));
  d.sim->reset(d.q, d.v);
  for (int side = 0; side < 2; ++side) {
    d.contact_pose[side] = flatten(d.kin.framePose(model, d.sole[side]), d.z0);
  }
  d.start_xy = d.q.head<2>();
  d.last_xy = d.start_xy;
  d.start_heading = 0.5 * (settings.left_foot.z() + settings.right_foot.z());
  d.monitor.configure(model, settings.sole, settings.frames, settings.fall);
}

WalkingSimulation::~WalkingSimulation() = default;

bool WalkingSimulation::tick() {
  Impl& d = *impl_;
  if (d.monitor.fallen()) return false;
  const auto wall0 = std::chrono::steady_clock::now();
  const model::RobotModel& model = d.model;
  d.sim->state(d.q, d.v);

  // --- controller: the gait reference of the current time -> whole-body QP.
  const auto c0 = std::chrono::steady_clock::now();
  d.kin.update(model, d.q, d.v);
  const gait::GaitSample& r = d.ref;
  // Planned contacts: kLeft is the left foot's single support (the right foot swings), and so on.
  bool plan_contact[2] = {r.support != gait::Support::kRight, r.support != gait::Support::kLeft};
  // Early touch-down: a swing foot that is coming down and already carries load is in contact (the measured
  // contact decides the phase, not only the plan; field notes, pitfall 11).
  if (r.swinging && d.s.early_touchdown) {
    const int side = r.swing_side == gait::Side::kLeft ? 0 : 1;
    if (d.touched_down[side] ||
        (r.swing.velocity.z() < 0.0 && d.sim->contacts().foot_contact[side])) {
      d.touched_down[side] = true;
      plan_contact[side] = true;
    }
  } else {
    d.touched_down[0] = d.touched_down[1] = false;
  }
  for (int side = 0; side < 2; ++side) {
    if (plan_contact[side] && !d.planned_contact[side]) {
      // Touch-down: the foot keeps the pose where it landed, flat on the ground.
      d.contact_pose[side] = flatten(d.kin.framePose(model, d.sole[side]), d.z0);
    }
    d.planned_contact[side] = plan_contact[side];
    d.wbc->setEnabled(d.task_foot[side], !plan_contact[side]);
  }
  d.wbc->setContacts(plan_contact[0], d.contact_pose[0], plan_contact[1], d.contact_pose[1]);
  if (r.swinging && !plan_contact[r.swing_side == gait::Side::kLeft ? 0 : 1]) {
    const int side = r.swing_side == gait::Side::kLeft ? 0 : 1;
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.linear() = yawRotation(r.swing.yaw);
    target.translation() = r.swing.position + Eigen::Vector3d(0.0, 0.0, d.z0);
    d.wbc->setPoseTarget(d.task_foot[side], target, r.swing.velocity, Eigen::Vector3d(0.0, 0.0, r.swing.yaw_rate));
  }
  const Eigen::Vector3d com_ref = r.com + Eigen::Vector3d(0.0, 0.0, d.com_z_offset);
  const Eigen::Vector2d zmp_ref = r.zmp;  // r refers to d.ref, which the gait step below replaces
  d.wbc->setComTarget(d.task_com, com_ref, Eigen::Vector3d(r.com_velocity.x(), r.com_velocity.y(), 0.0));
  const Eigen::Isometry3d W = d.walkingFrame();
  const Eigen::Vector3d w_vel(r.com_velocity.x(), r.com_velocity.y(), 0.0);
  for (const auto& ft : d.frame_tasks) {
    const Eigen::Isometry3d target = W * ft.walk_T_frame;
    if (d.wbc->task(ft.task).type == "height") {
      d.wbc->setHeightTarget(ft.task, target.translation().z(), 0.0);
    } else {
      d.wbc->setPoseTarget(ft.task, target, w_vel, Eigen::Vector3d::Zero());
    }
  }
  if (d.tick_count == 0) {
    d.q_des = d.q;  // same size as at construction: no allocation
    d.v_des = d.v;
  }
  if (!d.s.state_feedback && d.s.anchor_to_feet) {
    // Anchor the reference on the ground where the stance feet really are: shift its floating base in the ground
    // plane (x, y, yaw) by the mean offset between the measured and the reference stance soles. The reference's
    // joints stay as integrated; a slipped or misplaced foot no longer drags the robot away from the plan.
    d.kin_des.update(model, d.q_des, d.v_des);
    double dx = 0.0, dy = 0.0, dyaw = 0.0;
    int n = 0;
    for (int side = 0; side < 2; ++side) {
      if (!plan_contact[side] || !d.sim->contacts().foot_contact[side]) continue;
      const Eigen::Isometry3d meas = d.kin.framePose(model, d.sole[side]);
      const Eigen::Isometry3d ref = d.kin_des.framePose(model, d.sole[side]);
      const double yaw_err = std::remainder(yawOf(meas.linear()) - yawOf(ref.linear()), 2.0 * M_PI);
      // The planar rigid motion about the reference sole that brings it onto the measured one.
      const Eigen::Vector2d p_ref = ref.translation().head<2>();
      const Eigen::Vector2d p_meas = meas.translation().head<2>();
      dx += p_meas.x() - p_ref.x();
      dy += p_meas.y() - p_ref.y();
      dyaw += yaw_err;
      ++n;
    }
    if (n > 0) {
      dx /= n;
      dy /= n;
      dyaw /= n;
      // Rotate the base about the mean reference sole position, then translate.
      Eigen::Vector2d pivot = Eigen::Vector2d::Zero();
      for (int side = 0; side < 2; ++side) {
        if (plan_contact[side] && d.sim->contacts().foot_contact[side]) {
          pivot += d.kin_des.framePose(model, d.sole[side]).translation().head<2>();
        }
      }
      pivot /= n;
      const Eigen::Matrix2d Rz = Eigen::Rotation2Dd(dyaw).toRotationMatrix();
      const Eigen::Vector2d base_xy = d.q_des.head<2>();
      d.q_des.head<2>() = pivot + Rz * (base_xy - pivot) + Eigen::Vector2d(dx, dy);
      Eigen::Quaterniond qb(d.q_des[6], d.q_des[3], d.q_des[4], d.q_des[5]);
      qb = Eigen::Quaterniond(Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ())) * qb;
      qb.normalize();
      d.q_des[3] = qb.x();
      d.q_des[4] = qb.y();
      d.q_des[5] = qb.z();
      d.q_des[6] = qb.w();
    }
  }
  if (d.s.use_stabilizer) {
    // Balance feedback on the simulated state: the LIP CoM-correction QP (module stabilizer) turns the gait's CoM
    // reference and the measured CoM into the CoM velocity the controller follows, with the ZMP it implies kept in
    // the support polygon of the feet in contact.
    stabilizer::StabilizerInput in;
    in.reference_com = r.com.head<2>();
    in.reference_com_velocity = r.com_velocity.head<2>();
    in.reference_com_acceleration = r.com_acceleration.head<2>();
    in.measured_com = d.kin.com().head<2>();
    const double alpha = d.s.wbc.dt / (d.s.stabilizer_velocity_filter + d.s.wbc.dt);
    d.measured_velocity += alpha * (d.kin.comVelocity().head<2>() - d.measured_velocity);
    in.measured_com_velocity = d.measured_velocity;
    stabilizer::FootPose feet[2];
    for (int side = 0; side < 2; ++side) {
      const Eigen::Isometry3d T = d.kin.framePose(model, d.sole[side]);
      feet[side].position = T.translation().head<2>();
      feet[side].yaw = yawOf(T.linear());
    }
    stabilizer::makeSupportPolygon(d.foot_rect, feet[0], feet[1], plan_contact[0], plan_contact[1], d.polygon);
    d.stab.step(in, d.polygon, d.stab_out);
    // The stabilised velocity integrated into the CoM command (started at the gait's CoM), as in the low-level loop.
    d.com_cmd += d.s.wbc.dt * d.stab_out.com_velocity;
    // The correction stays bounded (the walking CoM leaves the stance foot's polygon, so no projection onto it).
    const Eigen::Vector2d lim = Eigen::Vector2d::Constant(d.s.stabilizer_max_correction);
    d.com_cmd = r.com.head<2>() + (d.com_cmd - r.com.head<2>()).cwiseMax(-lim).cwiseMin(lim);
    d.wbc->setComTarget(d.task_com, Eigen::Vector3d(d.com_cmd.x(), d.com_cmd.y(), com_ref.z()),
                        Eigen::Vector3d(d.stab_out.com_velocity.x(), d.stab_out.com_velocity.y(), 0.0));
  }
  // Reference-state mode (default): the controller integrates its own configuration, the servos track it (the
  // kinematic controller of a position-controlled robot); state-feedback mode: it runs on the measured state.
  const wbc::Command& cmd = d.s.state_feedback ? d.wbc->step(d.q, d.v) : d.wbc->step(d.q_des, d.v_des);
  if (d.s.state_feedback) {
    // The servo reference restarts at the measured joints each period (no open-loop integration in the servos).
    d.sim->setJointReference(d.q.tail(d.nj), cmd.v.tail(d.nj));
  } else {
    // The servo reference starts the period at the current reference and moves on with the velocity.
    d.sim->setJointReference(d.q_des.tail(d.nj), cmd.v.tail(d.nj));
    d.q_des = cmd.q_next;
    d.v_des = cmd.v;
  }
  double controller_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();

  // --- physics over the control period.
  d.monitor.physics(*d.sim, d.steps_per_tick);

  // --- the gait generator advances to the next reference.
  const auto g0 = std::chrono::steady_clock::now();
  ++d.tick_count;
  if (d.tick_count % d.ticks_per_gait == 0) d.ref = d.gait.step(d.commands);
  controller_time += std::chrono::duration<double>(std::chrono::steady_clock::now() - g0).count();

  // --- log and fall checks on the state after the period.
  d.sim->state(d.q, d.v);
  d.kin.update(model, d.q, d.v);
  WalkSample& s = d.sample;
  s.com_ref = com_ref;
  s.zmp_ref = zmp_ref;
  s.controller_time = controller_time;
  s.torque_margin = cmd.torque_margin;
  d.monitor.observe(*d.sim, d.q, d.kin.com(), s);

  // --- statistics.
  const Eigen::Vector2d xy = s.base_position.head<2>();
  d.distance += (xy - d.last_xy).norm();
  d.last_xy = xy;
  d.monitor.record(s);
  d.monitor.addWallTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
  return !d.monitor.fallen();
}

void WalkingSimulation::run(double duration, const std::function<void(const WalkSample&)>& on_sample) {
  const double dt = impl_->s.wbc.dt;
  while (impl_->sim->time() + 0.5 * dt < duration) {
    const bool ok = tick();
    if (on_sample) on_sample(impl_->sample);
    if (!ok) break;
  }
}

const WalkSample& WalkingSimulation::sample() const noexcept { return impl_->sample; }
const gait::GaitGenerator& WalkingSimulation::gait() const noexcept { return impl_->gait; }
const wbc::WholeBodyController& WalkingSimulation::controller() const noexcept { return *impl_->wbc; }
const Simulator& WalkingSimulation::simulator() const noexcept { return *impl_->sim; }
const stabilizer::StabilizerCounters& WalkingSimulation::stabilizerCounters() const noexcept {
  return impl_->stab.counters();
}
void WalkingSimulation::state(Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> v) const noexcept {
  impl_->sim->state(q, v);
}

WalkSummary WalkingSimulation::summary() const {
  const Impl& d = *impl_;
  WalkSummary out;
  out.duration = d.sim->time();
  out.distance = d.distance;
  out.displacement = d.last_xy - d.start_xy;
  // The commanded unicycle from the initial base position and the feet's heading.
  double x = d.start_xy.x(), y = d.start_xy.y(), th = d.start_heading, path = 0.0;
  const double h = 1e-3;
  for (double t = 0.0; t < out.duration - 0.5 * h; t += h) {
    const auto& c = d.commands.at(t);
    x += (c.vx * std::cos(th) - c.vy * std::sin(th)) * h;
    y += (c.vx * std::sin(th) + c.vy * std::cos(th)) * h;
    th += c.omega * h;
    path += std::hypot(c.vx, c.vy) * h;
  }
  out.unicycle_end = Eigen::Vector3d(x, y, th);
  d.monitor.fill(out, out.duration);
  out.unicycle_path = path;
  out.end_error = (d.last_xy - Eigen::Vector2d(x, y)).norm();
  out.controller_failures = d.wbc->failures();
  out.gait_failures = d.gait.qpFailures();
  out.gait_saturations = d.gait.saturations();
  return out;
}

}  // namespace locoman::sim
