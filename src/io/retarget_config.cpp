#include "locoman/io/retarget_config.hpp"

#include <algorithm>
#include <stdexcept>

#include "io/yaml_reader.hpp"
#include "locoman/core/strings.hpp"

namespace locoman::io {

RetargetConfig loadRetargetConfig(const std::string& path, const model::RobotModel& model) {
  const YAML::Node node = loadYamlFile(path);
  MapReader root(node, path, "");
  requireSchemaVersion(root, kRetargetSchemaVersion);
  RetargetConfig c;
  c.source_file = path;
  auto& s = c.settings;
  const std::vector<std::string>& robot_joints = model.jointNames();
  auto known = [&](const std::string& name) {
    return std::find(robot_joints.begin(), robot_joints.end(), name) != robot_joints.end();
  };

  const std::string mode = root.string("mode");
  if (!retarget::parseJointMode(mode, s.mode)) {
    throw root.error("mode", "expected delta, absolute or hybrid, got '" + mode + "'");
  }
  if (root.has("hybrid_absolute_joints")) {
    s.absolute_joints = root.stringList("hybrid_absolute_joints");
  }
  {
    MapReader m = root.map("joint_map");
    for (const std::string& joint : m.keys()) {
      if (!known(joint)) {
        throw ConfigError(path, m.lineOf(joint), m.keyPath(joint),
                          "unknown robot joint '" + joint + "'; did you mean '" + closestName(joint, robot_joints) +
                              "'?");
      }
      const bool duplicate = std::any_of(s.joint_map.entries.begin(), s.joint_map.entries.end(),
                                         [&](const auto& other) { return other.robot_joint == joint; });
      if (duplicate) throw m.error(joint, "robot joint '" + joint + "' is mapped twice");
      retarget::JointMapEntry e;
      e.robot_joint = joint;
      const std::string expression = m.string(joint);
      std::string message;
      if (!retarget::parseJointExpression(expression, e.terms, message)) throw m.error(joint, message);
      s.joint_map.entries.push_back(std::move(e));
    }
    m.finish(m.keys());
  }
  for (size_t i = 0; i < s.absolute_joints.size(); ++i) {
    const std::string& name = s.absolute_joints[i];
    const bool mapped = std::any_of(s.joint_map.entries.begin(), s.joint_map.entries.end(),
                                    [&](const auto& e) { return e.robot_joint == name; });
    if (!mapped) {
      const std::string hint = known(name) ? "it is not in joint_map" : "unknown robot joint; did you mean '" +
                                                                            closestName(name, robot_joints) + "'?";
      throw root.elementError("hybrid_absolute_joints", i, "'" + name + "': " + hint);
    }
  }
  {
    MapReader r = root.map("limb_ratios");
    s.ratios.head = r.positive("head");
    s.ratios.hands = r.positive("hands");
    s.ratios.feet = r.positive("feet");
    s.ratios.base_z = r.positive("base_z");
    r.finish();
  }
  {
    MapReader f = root.map("safety");
    auto& sf = s.safety;
    sf.limit_margin = f.number("limit_margin");
    if (sf.limit_margin < 0.0) throw f.error("limit_margin", "expected a number >= 0");
    sf.spike_threshold = f.positive("spike_threshold");
    sf.spike_max_hold = f.integer("spike_max_hold");
    if (sf.spike_max_hold < 0) throw f.error("spike_max_hold", "expected an integer >= 0");
    sf.recovery_rate = f.positive("recovery_rate");
    sf.timeout = f.positive("timeout");
    sf.return_duration = f.positive("return_duration");
    sf.approach_duration = f.positive("approach_duration");
    f.finish();
  }
  {
    MapReader m = root.map("com");
    s.com_velocity_filter = m.number("velocity_filter");
    if (s.com_velocity_filter < 0.0) throw m.error("velocity_filter", "expected a number >= 0");
    m.finish();
  }
  root.finish();
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, 0, "", e.what());
  }
  return c;
}

}  // namespace locoman::io
