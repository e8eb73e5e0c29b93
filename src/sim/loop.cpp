#include "locoman/sim/loop.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "sim/closed_loop.hpp"

namespace locoman::sim {
namespace {

// The estimator hook: the simulated sensors after every physics step, the filter at each IMU sample, and its errors
// against the truth at the end of each tick (sim.csv's est_ columns, the summary's est_ lines).
struct EstimationHook final : detail::PhysicsObserver {
  const model::RobotModel& model;
  LoopEstimationSettings s;
  estimation::SensorSuite sensors;
  estimation::FloatingBaseEstimator estimator;
  std::string sole[2];
  Eigen::VectorXd tq, tv;
  estimation::TruthView truth;
  EstimationStatistics stats;
  double base_sq = 0.0, vel_sq = 0.0, com_sq = 0.0, comv_sq = 0.0;
  long n = 0;
  Eigen::Vector2d last_xy = Eigen::Vector2d::Zero();
  bool have_xy = false;

  static estimation::EstimatorSettings estimatorSettings(LoopEstimationSettings e, const model::RobotFrames& frames,
                                                         double gravity) {
    e.estimator.left_sole = frames.left_sole;
    e.estimator.right_sole = frames.right_sole;
    e.estimator.gravity = gravity;
    return e.estimator;
  }
  static estimation::SensorSettings sensorSettings(LoopEstimationSettings e, double gravity) {
    e.sensors.gravity = gravity;
    return e.sensors;
  }

  EstimationHook(const model::RobotModel& m, const LoopEstimationSettings& e, const model::RobotFrames& frames,
                 const SimulatorSettings& sim)
      : model(m),
        s(e),
        sensors(m.nj(), sim.time_step, sensorSettings(e, sim.gravity)),
        estimator(m, estimatorSettings(e, frames, sim.gravity)),
        sole{frames.left_sole, frames.right_sole},
        tq(Eigen::VectorXd::Zero(m.nq())),
        tv(Eigen::VectorXd::Zero(m.nv())) {
    truth.q = &tq;
    truth.v = &tv;
    stats.enabled = true;
    stats.feedback = e.feedback;
  }

  void reset(const Simulator& sim) noexcept {
    sim.state(tq, tv);
    sensors.reset();
    estimator.reset(tq, tv);
  }

  void afterStep(const Simulator& sim) noexcept override {
    sim.state(tq, tv);
    truth.t = sim.time();
    const ContactState& c = sim.contacts();
    for (int side = 0; side < 2; ++side) {
      // The ground's wrench (world; moment about the world origin) in the sole frame, about its origin.
      const Eigen::Isometry3d T = sim.framePose(sole[side]);
      const Eigen::Vector3d f = c.foot_wrench[side].head<3>();
      const Eigen::Vector3d m0 = c.foot_wrench[side].tail<3>();
      truth.sole_wrench[side].head<3>() = T.linear().transpose() * f;
      truth.sole_wrench[side].tail<3>() = T.linear().transpose() * (m0 - T.translation().cross(f));
    }
    const int got = sensors.update(truth);
    if ((got & estimation::SensorSuite::kForceTorque) != 0 && s.contacts_at_force_rate) {
      estimator.detectContacts(sensors.wrenches());
    }
    if ((got & estimation::SensorSuite::kImu) != 0 && sensors.hasSamples()) {
      estimator.step(sensors.imu(), sensors.encoders(), sensors.wrenches());
    }
  }

  // The tick's errors against the truth (q, v, com, com velocity of the simulator after the tick).
  void observe(const Simulator& sim, const Eigen::VectorXd& q, const Eigen::VectorXd& v, const Eigen::Vector3d& com,
               const Eigen::Vector3d& com_velocity, WalkSample& out) noexcept {
    out.est_base = estimator.basePosition();
    out.est_com = estimator.com();
    const double eb = (estimator.basePosition() - q.head<3>()).norm();
    const double ev = (estimator.baseVelocity() - v.head<3>()).norm();
    const double ec = (estimator.com() - com).norm();
    const double ecv = (estimator.comVelocity() - com_velocity).norm();
    out.est_base_error = eb;
    out.est_com_error = ec;
    out.est_base_velocity_error = ev;
    out.est_com_velocity_error = ecv;
    base_sq += eb * eb;
    vel_sq += ev * ev;
    com_sq += ec * ec;
    comv_sq += ecv * ecv;
    ++n;
    stats.base_max_error = std::max(stats.base_max_error, eb);
    stats.com_max_error = std::max(stats.com_max_error, ec);
    const Eigen::Matrix3d Rt = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix();
    const Eigen::Matrix3d& Re = estimator.baseRotation();
    const double cos_tilt = std::clamp(Rt.col(2).dot(Re.col(2)), -1.0, 1.0);
    stats.tilt_max_error = std::max(stats.tilt_max_error, std::acos(cos_tilt));
    const double yaw_t = std::atan2(Rt(1, 0), Rt(0, 0)), yaw_e = std::atan2(Re(1, 0), Re(0, 0));
    stats.yaw_final_error = std::abs(std::remainder(yaw_e - yaw_t, 2.0 * M_PI));
    stats.base_final_error = eb;
    stats.base_xy_final_error = (estimator.basePosition().head<2>() - q.head<2>()).norm();
    const Eigen::Vector2d xy = q.head<2>();
    if (have_xy) stats.path_length += (xy - last_xy).norm();
    last_xy = xy;
    have_xy = true;
    stats.drift_per_metre = stats.path_length > 0.1 ? stats.base_xy_final_error / stats.path_length : 0.0;
    for (int side = 0; side < 2; ++side) {
      if (estimator.contact(side) != sim.contacts().foot_contact[side]) {
        ++stats.contact_mismatch_ticks;
        break;
      }
    }
    stats.resets = estimator.resets();
    stats.rejected = estimator.rejectedMeasurements();
    const double k = 1.0 / static_cast<double>(std::max<long>(1, n));
    stats.base_rms_error = std::sqrt(base_sq * k);
    stats.base_velocity_rms_error = std::sqrt(vel_sq * k);
    stats.com_rms_error = std::sqrt(com_sq * k);
    stats.com_velocity_rms_error = std::sqrt(comv_sq * k);
  }
};

}  // namespace

struct ClosedLoop::Impl {
  const model::RobotModel& model;
  control::RuntimeSettings rs;
  LoopSettings ls;
  std::unique_ptr<control::Runtime> runtime;
  std::unique_ptr<Simulator> sim;
  model::KinematicsData kin;
  control::MeasuredState measured;
  Eigen::VectorXd q, v, q_initial;
  int steps_per_tick = 10;
  bool controlled = false;
  double tick_controller_time = 0.0;
  std::chrono::steady_clock::time_point tick_wall0;
  LoopSample sample;
  detail::LoopMonitor monitor;
  Disturbances faults;  // the loop's counts (input lost, non-finite commands)
  std::unique_ptr<EstimationHook> est;  // nullptr: estimation off
  // With the estimate: the joints' observer (LoopEstimationSettings::joint_filter) and the last velocity command.
  Eigen::VectorXd qdot_prev;
  estimation::EncoderSample observed;
  bool have_observed = false;

  Impl(const model::RobotModel& m, const control::RuntimeSettings& r, const LoopSettings& l)
      : model(m), rs(r), ls(l), kin(m.createData()) {}

  void readState() noexcept {
    sim->state(q, v);
    measured.t = sim->time();
    if (est && ls.estimation.feedback) {
      // The controllers read the estimate: the filter's base, the encoders' joints, the F/T sensors' contacts.
      measured.q = est->estimator.q();
      measured.v = est->estimator.v();
      measured.foot_contact[0] = est->estimator.contact(0);
      measured.foot_contact[1] = est->estimator.contact(1);
      if (ls.estimation.compensate_latency && est->sensors.hasSamples()) {
        // Carried from the filter's time (the IMU sample's, 9 ms old at a tick with the default IMU) to the newest
        // encoder sample's (1 ms old): a controller that differentiates or servoes to a stale, inconsistent base
        // and joint state falls (docs/estimation.md).
        const estimation::EncoderSample& enc = est->sensors.encoders();
        const double tau = ls.estimation.joint_filter;
        if (tau > 0.0 && have_observed && enc.q.allFinite()) {
          // The joints' observer: the last velocity command integrated over the tick, pulled towards the encoders
          // with time constant tau. The encoders' quantum (1.5 mrad) makes the joints step from tick to tick, and the
          // stance legs' constraint servos turn each step into internal force (joints at their effort bound in 4 %
          // of the walking ticks with the raw encoders, under 2 % with tau = 0.2 s; docs/estimation.md).
          // Its velocity: the command plus the correction's rate (the encoders' windowed difference steps by a
          // quantum over its window, 0.15 rad/s).
          const double k = std::min(1.0, rs.wbc.dt / tau);
          observed.qdot = qdot_prev + (k / rs.wbc.dt) * (enc.q - observed.q - rs.wbc.dt * qdot_prev);
          observed.q += rs.wbc.dt * qdot_prev;
          observed.q += k * (enc.q - observed.q);
          if (!ls.estimation.observer_velocity) observed.qdot = enc.qdot;
        } else if (enc.q.allFinite()) {
          observed.q = enc.q;
          observed.qdot = enc.qdot;
          have_observed = tau > 0.0;
        }
        observed.t = enc.t;
        est->estimator.propagate(observed);
        measured.q = est->estimator.qNow();
        measured.v = est->estimator.vNow();
      }
      if (!ls.estimation.tilt_bias.isZero()) {
        // A biased estimator (control cases): the base tilted by the bias in the world frame.
        const Eigen::Quaterniond Q(measured.q[6], measured.q[3], measured.q[4], measured.q[5]);
        const Eigen::Quaterniond B = Eigen::Quaterniond(
            Eigen::AngleAxisd(ls.estimation.tilt_bias.y(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(ls.estimation.tilt_bias.x(), Eigen::Vector3d::UnitX()));
        const Eigen::Quaterniond T = (B * Q).normalized();
        measured.q[3] = T.x();
        measured.q[4] = T.y();
        measured.q[5] = T.z();
        measured.q[6] = T.w();
      }
      return;
    }
    measured.q = q;
    measured.v = v;
    measured.foot_contact[0] = sim->contacts().foot_contact[0];
    measured.foot_contact[1] = sim->contacts().foot_contact[1];
  }
};

ClosedLoop::ClosedLoop(const model::RobotModel& model, const control::RuntimeSettings& runtime,
                       const LoopSettings& loop)
    : impl_(std::make_unique<Impl>(model, runtime, loop)) {
  Impl& d = *impl_;
  SimulatorSettings sim_settings = detail::soleFramesOf(loop.sim, runtime.robot.frames);
  if (loop.estimation.enabled && loop.estimation.feedback && loop.estimation.servo_on_encoders &&
      sim_settings.servo_encoder_resolution == 0.0) {
    sim_settings.servo_encoder_resolution = loop.estimation.sensors.encoders.resolution;
  }
  sim_settings.validate();
  const double ratio = runtime.wbc.dt / loop.sim.time_step;
  if (std::abs(ratio - std::round(ratio)) > 1e-9 || std::round(ratio) < 1) {
    throw std::invalid_argument("closed loop: the control period (" + std::to_string(runtime.wbc.dt) +
                                " s) must be a whole number of physics steps (" + std::to_string(loop.sim.time_step) +
                                " s)");
  }
  if (!(loop.fall.min_base_height > 0.0) || !(loop.fall.max_base_tilt > 0.0)) {
    throw std::invalid_argument("closed loop: fall thresholds must be positive");
  }
  d.steps_per_tick = static_cast<int>(std::lround(ratio));
  d.runtime = std::make_unique<control::Runtime>(model, runtime);
  // The home posture placed on the ground: its soles z0 above it.
  d.q = runtime.robot.home;
  d.v = Eigen::VectorXd::Zero(model.nv());
  d.kin.update(model, d.q, d.v);
  const double sole_z = 0.5 * (d.kin.framePose(model, model.frameId(runtime.robot.frames.left_sole)).translation().z() +
                               d.kin.framePose(model, model.frameId(runtime.robot.frames.right_sole)).translation().z());
  d.q[2] += runtime.robot.sole.face_below_frame - sole_z;
  if (loop.initial_configuration.size() > 0) {
    if (loop.initial_configuration.size() != model.nq() || !loop.initial_configuration.allFinite()) {
      throw std::invalid_argument("closed loop: initial_configuration must have " + std::to_string(model.nq()) +
                                  " finite values, got " + std::to_string(loop.initial_configuration.size()));
    }
    d.q = loop.initial_configuration;
    d.q.segment<4>(3).normalize();
  }
  d.q_initial = d.q;
  d.sim = std::make_unique<Simulator>(model, sim_settings);
  d.sim->reset(d.q, d.v);
  if (loop.estimation.enabled) {
    d.est = std::make_unique<EstimationHook>(model, loop.estimation, runtime.robot.frames, sim_settings);
    d.est->reset(*d.sim);
  }
  d.measured.q = d.q;
  d.measured.v = d.v;
  d.qdot_prev = Eigen::VectorXd::Zero(model.nj());
  d.observed.q = Eigen::VectorXd::Zero(model.nj());
  d.observed.qdot = Eigen::VectorXd::Zero(model.nj());
  d.readState();
  d.runtime->reset(d.measured);
  d.monitor.configure(model, runtime.robot.sole, runtime.robot.frames, loop.fall, loop.timing_log);
}

ClosedLoop::~ClosedLoop() = default;

bool ClosedLoop::control(const control::OperatorInput& input, const mocap::HumanSample* mocap) noexcept {
  Impl& d = *impl_;
  if (d.monitor.fallen()) return false;
  d.tick_wall0 = std::chrono::steady_clock::now();
  d.readState();
  const auto c0 = std::chrono::steady_clock::now();
  const control::RuntimeOutput& out = d.runtime->step(d.measured, input, mocap);
  d.sim->setJointReference(out.q_ref, out.qdot_ref);
  if (out.qdot_ref.allFinite()) d.qdot_prev = out.qdot_ref;
  if (!input.device_ok) ++d.faults.input_lost_ticks;
  if (!out.q_ref.allFinite() || !out.qdot_ref.allFinite()) ++d.faults.nonfinite_commands;
  d.tick_controller_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  d.controlled = true;
  return true;
}

bool ClosedLoop::advance() noexcept {
  Impl& d = *impl_;
  if (d.monitor.fallen() || !d.controlled) return false;
  d.controlled = false;
  const control::RuntimeOutput& out = d.runtime->output();
  d.monitor.physics(*d.sim, d.steps_per_tick, d.est.get());
  d.sim->state(d.q, d.v);
  d.kin.update(d.model, d.q, d.v);
  LoopSample& s = d.sample;
  s.walk.com_ref = out.com_ref;
  s.walk.zmp_ref = out.zmp_ref;
  s.walk.controller_time = d.tick_controller_time;
  s.walk.torque_margin = out.torque_margin;
  d.monitor.observe(*d.sim, d.q, d.kin.com(), s.walk);
  if (d.est) {
    d.est->observe(*d.sim, d.q, d.v, d.kin.com(), d.kin.comVelocity(), s.walk);
  } else {
    s.walk.est_base = d.q.head<3>();
    s.walk.est_com = d.kin.com();
  }
  s.mode = out.mode;
  s.switching = out.switching;
  s.blend = out.blend;
  s.low_level = out.low_level;
  d.monitor.record(s.walk);
  d.monitor.addWallTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - d.tick_wall0).count());
  return !d.monitor.fallen();
}

const LoopSample& ClosedLoop::sample() const noexcept { return impl_->sample; }

LoopStatistics ClosedLoop::statistics() const {
  const Impl& d = *impl_;
  LoopStatistics out;
  d.monitor.fill(out, d.sim->time());
  out.controller_failures = d.runtime->controller().failures();
  out.disturbances = d.sim->disturbances();
  out.disturbances.input_lost_ticks = d.faults.input_lost_ticks;
  out.disturbances.nonfinite_commands = d.faults.nonfinite_commands;
  if (d.est) out.estimation = d.est->stats;
  return out;
}

double ClosedLoop::time() const noexcept { return impl_->sim->time(); }
bool ClosedLoop::fallen() const noexcept { return impl_->monitor.fallen(); }
control::Runtime& ClosedLoop::runtime() noexcept { return *impl_->runtime; }
const control::Runtime& ClosedLoop::runtime() const noexcept { return *impl_->runtime; }
const Simulator& ClosedLoop::simulator() const noexcept { return *impl_->sim; }
Simulator& ClosedLoop::simulator() noexcept { return *impl_->sim; }
void ClosedLoop::state(Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> v) const noexcept {
  impl_->sim->state(q, v);
}
const Eigen::VectorXd& ClosedLoop::initialConfiguration() const noexcept { return impl_->q_initial; }
const estimation::FloatingBaseEstimator* ClosedLoop::estimator() const noexcept {
  return impl_->est ? &impl_->est->estimator : nullptr;
}
const estimation::SensorSuite* ClosedLoop::sensors() const noexcept {
  return impl_->est ? &impl_->est->sensors : nullptr;
}

}  // namespace locoman::sim
