#include "locoman/io/walk_config.hpp"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <sstream>

#include "io/sim_settings_reader.hpp"
#include "io/yaml_reader.hpp"
#include "locoman/core/error.hpp"
#include "locoman/core/strings.hpp"
#include "locoman/qp/solver.hpp"

namespace locoman::io {

namespace fs = std::filesystem;

namespace {

// "a, b, c"
std::string joined(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  return list;
}

}  // namespace

WalkConfig loadWalkConfig(const std::string& path) {
  const YAML::Node node = loadYamlFile(path);
  MapReader root(node, path, "");
  requireSchemaVersion(root, 1);
  WalkConfig c;
  c.source_file = path;
  const fs::path gait_rel = root.string("gait");
  const std::string gait_file =
      (gait_rel.is_absolute() ? gait_rel : fs::path(path).parent_path() / gait_rel).lexically_normal().string();
  c.gait = loadGaitConfig(gait_file);
  c.robot = loadRobot(c.gait.robot_file);
  if (!c.robot.description.home) {
    throw ConfigError(c.gait.robot_file, 0, "home_posture",
                      "the robot has no solved home posture (run `locoman model home --robot " + c.gait.robot_file +
                          "`)");
  }
  auto& s = c.settings;
  s.gait = c.gait.settings;
  s.left_foot = c.gait.left_foot;
  s.right_foot = c.gait.right_foot;
  s.sole = c.robot.description.sole;
  s.frames = c.robot.description.frames;
  s.home = c.robot.description.home->q;
  {
    MapReader w = root.map("controller");
    auto& k = s.wbc;
    k.dt = w.positive("dt");
    k.contact_gain = w.positive("contact_gain");
    k.regularization = w.positive("regularization");
    k.hierarchy_tolerance = w.positive("hierarchy_tolerance");
    k.joint_limit_margin = w.number("joint_limit_margin");
    k.default_velocity_limit = w.positive("default_velocity_limit");
    k.default_effort_limit = w.positive("default_effort_limit");
    k.torque_activation = w.positive("torque_activation");
    k.max_torque_rows = w.integer("max_torque_rows");
    k.solver = w.string("solver");
    {
      bool known = false;
      std::string names;
      for (const auto n : qp::solverNames()) {
        known = known || n == k.solver;
        names += (names.empty() ? "" : ", ") + std::string(n);
      }
      if (!known) throw w.error("solver", "unknown QP solver '" + k.solver + "' (expected one of " + names + ")");
    }
    k.left_foot_frame = s.frames.left_sole;
    k.right_foot_frame = s.frames.right_sole;
    k.gravity = s.gait.gravity;
    MapReader tasks = w.map("tasks");
    for (const std::string& name : tasks.keys()) {
      MapReader t = tasks.map(name);
      wbc::TaskSettings ts;
      ts.name = name;
      const std::string type = t.string("type");
      try {
        ts.type = wbc::taskTypeFromString(type);
      } catch (const std::invalid_argument& e) {
        throw t.error("type", e.what());
      }
      const bool frame_task = ts.type != wbc::TaskType::kCom && ts.type != wbc::TaskType::kPosture;
      if (frame_task) {
        ts.frame = t.string("frame");
        if (!c.robot.model->hasFrame(ts.frame)) {
          std::vector<std::string> names;
          for (int f = 0; f < c.robot.model->numFrames(); ++f) names.push_back(c.robot.model->frameName(f));
          throw t.error("frame", "unknown frame '" + ts.frame + "' (did you mean '" + closestName(ts.frame, names) +
                                     "'?)");
        }
      }
      ts.gain = t.number("gain");
      ts.weight = t.positive("weight");
      ts.priority = t.integer("priority");
      ts.enabled = t.boolean("enabled", true);
      t.finish();
      k.tasks.push_back(ts);
    }
    tasks.finish();
    w.finish();
    try {
      k.validate();
    } catch (const std::invalid_argument& e) {
      const std::string what = e.what();
      throw w.error(what.find("task '") != std::string::npos ? "tasks" : "dt", what);
    }
  }
  {
    MapReader m = root.map("simulation");
    auto& p = s.sim;
    p.left_sole_frame = s.frames.left_sole;
    p.right_sole_frame = s.frames.right_sole;
    detail::checkSimulatorJoints(detail::readSimulatorKeys(m, p), p, *c.robot.model);
    p.joint_damping = m.number("joint_damping");
    p.default_effort_limit = s.wbc.default_effort_limit;
    p.default_velocity_limit = s.wbc.default_velocity_limit;
    p.gravity = s.gait.gravity;
    s.state_feedback = m.boolean("state_feedback", false);
    s.anchor_to_feet = m.boolean("anchor_to_feet", true);
    s.early_touchdown = m.boolean("early_touchdown", true);
    m.finish();
    detail::validateSimulator(m, p);
  }
  detail::readFallKeys(root.map("fall"), s.fall);
  root.finish();
  try {
    s.validate(*c.robot.model);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, 0, "", e.what());
  }
  return c;
}

std::string walkConfigYaml(const WalkConfig& c) {
  const auto& s = c.settings;
  std::ostringstream o;
  o.precision(10);
  o << "schema_version: 1\n"
    << "gait: " << c.gait.source_file << "\n"
    << "controller:\n"
    << "  dt: " << s.wbc.dt << "\n"
    << "  contact_gain: " << s.wbc.contact_gain << "\n"
    << "  regularization: " << s.wbc.regularization << "\n"
    << "  hierarchy_tolerance: " << s.wbc.hierarchy_tolerance << "\n"
    << "  joint_limit_margin: " << s.wbc.joint_limit_margin << "\n"
    << "  default_velocity_limit: " << s.wbc.default_velocity_limit << "\n"
    << "  default_effort_limit: " << s.wbc.default_effort_limit << "\n"
    << "  torque_activation: " << s.wbc.torque_activation << "\n"
    << "  max_torque_rows: " << s.wbc.max_torque_rows << "\n"
    << "  solver: " << s.wbc.solver << "\n"
    << "  tasks:\n";
  for (const auto& t : s.wbc.tasks) {
    o << "    " << t.name << ": {type: " << wbc::toString(t.type);
    if (!t.frame.empty()) o << ", frame: " << t.frame;
    o << ", gain: " << t.gain << ", weight: " << t.weight << ", priority: " << t.priority
      << ", enabled: " << (t.enabled ? "true" : "false") << "}\n";
  }
  o << "simulation:\n"
    << "  time_step: " << s.sim.time_step << "\n"
    << "  friction: " << s.sim.friction << "\n"
    << "  contact_force_threshold: " << s.sim.contact_force_threshold << "\n"
    << "  servo: " << s.sim.servo << "\n"
    << "  implicit_pd_joints: [" << joined(s.sim.implicit_pd_joints) << "]\n"
    << "  servo_position_gain: " << s.sim.servo_position_gain << "\n"
    << "  servo_velocity_lag: " << s.sim.servo_velocity_lag << "\n"
    << "  servo_constraint_mixing: " << s.sim.servo_constraint_mixing << "\n"
    << "  servo_engage_height: " << s.sim.servo_engage_height << "\n"
    << "  servo_full_effort_error: " << s.sim.servo_full_effort_error << "\n"
    << "  servo_time_constant: " << s.sim.servo_time_constant << "\n"
    << "  servo_saturation: " << (s.sim.servo_saturation ? "true" : "false") << "\n"
    << "  joint_damping: " << s.sim.joint_damping << "\n"
    << "  state_feedback: " << (s.state_feedback ? "true" : "false") << "\n"
    << "  anchor_to_feet: " << (s.anchor_to_feet ? "true" : "false") << "\n"
    << "  early_touchdown: " << (s.early_touchdown ? "true" : "false") << "\n"
    << "fall:\n"
    << "  min_base_height: " << s.fall.min_base_height << "\n"
    << "  max_base_tilt: " << s.fall.max_base_tilt << "\n"
    << "# the gait configuration used:\n"
    << "# " << c.gait.source_file << "\n";
  std::istringstream g(gaitConfigYaml(c.gait));
  for (std::string line; std::getline(g, line);) o << "#   " << line << "\n";
  return o.str();
}

}  // namespace locoman::io
