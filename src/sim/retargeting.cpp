#include "locoman/sim/retargeting.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <thread>
#include <stdexcept>
#include <vector>

#include "sim/closed_loop.hpp"

namespace locoman::sim {

using detail::flatten;
using detail::soleFramesOf;
using detail::yawOf;

const char* toString(SupportSource s) noexcept {
  switch (s) {
    case SupportSource::kAuto:
      return "auto";
    case SupportSource::kContacts:
      return "contacts";
    case SupportSource::kHeights:
      return "heights";
  }
  return "unknown";
}

bool parseSupportSource(const std::string& name, SupportSource& out) noexcept {
  if (name == "auto") {
    out = SupportSource::kAuto;
  } else if (name == "contacts") {
    out = SupportSource::kContacts;
  } else if (name == "heights") {
    out = SupportSource::kHeights;
  } else {
    return false;
  }
  return true;
}

const char* toString(StabilizerState s) noexcept {
  switch (s) {
    case StabilizerState::kMeasured:
      return "measured";
    case StabilizerState::kCommand:
      return "command";
  }
  return "unknown";
}

bool parseStabilizerState(const std::string& name, StabilizerState& out) noexcept {
  if (name == "measured") {
    out = StabilizerState::kMeasured;
  } else if (name == "command") {
    out = StabilizerState::kCommand;
  } else {
    return false;
  }
  return true;
}

void SupportSettings::validate() const {
  auto positive = [](double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string("retarget sim: support.") + what + " must be positive and finite, got " +
                                  std::to_string(v));
    }
  };
  positive(lift_height, "lift_height");
  positive(land_height, "land_height");
  positive(max_lift, "max_lift");
  positive(lift_velocity, "lift_velocity");
  if (!(com_margin >= 0.0) || !std::isfinite(com_margin)) {
    throw std::invalid_argument("retarget sim: support.com_margin must be >= 0, got " + std::to_string(com_margin));
  }
  if (!(unload_offset < reload_offset) || !(reload_offset < 0.5) || !std::isfinite(unload_offset)) {
    throw std::invalid_argument("retarget sim: support offsets must satisfy unload_offset < reload_offset < 0.5");
  }
  if (!(min_lift >= 0.0) || !(min_lift <= max_lift)) {
    throw std::invalid_argument("retarget sim: support.min_lift must be in [0, max_lift]");
  }
  if (!(land_height < lift_height)) {
    throw std::invalid_argument("retarget sim: support.land_height (" + std::to_string(land_height) +
                                " m) must be below support.lift_height (" + std::to_string(lift_height) + " m)");
  }
}

void RetargetSimSettings::validate(const model::RobotModel& model) const {
  retarget.validate();
  stabilizer.validate();
  support.validate();
  wbc.validate();
  soleFramesOf(sim, frames).validate();
  if (home.size() != model.nq() || !home.allFinite()) {
    throw std::invalid_argument("retarget sim: the home posture must be a finite vector of size " +
                                std::to_string(model.nq()));
  }
  const double ratio = wbc.dt / sim.time_step;
  if (std::abs(ratio - std::round(ratio)) > 1e-9 || std::round(ratio) < 1) {
    throw std::invalid_argument("retarget sim: the control period (" + std::to_string(wbc.dt) +
                                " s) must be a whole number of physics steps (" + std::to_string(sim.time_step) +
                                " s)");
  }
  if (std::abs(stabilizer.dt - wbc.dt) > 1e-12) {
    throw std::invalid_argument("retarget sim: the stabiliser's dt (" + std::to_string(stabilizer.dt) +
                                " s) must equal the control period (" + std::to_string(wbc.dt) + " s)");
  }
  if (!(foot.length > 2.0 * foot.margin) || !(foot.width > 2.0 * foot.margin) || !(foot.margin >= 0.0)) {
    throw std::invalid_argument("retarget sim: the stabiliser's footprint margin leaves no support");
  }
  if (!(settle_time >= 0.0) || !(hold_after >= 0.0) || !std::isfinite(settle_time) || !std::isfinite(hold_after)) {
    throw std::invalid_argument("retarget sim: settle_time and hold_after must be >= 0");
  }
  if (!(com_offset_limit >= 0.0) || !(com_offset_limit < 0.5)) {
    throw std::invalid_argument("retarget sim: com_offset_limit must be in [0, 0.5), got " +
                                std::to_string(com_offset_limit));
  }
  if (!std::isfinite(com_height_offset)) throw std::invalid_argument("retarget sim: com_height_offset must be finite");
  if (!std::isfinite(com_height_from_waist)) {
    throw std::invalid_argument("retarget sim: com_height_from_waist must be finite");
  }
  if (!(measured_velocity_filter >= 0.0) || !std::isfinite(measured_velocity_filter)) {
    throw std::invalid_argument("retarget sim: measured_velocity_filter must be >= 0");
  }
  if (!(acceleration_filter >= 0.0) || !std::isfinite(acceleration_filter)) {
    throw std::invalid_argument("retarget sim: acceleration_filter must be >= 0");
  }
  if (!(fall.min_base_height > 0.0) || !(fall.max_base_tilt > 0.0)) {
    throw std::invalid_argument("retarget sim: fall thresholds must be positive");
  }
}

std::string RetargetSummary::text() const {
  std::ostringstream o;
  o.precision(6);
  o << "duration_s: " << duration << "\n";
  detail::writeCommonSummary(o, *this);
  o << "com_retarget_rms_error_m: " << com_retarget_rms_error << "\n"
    << "stabilizer_saturated_ticks: " << stabilizer_saturated << "\n"
    << "stabilizer_fallbacks: " << stabilizer_fallbacks << "\n"
    << "stabilizer_held: " << stabilizer_held << "\n"
    << "single_support_time_s: " << single_support_time << "\n"
    << "foot_releases: " << foot_releases << "\n"
    << "retarget_samples: " << retarget.samples << "\n"
    << "retarget_invalid_samples: " << retarget.invalid_samples << "\n"
    << "retarget_spikes: " << retarget.spikes << "\n"
    << "retarget_clamped: " << retarget.clamped << "\n"
    << "retarget_timeouts: " << retarget.timeouts << "\n";
  return o.str();
}

const mocap::HumanSample* SamplePlayer::next(double t) noexcept {
  const mocap::HumanSample* out = nullptr;
  while (next_ < samples_.size() && start_ + samples_[next_].t <= t + 1e-9) out = &samples_[next_++];
  return out;
}

struct RetargetingSimulation::Impl {
  const model::RobotModel& model;
  RetargetSimSettings s;
  retarget::Retargeter retargeter;
  retarget::RetargetOutput rout;
  retarget::RetargetInput rin;
  stabilizer::ComStabilizer stab;
  stabilizer::StabilizerInput stab_in;
  stabilizer::StabilizerOutput stab_out;
  stabilizer::SupportPolygon polygon, foot_polygon;
  std::unique_ptr<wbc::WholeBodyController> wbc;
  std::unique_ptr<Simulator> sim;
  model::KinematicsData kin, kin_des;  // measured state; the controller's reference state
  int nq = 0, nv = 0, nj = 0;
  int steps_per_tick = 10;
  long tick_count = 0;
  double dt = 0.01;
  double z0 = 0.0;  // sole frame height above the ground when flat on it
  model::FrameId sole[2] = {-1, -1};
  model::FrameId waist = -1;
  int task_com = -1, task_foot[2] = {-1, -1}, task_posture = -1;
  int task_head = -1, task_hand[2] = {-1, -1};
  struct OtherTask {
    int task;
    wbc::TaskType type;
    Eigen::Matrix3d home_R;
    double home_z;
  };
  std::vector<OtherTask> other_tasks;
  double home_com_z = 0.0;
  double home_base_height = 0.0;

  // Support.
  bool contact[2] = {true, true};
  Eigen::Isometry3d contact_pose[2];
  double lift[2] = {0.0, 0.0};
  bool human_lifted[2] = {false, false};
  bool human_raised[2] = {false, false};    // height rule
  bool human_unloaded[2] = {false, false};  // offset rule
  double human_dz0[2] = {0.0, 0.0};  // a foot's height over the other at the first sample with poses
  bool human_dz_latched = false;
  double human_gain[2] = {0.0, 0.0};  // the operator's foot height gain over the stance foot (m)
  bool has_human_heights = false;

  // References.
  Eigen::Vector2d com_cmd = Eigen::Vector2d::Zero();
  Eigen::Vector2d com_cmd_velocity = Eigen::Vector2d::Zero();
  Eigen::Vector2d measured_velocity = Eigen::Vector2d::Zero();  // low-passed
  Eigen::Vector2d prev_ref_velocity = Eigen::Vector2d::Zero();
  Eigen::Vector2d ref_acceleration = Eigen::Vector2d::Zero();
  bool has_prev_ref = false;
  double prev_com_z = 0.0;

  Eigen::VectorXd q, v, q_des, v_des;
  // Handed from control() to advance().
  bool controlled = false;
  Eigen::Vector3d tick_com_ref = Eigen::Vector3d::Zero();
  Eigen::Vector2d tick_ref = Eigen::Vector2d::Zero();
  double tick_controller_time = 0.0;
  std::chrono::steady_clock::time_point tick_wall0;
  Eigen::VectorXd posture_target;        // nj
  std::vector<int> leg_joints[2];        // joints between the waist and each sole
  RetargetSample sample;
  detail::LoopMonitor monitor;  // physics period, logged state, fall checks, common summary statistics

  // Retargeting statistics.
  double retarget_sq = 0.0;
  long retarget_n = 0;
  long saturated = 0;
  double single_support_time = 0.0;
  int releases = 0;

  Impl(const model::RobotModel& m, const RetargetSimSettings& settings) : model(m), s(settings) {}

  stabilizer::FootPose footPose(const Eigen::Isometry3d& world_T_sole) const noexcept {
    stabilizer::FootPose p;
    p.position = world_T_sole.translation().head<2>();
    p.yaw = yawOf(world_T_sole.linear());
    return p;
  }

  void updateHumanSupport(const mocap::HumanSample* h) noexcept;
  void updateRobotSupport(const Eigen::Isometry3d* soles, const Eigen::Vector2d& com) noexcept;
};

void RetargetingSimulation::Impl::updateHumanSupport(const mocap::HumanSample* h) noexcept {
  if (h == nullptr) return;
  const SupportSource src = s.support.source;
  const bool heights_ok = h->has_segment_poses &&
                          h->segment_position[static_cast<size_t>(mocap::Segment::kLeftFoot)].allFinite() &&
                          h->segment_position[static_cast<size_t>(mocap::Segment::kRightFoot)].allFinite();
  if (heights_ok) {
    const double lz = h->segment_position[static_cast<size_t>(mocap::Segment::kLeftFoot)].z();
    const double rz = h->segment_position[static_cast<size_t>(mocap::Segment::kRightFoot)].z();
    const double dz[2] = {lz - rz, rz - lz};
    if (!human_dz_latched) {
      human_dz0[0] = dz[0];
      human_dz0[1] = dz[1];
      human_dz_latched = true;
    }
    for (int side = 0; side < 2; ++side) human_gain[side] = std::max(0.0, dz[side] - human_dz0[side]);
    has_human_heights = true;
  }
  const bool use_contacts = h->has_foot_contacts && (src == SupportSource::kAuto || src == SupportSource::kContacts);
  if (use_contacts) {
    const bool on[2] = {h->left_foot_contact, h->right_foot_contact};
    if (on[0] || on[1]) {  // neither foot on the ground (a jump, bad data): keep the last support
      human_lifted[0] = !on[0];
      human_lifted[1] = !on[1];
    }
    return;
  }
  if (src == SupportSource::kContacts) return;
  // The offset rule: o near 0 unloads the right foot, near 1 the left one.
  if (rout.has_com) {
    const double o = rout.com_offset.x();
    const double unload[2] = {1.0 - s.support.unload_offset, s.support.unload_offset};
    for (int side = 0; side < 2; ++side) {
      const bool beyond = side == 0 ? o > unload[0] : o < unload[1];
      const bool back = side == 0 ? o < 1.0 - s.support.reload_offset : o > s.support.reload_offset;
      if (!human_unloaded[side] && beyond && !human_unloaded[1 - side]) human_unloaded[side] = true;
      if (human_unloaded[side] && back) human_unloaded[side] = false;
    }
  }
  if (heights_ok) {
    for (int side = 0; side < 2; ++side) {
      const double gain = human_gain[side];
      if (!human_raised[side] && gain > s.support.lift_height && !human_raised[1 - side]) {
        human_raised[side] = true;
      } else if (human_raised[side] && gain < s.support.land_height) {
        human_raised[side] = false;
      }
    }
  }
  for (int side = 0; side < 2; ++side) {
    human_lifted[side] = (human_raised[side] || human_unloaded[side]) &&
                         !(human_raised[1 - side] || human_unloaded[1 - side]);
  }
}

void RetargetingSimulation::Impl::updateRobotSupport(const Eigen::Isometry3d* soles,
                                                     const Eigen::Vector2d& com) noexcept {
  for (int side = 0; side < 2; ++side) {
    const double ratio = side == 0 ? s.retarget.ratios.left_leg : s.retarget.ratios.right_leg;
    const int other = 1 - side;
    // Tracking the operator only: while waiting, approaching from the robot's posture or returning home, the robot
    // keeps (or gets back) both feet on the ground.
    const bool want_lift = human_lifted[side] && rout.state == retarget::RetargetState::kTracking;
    if (contact[side] && want_lift && contact[other]) {
      // Release only with the measured CoM over the other foot (its footprint shrunk by the margin).
      stabilizer::FootRectangle r = s.foot;
      r.margin = std::min(0.49 * std::min(r.length, r.width), r.margin + s.support.com_margin);
      const stabilizer::FootPose p = footPose(soles[other]);
      if (stabilizer::makeSupportPolygon(r, other == 0 ? p : stabilizer::FootPose{},
                                         other == 1 ? p : stabilizer::FootPose{}, other == 0, other == 1,
                                         foot_polygon) &&
          foot_polygon.contains(com)) {
        contact[side] = false;
        lift[side] = 0.0;
        ++releases;
      }
    }
    if (!contact[side]) {
      const double target =
          want_lift ? std::clamp(has_human_heights ? ratio * human_gain[side] : s.support.max_lift,
                                 s.support.min_lift, s.support.max_lift)
                    : 0.0;
      const double step = s.support.lift_velocity * dt;
      lift[side] += std::clamp(target - lift[side], -step, step);
      if (!want_lift && lift[side] <= 0.0) {
        const double z_des = kin_des.framePose(model, sole[side]).translation().z();
        if (sim->contacts().foot_contact[side] || z_des <= z0 + 0.003) {
          contact[side] = true;
          contact_pose[side] = flatten(kin_des.framePose(model, sole[side]), z0);
        }
      }
    }
  }
}

RetargetingSimulation::RetargetingSimulation(const model::RobotModel& model, const RetargetSimSettings& settings)
    : impl_(std::make_unique<Impl>(model, settings)) {
  settings.validate(model);
  Impl& d = *impl_;
  d.nq = model.nq();
  d.nv = model.nv();
  d.nj = model.nj();
  d.dt = settings.wbc.dt;
  d.steps_per_tick = static_cast<int>(std::lround(settings.wbc.dt / settings.sim.time_step));
  d.z0 = settings.sole.face_below_frame;
  d.kin = model.createData();
  d.kin_des = model.createData();
  d.sole[0] = model.frameId(settings.frames.left_sole);
  d.sole[1] = model.frameId(settings.frames.right_sole);
  d.waist = model.frameId(settings.frames.waist);

  // The home posture placed on the ground: soles z0 above it.
  d.q = settings.home;
  d.v = Eigen::VectorXd::Zero(d.nv);
  d.kin.update(model, d.q, d.v);
  const double sole_z = 0.5 * (d.kin.framePose(model, d.sole[0]).translation().z() +
                               d.kin.framePose(model, d.sole[1]).translation().z());
  d.q[2] += d.z0 - sole_z;
  d.kin.update(model, d.q, d.v);
  d.home_com_z = d.kin.com().z();
  d.home_base_height = d.kin.framePose(model, d.waist).translation().z() -
                       0.5 * (d.kin.framePose(model, d.sole[0]).translation().z() +
                              d.kin.framePose(model, d.sole[1]).translation().z());
  d.q_des = d.q;
  d.v_des = d.v;
  d.posture_target = d.q.tail(d.nj);
  {
    // The joints of each leg: the joint columns of the sole's Jacobian that are not zero.
    Eigen::MatrixXd J(6, d.nv);
    for (int side = 0; side < 2; ++side) {
      d.kin.frameJacobian(model, d.sole[side], J);
      for (int j = 0; j < d.nj; ++j) {
        if (J.col(6 + j).norm() > 1e-12) d.leg_joints[side].push_back(j);
      }
    }
  }

  d.retargeter.configure(settings.retarget, model, settings.frames, d.q);
  d.rout = d.retargeter.makeOutput();
  d.stab.configure(settings.stabilizer);

  d.wbc = std::make_unique<wbc::WholeBodyController>(model, settings.wbc);
  d.task_com = d.wbc->taskIndex("com");
  d.task_foot[0] = d.wbc->taskIndex("left_foot");
  d.task_foot[1] = d.wbc->taskIndex("right_foot");
  d.task_posture = d.wbc->taskIndex("posture");
  if (d.wbc->task(d.task_com).type != wbc::TaskType::kCom) {
    throw std::invalid_argument("retarget sim: task 'com' must be of type com");
  }
  if (d.wbc->task(d.task_posture).type != wbc::TaskType::kPosture) {
    throw std::invalid_argument("retarget sim: task 'posture' must be of type posture");
  }
  for (int side = 0; side < 2; ++side) {
    const auto& t = d.wbc->task(d.task_foot[side]);
    const std::string& want = side == 0 ? settings.frames.left_sole : settings.frames.right_sole;
    if (t.type != wbc::TaskType::kPose || t.frame != want) {
      throw std::invalid_argument("retarget sim: task '" + t.name + "' must be a pose task on frame '" + want + "'");
    }
  }
  for (int i = 0; i < d.wbc->numTasks(); ++i) {
    const auto& t = d.wbc->task(i);
    if (i == d.task_com || i == d.task_posture || i == d.task_foot[0] || i == d.task_foot[1]) continue;
    const bool cartesian = t.name == "head" || t.name == "left_hand" || t.name == "right_hand";
    if (cartesian) {
      if (t.type != wbc::TaskType::kPosition) {
        throw std::invalid_argument("retarget sim: task '" + t.name + "' must be a position task (got " +
                                    wbc::toString(t.type) + ")");
      }
      const std::string& want = t.name == "head"        ? settings.frames.head
                                : t.name == "left_hand" ? settings.frames.left_hand
                                                        : settings.frames.right_hand;
      if (t.frame != want) {
        throw std::invalid_argument("retarget sim: task '" + t.name + "' must be on frame '" + want + "' (got '" +
                                    t.frame + "')");
      }
      if (t.name == "head") d.task_head = i;
      if (t.name == "left_hand") d.task_hand[0] = i;
      if (t.name == "right_hand") d.task_hand[1] = i;
      continue;
    }
    if (t.type != wbc::TaskType::kOrientation && t.type != wbc::TaskType::kHeight) {
      throw std::invalid_argument("retarget sim: task '" + t.name + "' (" + wbc::toString(t.type) +
                                  "): the loop drives com, posture, left_foot, right_foot, head, left_hand, "
                                  "right_hand; other tasks must be orientation or height tasks");
    }
    const Eigen::Isometry3d T = d.kin.framePose(model, model.frameId(t.frame));
    d.other_tasks.push_back({i, t.type, T.linear(), T.translation().z()});
  }
  d.wbc->setPostureTarget(d.task_posture, d.q.tail(d.nj));
  d.wbc->setEnabled(d.task_foot[0], false);
  d.wbc->setEnabled(d.task_foot[1], false);

  d.sim = std::make_unique<Simulator>(model, soleFramesOf(settings.sim, settings.frames));
  d.sim->reset(d.q, d.v);
  for (int side = 0; side < 2; ++side) {
    d.contact_pose[side] = flatten(d.kin.framePose(model, d.sole[side]), d.z0);
  }
  d.com_cmd = d.kin.com().head<2>();
  d.prev_com_z = d.home_com_z;
  d.monitor.configure(model, settings.sole, settings.frames, settings.fall);
}

RetargetingSimulation::~RetargetingSimulation() = default;

bool RetargetingSimulation::tick(const mocap::HumanSample* human) noexcept { return control(human) && advance(); }

bool RetargetingSimulation::control(const mocap::HumanSample* human) noexcept {
  Impl& d = *impl_;
  if (d.monitor.fallen()) return false;
  const auto wall0 = std::chrono::steady_clock::now();
  const model::RobotModel& model = d.model;
  const double t0 = d.sim->time();
  d.sim->state(d.q, d.v);

  // --- controller.
  const auto c0 = std::chrono::steady_clock::now();
  d.kin.update(model, d.q, d.v);
  d.kin_des.update(model, d.q_des, d.v_des);
  const Eigen::Isometry3d soles[2] = {d.kin.framePose(model, d.sole[0]), d.kin.framePose(model, d.sole[1])};
  const Eigen::Vector2d com_meas = d.kin.com().head<2>();

  // Retargeting.
  d.rin.t = t0;
  d.rin.sample = human;
  d.rin.left_sole = soles[0].translation().head<2>();
  d.rin.right_sole = soles[1].translation().head<2>();
  d.retargeter.step(d.rin, d.rout);
  const retarget::RetargetOutput& r = d.rout;

  // Support: the operator's, then the robot's.
  d.updateHumanSupport(human);
  d.updateRobotSupport(soles, com_meas);
  for (int side = 0; side < 2; ++side) d.wbc->setEnabled(d.task_foot[side], !d.contact[side]);
  d.wbc->setContacts(d.contact[0], d.contact_pose[0], d.contact[1], d.contact_pose[1]);
  for (int side = 0; side < 2; ++side) {
    if (d.contact[side]) continue;
    Eigen::Isometry3d target = d.contact_pose[side];
    target.translation().z() += d.lift[side];
    d.wbc->setPoseTarget(d.task_foot[side], target, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  }

  // CoM reference: the retargeted one (the robot's home offset between its soles without human CoM data).
  Eigen::Vector2d ref = Eigen::Vector2d::Zero(), ref_velocity = Eigen::Vector2d::Zero();
  if (r.has_com) {
    ref = r.com;
    ref_velocity = r.com_velocity;
    // In double support the lateral offset is kept within the limits: a CoM right above one sole with the other
    // foot still on the ground overloads the servos of the loaded leg (see com_offset_limit).
    const double lim = d.s.com_offset_limit;
    if (d.contact[0] && d.contact[1] && lim > 0.0 && (r.com_offset.x() < lim || r.com_offset.x() > 1.0 - lim)) {
      const Eigen::Vector2d o(std::clamp(r.com_offset.x(), lim, 1.0 - lim), r.com_offset.y());
      ref = retarget::comFromGroundOffset(o, d.rin.left_sole, d.rin.right_sole);
      const Eigen::Vector2d u = (d.rin.right_sole - d.rin.left_sole).normalized();
      ref_velocity -= ref_velocity.dot(u) * u;  // held at the limit along the line between the feet
    }
  } else {
    ref = retarget::comFromGroundOffset(d.retargeter.homeComOffset(), d.rin.left_sole, d.rin.right_sole);
  }
  if (d.has_prev_ref) {
    const Eigen::Vector2d a = (ref_velocity - d.prev_ref_velocity) / d.dt;
    const double alpha = d.dt / (d.s.acceleration_filter + d.dt);
    d.ref_acceleration += alpha * (a - d.ref_acceleration);
  }
  d.prev_ref_velocity = ref_velocity;
  d.has_prev_ref = true;

  // Stabiliser on the support polygon of the feet the controller keeps in contact.
  (void)stabilizer::makeSupportPolygon(d.s.foot, d.footPose(soles[0]), d.footPose(soles[1]), d.contact[0],
                                       d.contact[1], d.polygon);
  d.stab_in.reference_com = ref;
  d.stab_in.reference_com_velocity = ref_velocity;
  d.stab_in.reference_com_acceleration = d.ref_acceleration;
  {
    const double alpha = d.dt / (d.s.measured_velocity_filter + d.dt);
    d.measured_velocity += alpha * (d.kin.comVelocity().head<2>() - d.measured_velocity);
  }
  if (d.s.stabilizer_state == StabilizerState::kMeasured) {
    d.stab_in.measured_com = com_meas;
    d.stab_in.measured_com_velocity = d.measured_velocity;
  } else {
    d.stab_in.measured_com = d.com_cmd;
    d.stab_in.measured_com_velocity = d.com_cmd_velocity;
  }
  d.stab.step(d.stab_in, d.polygon, d.stab_out);
  // The stabilised velocity integrated into the command (a hold gives zero velocity), kept inside the support.
  d.com_cmd += d.dt * d.stab_out.com_velocity;
  d.com_cmd_velocity = d.stab_out.com_velocity;
  if (d.polygon.valid()) d.com_cmd = stabilizer::weightedProjection(d.polygon, d.com_cmd, Eigen::Vector2d::Ones());
  const double base_change = r.base_height - d.home_base_height;
  const double com_z = d.home_com_z + r.blend * d.s.com_height_offset + d.s.com_height_from_waist * base_change;
  const double com_vz = d.tick_count > 0 ? (com_z - d.prev_com_z) / d.dt : 0.0;
  d.prev_com_z = com_z;
  const Eigen::Vector3d com_ref(d.com_cmd.x(), d.com_cmd.y(), com_z);
  d.wbc->setComTarget(d.task_com, com_ref,
                      Eigen::Vector3d(d.stab_out.com_velocity.x(), d.stab_out.com_velocity.y(), com_vz));

  // Joints, Cartesian targets relative to the controller's waist, the other tasks at home.
  // The retargeted joints, except the legs of the feet in contact: their joints follow from the contacts, the CoM
  // and the waist (a posture pull there, e.g. the operator's knee bend, would only fight the CoM height).
  d.posture_target = r.q;
  for (int side = 0; side < 2; ++side) {
    if (!d.contact[side]) continue;
    for (const int j : d.leg_joints[side]) d.posture_target[j] = d.q_des[7 + j];
  }
  d.wbc->setPostureTarget(d.task_posture, d.posture_target);
  const Eigen::Vector3d waist = d.kin_des.framePose(model, d.waist).translation();
  if (d.task_head >= 0) {
    d.wbc->setPoseTarget(d.task_head, Eigen::Isometry3d(Eigen::Translation3d(waist + r.head)), Eigen::Vector3d::Zero(),
                         Eigen::Vector3d::Zero());
  }
  for (int side = 0; side < 2; ++side) {
    if (d.task_hand[side] < 0) continue;
    const Eigen::Vector3d& rel = side == 0 ? r.left_hand : r.right_hand;
    d.wbc->setPoseTarget(d.task_hand[side], Eigen::Isometry3d(Eigen::Translation3d(waist + rel)),
                         Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  }
  for (const auto& ot : d.other_tasks) {
    if (ot.type == wbc::TaskType::kHeight) {
      d.wbc->setHeightTarget(ot.task, ot.home_z + base_change, 0.0);
    } else {
      Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
      target.linear() = ot.home_R;
      d.wbc->setPoseTarget(ot.task, target, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    }
  }

  // Reference-state mode: the controller integrates its own configuration, the servos track it.
  const wbc::Command& cmd = d.wbc->step(d.q_des, d.v_des);
  d.sim->setJointReference(d.q_des.tail(d.nj), cmd.v.tail(d.nj));
  d.q_des = cmd.q_next;
  d.v_des = cmd.v;
  const double controller_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();

  d.tick_com_ref = com_ref;
  d.tick_ref = ref;
  d.tick_controller_time = controller_time;
  d.tick_wall0 = wall0;
  d.controlled = true;
  return true;
}

bool RetargetingSimulation::advance() noexcept {
  Impl& d = *impl_;
  if (d.monitor.fallen() || !d.controlled) return false;
  d.controlled = false;
  const model::RobotModel& model = d.model;
  const retarget::RetargetOutput& r = d.rout;
  const wbc::Command& cmd = d.wbc->command();
  const Eigen::Vector3d& com_ref = d.tick_com_ref;
  const Eigen::Vector2d& ref = d.tick_ref;
  const double controller_time = d.tick_controller_time;
  const auto wall0 = d.tick_wall0;

  // --- physics over the control period.
  d.monitor.physics(*d.sim, d.steps_per_tick);
  ++d.tick_count;

  // --- log and fall checks on the state after the period.
  d.sim->state(d.q, d.v);
  d.kin.update(model, d.q, d.v);
  RetargetSample& out = d.sample;
  WalkSample& s = out.walk;
  s.com_ref = com_ref;
  s.zmp_ref = d.stab_out.zmp;
  s.controller_time = controller_time;
  s.torque_margin = cmd.torque_margin;
  d.monitor.observe(*d.sim, d.q, d.kin.com(), s);
  out.com_retarget = ref;
  out.zmp_unstabilised = d.stab_out.zmp_reference;
  out.support[0] = d.contact[0];
  out.support[1] = d.contact[1];
  out.human_lifted[0] = d.human_lifted[0];
  out.human_lifted[1] = d.human_lifted[1];
  out.state = r.state;
  out.stabilizer_saturated = d.stab_out.saturated;
  if (d.polygon.valid()) {
    d.polygon.boundingBox(out.support_lower, out.support_upper);
  } else {
    out.support_lower.setConstant(std::numeric_limits<double>::quiet_NaN());
    out.support_upper.setConstant(std::numeric_limits<double>::quiet_NaN());
  }

  // --- statistics.
  d.monitor.record(s);
  if (r.state == retarget::RetargetState::kTracking) {
    d.retarget_sq += (s.com.head<2>() - ref).squaredNorm();
    ++d.retarget_n;
  }
  if (out.stabilizer_saturated) ++d.saturated;
  if (!d.contact[0] || !d.contact[1]) d.single_support_time += d.dt;
  d.monitor.addWallTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
  return !d.monitor.fallen();
}

const RetargetSample& RetargetingSimulation::sample() const noexcept { return impl_->sample; }
double RetargetingSimulation::time() const noexcept { return impl_->sim->time(); }
bool RetargetingSimulation::fallen() const noexcept { return impl_->monitor.fallen(); }
const retarget::Retargeter& RetargetingSimulation::retargeter() const noexcept { return impl_->retargeter; }
const wbc::WholeBodyController& RetargetingSimulation::controller() const noexcept { return *impl_->wbc; }
const Simulator& RetargetingSimulation::simulator() const noexcept { return *impl_->sim; }
const RetargetSimSettings& RetargetingSimulation::settings() const noexcept { return impl_->s; }

RetargetSummary RetargetingSimulation::summary() const {
  const Impl& d = *impl_;
  RetargetSummary out;
  d.monitor.fill(out, d.sim->time());
  out.com_retarget_rms_error = d.retarget_n > 0 ? std::sqrt(d.retarget_sq / static_cast<double>(d.retarget_n)) : 0.0;
  out.controller_failures = d.wbc->failures();
  out.stabilizer_saturated = d.saturated;
  out.stabilizer_fallbacks = d.stab.counters().fallbacks;
  out.stabilizer_held = d.stab.counters().held;
  out.single_support_time = d.single_support_time;
  out.foot_releases = d.releases;
  out.retarget = d.retargeter.counters();
  return out;
}

TeleopResult runTeleop(RetargetingSimulation& simulation, mocap::mxtp::Receiver& receiver,
                       const TeleopOptions& options, const std::function<void(const RetargetSample&)>& on_sample,
                       const std::atomic<bool>* stop) {
  TeleopResult out;
  mocap::HumanSample sample;
  const double dt = simulation.settings().wbc.dt;
  const double t_start = simulation.time();
  const auto wall0 = std::chrono::steady_clock::now();
  bool had_data = false;
  while (options.duration <= 0.0 || simulation.time() - t_start + 0.5 * dt < options.duration) {
    if (stop != nullptr && stop->load()) {
      out.stopped = true;
      break;
    }
    const bool got = receiver.poll(sample, 0) == mocap::mxtp::Receiver::PollStatus::kSample;
    if (got) {
      ++out.samples;
      had_data = true;
    }
    const bool ok = simulation.tick(got ? &sample : nullptr);
    ++out.ticks;
    if (on_sample) on_sample(simulation.sample());
    if (!ok) {
      out.fell = true;
      break;
    }
    const retarget::RetargetState st = simulation.retargeter().state();
    if (had_data && (st == retarget::RetargetState::kReturning || st == retarget::RetargetState::kHome)) {
      out.stream_stopped = true;
    }
    if (options.duration <= 0.0 && had_data && st == retarget::RetargetState::kHome) break;
    if (options.real_time) {
      std::this_thread::sleep_until(wall0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                std::chrono::duration<double>(simulation.time() - t_start)));
    }
  }
  return out;
}

}  // namespace locoman::sim
