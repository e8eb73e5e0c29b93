#include "locoman/experiment/retarget_sim_config.hpp"

#include <filesystem>
#include <stdexcept>

#include "io/controller_config.hpp"
#include "experiment/sim_settings_reader.hpp"
#include "io/yaml_reader.hpp"
#include "locoman/core/error.hpp"
#include "locoman/io/retarget_config.hpp"

namespace locoman::io {

namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& base_file, const std::string& rel) {
  const fs::path p(rel);
  return (p.is_absolute() ? p : fs::path(base_file).parent_path() / p).lexically_normal().string();
}

Eigen::Vector2d vector2(MapReader& m, const std::string& key) {
  const std::vector<double> v = m.numberList(key, 2);
  return {v[0], v[1]};
}

}  // namespace

RetargetSimConfig loadRetargetSimConfig(const std::string& path) {
  const YAML::Node node = loadYamlFile(path);
  MapReader root(node, path, "");
  if (root.has("schema_version") && root.integer("schema_version") == 1) {
    throw root.error("schema_version",
                     "schema version 1 is no longer read: version 2 replaces its `wbc:` task list by the `controller:` "
                     "mapping of walk.yaml (tasks as a map name: {type, frame, gain, weight, priority, enabled}, "
                     "every controller key required); see problems/icub/retarget.yaml");
  }
  requireSchemaVersion(root, kRetargetSimSchemaVersion);
  RetargetSimConfig c;
  c.source_file = path;
  c.robot_file = resolve(path, root.string("robot"));
  c.retargeting_file = resolve(path, root.string("retargeting"));
  // The robot first: the controller's frames and joints are checked against it where they are read.
  c.robot = loadRobot(c.robot_file);
  auto& s = c.settings;
  detail::KeyLocation pd_joints_at;
  {
    MapReader m = root.map("timing");
    s.settle_time = m.number("settle_time");
    if (s.settle_time < 0.0) throw m.error("settle_time", "expected a number >= 0");
    s.hold_after = m.number("hold_after");
    if (s.hold_after < 0.0) throw m.error("hold_after", "expected a number >= 0");
    m.finish();
  }
  double foot_margin = 0.0;
  {
    MapReader m = root.map("stabilizer");
    auto& st = s.stabilizer;
    st.com_height = m.positive("com_height");
    st.gravity = m.positive("gravity");
    const std::string variable = m.string("variable");
    if (!stabilizer::parseVariable(variable, st.variable)) {
      throw m.error("variable", "expected zmp or zmp_velocity, got '" + variable + "'");
    }
    const std::string constraint = m.string("constraint");
    if (!stabilizer::parseSupportConstraint(constraint, st.constraint)) {
      throw m.error("constraint", "expected polygon or bounding_box, got '" + constraint + "'");
    }
    st.regularisation = vector2(m, "regularisation");
    st.velocity_regularisation = vector2(m, "velocity_regularisation");
    st.position_gain = m.number("position_gain");
    if (st.position_gain < 0.0) throw m.error("position_gain", "expected a number >= 0");
    st.solver = m.string("solver");
    st.max_iterations = m.integer("max_iterations");
    if (st.max_iterations < 1) throw m.error("max_iterations", "expected an integer >= 1");
    const std::string state = m.string("state");
    if (!sim::parseStabilizerState(state, s.stabilizer_state)) {
      throw m.error("state", "expected measured or command, got '" + state + "'");
    }
    s.measured_velocity_filter = m.number("measured_velocity_filter");
    if (s.measured_velocity_filter < 0.0) throw m.error("measured_velocity_filter", "expected a number >= 0");
    foot_margin = m.number("foot_margin");
    if (foot_margin < 0.0) throw m.error("foot_margin", "expected a number >= 0");
    s.acceleration_filter = m.number("acceleration_filter");
    if (s.acceleration_filter < 0.0) throw m.error("acceleration_filter", "expected a number >= 0");
    m.finish();
  }
  {
    MapReader m = root.map("support");
    auto& sp = s.support;
    const std::string source = m.string("source");
    if (!sim::parseSupportSource(source, sp.source)) {
      throw m.error("source", "expected auto, contacts or heights, got '" + source + "'");
    }
    sp.lift_height = m.positive("lift_height");
    sp.land_height = m.positive("land_height");
    if (sp.land_height >= sp.lift_height) {
      throw m.error("land_height", "expected a height below lift_height (" + std::to_string(sp.lift_height) + " m)");
    }
    sp.com_margin = m.number("com_margin");
    if (sp.com_margin < 0.0) throw m.error("com_margin", "expected a number >= 0");
    sp.max_lift = m.positive("max_lift");
    sp.lift_velocity = m.positive("lift_velocity");
    sp.unload_offset = m.number("unload_offset");
    sp.reload_offset = m.number("reload_offset");
    if (!(sp.unload_offset < sp.reload_offset) || !(sp.reload_offset < 0.5)) {
      throw m.error("reload_offset", "expected unload_offset < reload_offset < 0.5");
    }
    sp.min_lift = m.number("min_lift");
    if (sp.min_lift < 0.0 || sp.min_lift > sp.max_lift) throw m.error("min_lift", "expected a number in [0, max_lift]");
    m.finish();
  }
  {
    MapReader m = root.map("com");
    s.com_height_from_waist = m.number("height_from_waist");
    s.com_height_offset = m.number("height_offset");
    s.com_offset_limit = m.number("offset_limit");
    if (s.com_offset_limit < 0.0 || s.com_offset_limit >= 0.5) {
      throw m.error("offset_limit", "expected a number in [0, 0.5)");
    }
    m.finish();
  }
  s.wbc = detail::readControllerSettings(root.map("controller"), *c.robot.model);
  {
    MapReader m = root.map("sim");
    auto& sm = s.sim;
    pd_joints_at = detail::readSimulatorKeys(m, sm);
    m.finish();
    detail::validateSimulator(m, sm);
  }
  detail::readFallKeys(root.map("fall"), s.fall);
  root.finish();
  s.stabilizer.dt = s.wbc.dt;
  s.sim.gravity = s.stabilizer.gravity;
  s.wbc.gravity = s.stabilizer.gravity;

  // The robot's retargeting map.
  detail::checkSimulatorJoints(pd_joints_at, s.sim, *c.robot.model);
  const auto& desc = c.robot.description;
  if (!desc.home) {
    throw ConfigError(c.robot_file, 0, "home_posture", "no home posture stored; run `locoman model home`");
  }
  s.retarget = loadRetargetConfig(c.retargeting_file, *c.robot.model).settings;
  s.home = desc.home->q;
  s.sole = desc.sole;
  s.frames = desc.frames;
  s.wbc.left_foot_frame = desc.frames.left_sole;
  s.wbc.right_foot_frame = desc.frames.right_sole;
  s.sim.left_sole_frame = desc.frames.left_sole;
  s.sim.right_sole_frame = desc.frames.right_sole;
  s.foot.length = desc.sole.length;
  s.foot.width = desc.sole.width;
  s.foot.centre = desc.sole.centre;
  s.foot.margin = foot_margin;
  try {
    s.validate(*c.robot.model);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, 0, "", e.what());
  }
  return c;
}

}  // namespace locoman::io
