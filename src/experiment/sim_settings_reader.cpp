#include "experiment/sim_settings_reader.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>

#include "locoman/core/strings.hpp"

namespace locoman::io::detail {

KeyLocation readSimulatorKeys(MapReader& m, sim::SimulatorSettings& s) {
  s.time_step = m.positive("time_step");
  s.friction = m.positive("friction");
  s.contact_force_threshold = m.positive("contact_force_threshold");
  s.servo = m.string("servo");  // its values are checked by validateSimulator
  s.implicit_pd_joints = m.stringList("implicit_pd_joints");
  const KeyLocation at{m.file(), m.lineOf("implicit_pd_joints"), m.keyPath("implicit_pd_joints")};
  s.servo_position_gain = m.positive("servo_position_gain");
  s.servo_velocity_lag = m.number("servo_velocity_lag");
  s.servo_constraint_mixing = m.positive("servo_constraint_mixing");
  s.servo_engage_height = m.number("servo_engage_height");
  s.servo_full_effort_error = m.positive("servo_full_effort_error");
  s.servo_time_constant = m.positive("servo_time_constant");
  s.servo_saturation = m.boolean("servo_saturation", true);
  // The plant's departure from the controller's model (optional; none by default).
  s.joint_friction = m.number("joint_friction", 0.0);
  if (std::optional<MapReader> mm = m.optionalMap("mismatch")) {
    s.mismatch.link_mass_spread = mm->number("link_mass_spread", 0.0);
    s.mismatch.link_com_spread = mm->number("link_com_spread", 0.0);
    const double seed = mm->number("seed", 1.0);
    if (!(seed >= 0.0 && seed <= 4294967295.0) || seed != std::floor(seed)) {
      throw mm->error("seed", "expected an integer in [0, 2^32 - 1], got " + std::to_string(seed));
    }
    s.mismatch.seed = static_cast<std::uint32_t>(seed);
    if (mm->has("com_offset")) {
      const std::vector<double> c = mm->numberList("com_offset", 3);
      s.mismatch.com_offset = Eigen::Vector3d(c[0], c[1], c[2]);
    }
    try {
      sim::SimulatorSettings probe;  // the mismatch's ranges, reported at their keys
      probe.mismatch = s.mismatch;
      probe.validate();
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      std::string key = "com_offset";
      for (const char* k : {"link_mass_spread", "link_com_spread"}) {
        if (what.find(k) != std::string::npos) key = k;
      }
      throw mm->error(key, what);
    }
    mm->finish();
  }
  return at;
}

void checkSimulatorJoints(const KeyLocation& at, const sim::SimulatorSettings& s, const model::RobotModel& model) {
  const std::vector<std::string>& joints = model.jointNames();
  for (const std::string& name : s.implicit_pd_joints) {
    if (std::find(joints.begin(), joints.end(), name) == joints.end()) {
      throw ConfigError(at.file, at.line, at.key_path,
                        "unknown robot joint '" + name + "'; did you mean '" + closestName(name, joints) + "'?");
    }
  }
}

void validateSimulator(const MapReader& m, const sim::SimulatorSettings& s) {
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    // The message names the field (SimulatorSettings::validate); the last match is the most specific one.
    const std::string what = e.what();
    std::string key = "time_step";
    for (const char* k : {"servo", "friction", "contact_force_threshold", "servo_full_effort_error",
                          "servo_time_constant", "joint_damping", "servo_position_gain", "servo_constraint_mixing",
                          "servo_velocity_lag", "servo_engage_height", "joint_friction"}) {
      if (what.find(k) != std::string::npos) key = k;
    }
    throw m.error(key, what);
  }
}

void readFallKeys(MapReader m, sim::FallSettings& fall) {
  fall.min_base_height = m.positive("min_base_height");
  fall.max_base_tilt = m.positive("max_base_tilt");
  m.finish();
}


void readEstimationKeys(std::optional<MapReader> m, sim::LoopEstimationSettings& e, double time_step) {
  if (!m) return;
  e.enabled = m->boolean("enabled", e.enabled);
  e.feedback = m->boolean("feedback", e.feedback);
  e.compensate_latency = m->boolean("compensate_latency", e.compensate_latency);
  e.joint_filter = m->number("joint_filter", e.joint_filter);
  e.contacts_at_force_rate = m->boolean("contacts_at_force_rate", e.contacts_at_force_rate);
  e.observer_velocity = m->boolean("observer_velocity", e.observer_velocity);
  e.servo_on_encoders = m->boolean("servo_on_encoders", e.servo_on_encoders);
  if (!(e.joint_filter >= 0.0 && e.joint_filter <= 10.0)) {
    throw m->error("joint_filter", "must be in [0, 10] s, got " + std::to_string(e.joint_filter));
  }
  auto vec3 = [](MapReader& r, const std::string& key, Eigen::Vector3d& out) {
    if (!r.has(key)) return;
    const std::vector<double> v = r.numberList(key, 3);
    out = Eigen::Vector3d(v[0], v[1], v[2]);
  };
  if (auto sm = m->optionalMap("sensors")) {
    auto& ss = e.sensors;
    ss.seed = static_cast<std::uint32_t>(sm->number("seed", ss.seed));
    if (auto r = sm->optionalMap("encoders")) {
      auto& x = ss.encoders;
      x.period = r->number("period", x.period);
      x.latency = r->number("latency", x.latency);
      x.resolution = r->number("resolution", x.resolution);
      x.velocity_window = r->number("velocity_window", x.velocity_window);
      r->finish();
    }
    if (auto r = sm->optionalMap("imu")) {
      auto& x = ss.imu;
      x.period = r->number("period", x.period);
      x.latency = r->number("latency", x.latency);
      x.gyro_noise_density = r->number("gyro_noise_density", x.gyro_noise_density);
      x.gyro_bias = r->number("gyro_bias", x.gyro_bias);
      x.gyro_bias_walk = r->number("gyro_bias_walk", x.gyro_bias_walk);
      x.accel_noise_density = r->number("accel_noise_density", x.accel_noise_density);
      x.accel_bias = r->number("accel_bias", x.accel_bias);
      x.accel_bias_walk = r->number("accel_bias_walk", x.accel_bias_walk);
      x.orientation_noise = r->number("orientation_noise", x.orientation_noise);
      vec3(*r, "gyro_offset", x.gyro_offset);
      vec3(*r, "accel_offset", x.accel_offset);
      r->finish();
    }
    if (auto r = sm->optionalMap("force_torque")) {
      auto& x = ss.force_torque;
      x.period = r->number("period", x.period);
      x.latency = r->number("latency", x.latency);
      x.force_noise = r->number("force_noise", x.force_noise);
      x.torque_noise = r->number("torque_noise", x.torque_noise);
      r->finish();
    }
    sm->finish();
    try {
      ss.validate(time_step);
    } catch (const std::invalid_argument& ex) {
      throw sm->error("", ex.what());
    }
  }
  if (auto r = m->optionalMap("estimator")) {
    auto& x = e.estimator;
    x.use_kinematics = r->boolean("use_kinematics", x.use_kinematics);
    x.accel_noise = r->number("accel_noise", x.accel_noise);
    x.gyro_noise = r->number("gyro_noise", x.gyro_noise);
    x.accel_bias_walk = r->number("accel_bias_walk", x.accel_bias_walk);
    x.gyro_bias_walk = r->number("gyro_bias_walk", x.gyro_bias_walk);
    x.foot_slip = r->number("foot_slip", x.foot_slip);
    x.kinematics_noise = r->number("kinematics_noise", x.kinematics_noise);
    x.contact_on = r->number("contact_on", x.contact_on);
    x.contact_off = r->number("contact_off", x.contact_off);
    x.innovation_gate = r->number("innovation_gate", x.innovation_gate);
    x.max_position_sigma = r->number("max_position_sigma", x.max_position_sigma);
    r->finish();
    sim::LoopEstimationSettings check = e;
    check.estimator.left_sole = "left";
    check.estimator.right_sole = "right";
    try {
      check.estimator.validate();
    } catch (const std::invalid_argument& ex) {
      throw r->error("", ex.what());
    }
  }
  m->finish();
}

std::string estimationYaml(const sim::LoopEstimationSettings& e, const std::string& in) {
  std::ostringstream o;
  o.precision(10);
  const auto& s = e.sensors;
  const auto& x = e.estimator;
  auto v3 = [](const Eigen::Vector3d& v) {
    std::ostringstream t;
    t.precision(10);
    t << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
    return t.str();
  };
  o << in << "enabled: " << (e.enabled ? "true" : "false") << "\n"
    << in << "feedback: " << (e.feedback ? "true" : "false") << "\n"
    << in << "sensors:\n"
    << in << "  seed: " << s.seed << "\n"
    << in << "  encoders: {period: " << s.encoders.period << ", latency: " << s.encoders.latency
    << ", resolution: " << s.encoders.resolution << ", velocity_window: " << s.encoders.velocity_window << "}\n"
    << in << "  imu: {period: " << s.imu.period << ", latency: " << s.imu.latency
    << ", gyro_noise_density: " << s.imu.gyro_noise_density << ", gyro_bias: " << s.imu.gyro_bias
    << ", gyro_bias_walk: " << s.imu.gyro_bias_walk << ", accel_noise_density: " << s.imu.accel_noise_density
    << ", accel_bias: " << s.imu.accel_bias << ", accel_bias_walk: " << s.imu.accel_bias_walk
    << ", orientation_noise: " << s.imu.orientation_noise << ", gyro_offset: " << v3(s.imu.gyro_offset)
    << ", accel_offset: " << v3(s.imu.accel_offset) << "}\n"
    << in << "  force_torque: {period: " << s.force_torque.period << ", latency: " << s.force_torque.latency
    << ", force_noise: " << s.force_torque.force_noise << ", torque_noise: " << s.force_torque.torque_noise << "}\n"
    << in << "estimator: {use_kinematics: " << (x.use_kinematics ? "true" : "false")
    << ", accel_noise: " << x.accel_noise << ", gyro_noise: " << x.gyro_noise
    << ", accel_bias_walk: " << x.accel_bias_walk << ", gyro_bias_walk: " << x.gyro_bias_walk
    << ", foot_slip: " << x.foot_slip << ", kinematics_noise: " << x.kinematics_noise
    << ", contact_on: " << x.contact_on << ", contact_off: " << x.contact_off
    << ", innovation_gate: " << x.innovation_gate << ", max_position_sigma: " << x.max_position_sigma << "}\n";
  return o.str();
}

}  // namespace locoman::io::detail
