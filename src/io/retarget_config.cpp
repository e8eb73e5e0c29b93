#include "locoman/io/retarget_config.hpp"

#include <algorithm>
#include <filesystem>
#include <stdexcept>
#include <utility>

#include "io/yaml_reader.hpp"
#include "locoman/core/strings.hpp"
#include "locoman/io/operator_file.hpp"

namespace locoman::io {
namespace {

// Typed ratios: {head, hands, feet, base_z} (the authors' four, left = right) or the six chains.
void readTypedRatios(MapReader& r, retarget::LimbRatios& ratios) {
  const bool six = r.has("left_arm") || r.has("right_arm") || r.has("left_leg") || r.has("right_leg") ||
                   r.has("pelvis_height");
  if (six) {
    ratios.head = r.positive("head");
    ratios.left_arm = r.positive("left_arm");
    ratios.right_arm = r.positive("right_arm");
    ratios.left_leg = r.positive("left_leg");
    ratios.right_leg = r.positive("right_leg");
    ratios.pelvis_height = r.positive("pelvis_height");
  } else {
    ratios.head = r.positive("head");
    ratios.left_arm = ratios.right_arm = r.positive("hands");
    ratios.left_leg = ratios.right_leg = r.positive("feet");
    ratios.pelvis_height = r.positive("base_z");
  }
}

// limb_ratios: typed (readTypedRatios), or {operator: FILE, unidentified: error | static | typed, typed: {...}}.
void readLimbRatios(MapReader& r, const std::string& path, RetargetConfig& c) {
  auto& ratios = c.settings.ratios;
  if (!r.has("operator")) {
    readTypedRatios(r, ratios);
    c.ratios_source = "typed";
    return;
  }
  for (const char* typed : {"head", "hands", "feet", "base_z", "left_arm", "right_arm", "left_leg", "right_leg",
                            "pelvis_height"}) {
    if (r.has(typed)) {
      throw r.error(typed, "typed ratios and an operator file exclude each other (limb_ratios.operator is given; "
                           "fallback ratios for unidentified chains go under limb_ratios.typed)");
    }
  }
  const std::string file = r.string("operator");
  const std::string policy = r.string("unidentified", "error");
  if (policy != "error" && policy != "static" && policy != "typed") {
    throw r.error("unidentified", "expected error, static or typed, got '" + policy + "'");
  }
  retarget::LimbRatios fallback = ratios;
  if (policy == "typed") {
    MapReader t = r.map("typed");
    readTypedRatios(t, fallback);
    t.finish();
  } else if (r.has("typed")) {
    throw r.error("typed", "limb_ratios.typed is read only with unidentified: typed (it is '" + policy + "')");
  }
  std::filesystem::path p(file);
  if (p.is_relative()) p = std::filesystem::path(path).parent_path() / p;
  const std::string op_path = p.lexically_normal().string();
  std::error_code ec;
  if (!std::filesystem::exists(op_path, ec)) {
    throw r.error("operator", "operator file '" + op_path + "' does not exist (write it with `locoman calibrate`)");
  }
  const calibration::OperatorFile f = readOperatorFile(op_path);
  if (f.chain_origin != retarget::toString(c.settings.chain_origin)) {
    throw r.error("operator", "operator file '" + op_path + "' was calibrated with chain_origin " + f.chain_origin +
                                  ", this retargeting uses " + retarget::toString(c.settings.chain_origin) +
                                  " (the ratios scale different vectors): recalibrate, or set chain_origin: " +
                                  f.chain_origin);
  }
  for (const calibration::Chain ch : calibration::kChains) {
    const calibration::OperatorRatio& o = f[ch];
    const auto k = static_cast<size_t>(calibration::index(ch));
    if (o.identified) {
      calibration::setRatio(ratios, ch, o.value);
    } else if (policy == "static") {
      calibration::setRatio(ratios, ch, o.static_ratio);
    } else if (policy == "typed") {
      calibration::setRatio(ratios, ch, calibration::ratioOf(fallback, ch));
    } else {
      throw ConfigError(op_path, f.ratio_line[k], "ratios." + std::string(calibration::name(ch)),
                        "the calibration did not identify this ratio (" + o.reason + "); recalibrate, or set "
                        "limb_ratios.unidentified: static (the static length ratio " + std::to_string(o.static_ratio) +
                        ") or typed in " + path);
    }
  }
  c.ratios_source = op_path;
  c.operator_file = f;
}

}  // namespace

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
  if (root.has("chain_origin")) {
    const std::string origin = root.string("chain_origin");
    if (!retarget::parseChainOrigin(origin, s.chain_origin)) {
      throw root.error("chain_origin", "expected limb_root (hands from the shoulders, feet from the hips) or waist, "
                                       "got '" + origin + "'");
    }
  }
  if (s.chain_origin == retarget::ChainOrigin::kLimbRoot) {
    MapReader r = root.map("limb_roots");
    for (const auto& [key, frame] : {std::pair<const char*, std::string*>{"left_arm", &s.limb_roots.left_arm},
                                     {"right_arm", &s.limb_roots.right_arm},
                                     {"left_leg", &s.limb_roots.left_leg},
                                     {"right_leg", &s.limb_roots.right_leg}}) {
      *frame = r.string(key);
      if (!model.hasFrame(*frame)) {
        throw r.error(key, "unknown robot frame '" + *frame + "' (the robot frame at the root of this limb)");
      }
    }
    r.finish();
  } else if (root.has("limb_roots")) {
    throw root.error("limb_roots", "limb_roots is read only with chain_origin: limb_root (it is waist)");
  }
  {
    MapReader r = root.map("limb_ratios");
    readLimbRatios(r, path, c);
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
