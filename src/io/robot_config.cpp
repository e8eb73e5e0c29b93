#include "locoman/io/robot_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "io/yaml_reader.hpp"
#include "io/text_readers.hpp"
#include "locoman/core/error.hpp"

namespace locoman::io {

namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& yaml_path, const std::string& relative) {
  const fs::path p(relative);
  if (p.is_absolute()) return p.lexically_normal().string();
  return (fs::path(yaml_path).parent_path() / p).lexically_normal().string();
}

// Where each name came from, so that checks against the URDF can point at the YAML line.
struct NameSite {
  std::string key_path;
  int line;
};

struct ParsedRobot {
  model::RobotDescription description;
  std::map<std::string, NameSite> joint_sites;   // joint name -> site in `joints`
  std::vector<std::pair<std::string, NameSite>> frame_sites;  // frame name -> site
  std::map<std::string, NameSite> other_joint_sites;  // groups, overrides, references
  NameSite floating_base_site;
  int joints_line = 0;
};

ParsedRobot parse(const YAML::Node& node, const std::string& yaml_path) {
  MapReader root(node, yaml_path, "");
  requireSchemaVersion(root, kRobotSchemaVersion);
  ParsedRobot out;
  auto& d = out.description;
  d.source_file = yaml_path;
  d.name = root.string("name");
  d.model.urdf_path = resolve(yaml_path, root.string("urdf"));
  const std::string floating_base = root.string("floating_base");
  out.floating_base_site = {"floating_base", root.lineOf("floating_base")};
  out.frame_sites.emplace_back(floating_base, out.floating_base_site);

  d.model.joints = root.stringList("joints");
  out.joints_line = root.lineOf("joints");
  {
    const YAML::Node list = node["joints"];
    for (size_t i = 0; i < d.model.joints.size(); ++i) {
      out.joint_sites[d.model.joints[i]] = {"joints[" + std::to_string(i) + "]", list[i].Mark().line + 1};
    }
  }
  if (auto groups = root.optionalMap("joint_groups")) {
    for (const auto& g : groups->keys()) {
      d.joint_groups[g] = groups->stringList(g);
      const YAML::Node list = node["joint_groups"][g];
      for (size_t i = 0; i < d.joint_groups[g].size(); ++i) {
        out.other_joint_sites.emplace(d.joint_groups[g][i],
                                      NameSite{"joint_groups." + g + "[" + std::to_string(i) + "]",
                                               list[i].Mark().line + 1});
      }
    }
    groups->finish(groups->keys());
  }

  {
    MapReader frames = root.map("frames");
    auto frame = [&](const char* key, std::string& target) {
      target = frames.string(key);
      out.frame_sites.emplace_back(target, NameSite{frames.keyPath(key), frames.lineOf(key)});
    };
    frame("left_sole", d.frames.left_sole);
    frame("right_sole", d.frames.right_sole);
    frame("left_hand", d.frames.left_hand);
    frame("right_hand", d.frames.right_hand);
    frame("head", d.frames.head);
    frame("waist", d.frames.waist);
    frame("torso", d.frames.torso);
    frames.finish();
  }
  {
    MapReader sole = root.map("sole");
    d.sole.length = sole.positive("length");
    d.sole.width = sole.positive("width");
    const auto c = sole.numberList("centre", 2);
    d.sole.centre = Eigen::Vector2d(c[0], c[1]);
    d.sole.face_below_frame = sole.number("face_below_frame");
    sole.finish();
  }
  if (auto limits = root.optionalMap("limits")) {
    d.model.placeholder_limit = limits->number("placeholder", d.model.placeholder_limit);
    if (auto overrides = limits->optionalMap("overrides")) {
      for (const auto& jn : overrides->keys()) {
        MapReader o = overrides->map(jn);
        model::JointLimitOverride ov;
        if (o.has("lower")) ov.lower = o.number("lower");
        if (o.has("upper")) ov.upper = o.number("upper");
        if (o.has("velocity")) ov.velocity = o.positive("velocity");
        if (o.has("effort")) ov.effort = o.positive("effort");
        o.finish();
        d.model.limit_overrides[jn] = ov;
        out.other_joint_sites.emplace(jn, NameSite{overrides->keyPath(jn), overrides->lineOf(jn)});
      }
    }
    limits->finish();
  }
  {
    MapReader home = root.map("home_posture");
    d.home_posture_file = resolve(yaml_path, home.string("file"));
    MapReader prob = home.map("problem");
    auto& hp = d.home_problem;
    hp.left_sole = d.frames.left_sole;
    hp.right_sole = d.frames.right_sole;
    hp.com_height = prob.positive("com_height");
    hp.com_forward_offset = prob.number("com_forward_offset");
    hp.sole_distance = prob.positive("sole_distance");
    hp.base_yaw = prob.number("base_yaw");
    hp.joint_weight = prob.positive("joint_weight");
    hp.base_orientation_weight = prob.positive("base_orientation_weight");
    hp.limit_margin = prob.number("limit_margin");
    if (auto ref = prob.optionalMap("reference")) {
      for (const auto& jn : ref->keys()) {
        hp.reference[jn] = ref->number(jn);
        out.other_joint_sites.emplace(jn, NameSite{ref->keyPath(jn), ref->lineOf(jn)});
      }
      ref->finish();
    }
    prob.finish();
    home.finish();
  }
  root.finish();
  return out;
}

}  // namespace

model::RobotDescription parseRobotDescription(const std::string& yaml_path) {
  return parse(loadYamlFile(yaml_path), yaml_path).description;
}

model::RobotDescription parseRobotDescriptionYaml(std::string_view yaml, const std::string& yaml_path) {
  return parse(loadYamlText(yaml, yaml_path), yaml_path).description;
}

Robot loadRobot(const std::string& yaml_path) {
  ParsedRobot parsed = parse(loadYamlFile(yaml_path), yaml_path);
  auto& d = parsed.description;
  std::shared_ptr<model::RobotModel> m;
  try {
    m = std::make_shared<model::RobotModel>(d.model);
  } catch (const UnknownNameError& e) {
    NameSite site{"joints", parsed.joints_line};
    if (auto it = parsed.joint_sites.find(e.name()); it != parsed.joint_sites.end()) {
      site = it->second;
    } else if (auto it2 = parsed.other_joint_sites.find(e.name()); it2 != parsed.other_joint_sites.end()) {
      site = it2->second;
    }
    throw ConfigError(yaml_path, site.line, site.key_path, e.what());
  } catch (const ModelError& e) {
    throw ConfigError(yaml_path, 0, "urdf", e.what());
  }
  for (const auto& [name, site] : parsed.frame_sites) {
    if (!m->hasFrame(name)) {
      try {
        (void)m->frameId(name);
      } catch (const UnknownNameError& e) {
        throw ConfigError(yaml_path, site.line, site.key_path, e.what());
      }
    }
  }
  {
    // The floating base must be the URDF's root link.
    const std::string& fb = parsed.frame_sites.front().first;
    if (fb != m->baseLink()) {
      throw ConfigError(yaml_path, parsed.floating_base_site.line, "floating_base",
                        "expected the URDF's root link '" + m->baseLink() + "', got '" + fb + "'");
    }
  }
  for (const auto& [name, site] : parsed.other_joint_sites) {
    try {
      (void)m->jointIndex(name);
    } catch (const UnknownNameError& e) {
      throw ConfigError(yaml_path, site.line, site.key_path, e.what());
    }
  }
  if (fs::exists(d.home_posture_file)) d.home = readHomePosture(d.home_posture_file, *m);
  return Robot{std::move(d), std::move(m)};
}

model::HomePosture readHomePosture(const std::string& path, const model::RobotModel& m) {
  const YAML::Node node = loadYamlFile(path);
  MapReader root(node, path, "");
  requireSchemaVersion(root, kRobotSchemaVersion);
  model::HomePosture hp;
  hp.q = m.zeroConfiguration();
  {
    MapReader base = root.map("world_T_base");
    const auto p = base.numberList("position", 3);
    const auto q = base.numberList("quaternion_xyzw", 4);
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (std::abs(n - 1.0) > 1e-6) {
      throw base.error("quaternion_xyzw", "expected a unit quaternion, got norm " + std::to_string(n));
    }
    for (int k = 0; k < 3; ++k) hp.q[k] = p[k];
    for (int k = 0; k < 4; ++k) hp.q[3 + k] = q[k] / n;
    base.finish();
  }
  {
    MapReader joints = root.map("joints");
    for (int j = 0; j < m.nj(); ++j) hp.q[7 + j] = joints.number(m.jointNames()[j]);
    joints.finish();
  }
  if (auto prov = root.optionalMap("provenance")) {
    for (const auto& k : prov->keys()) hp.provenance[k] = prov->string(k);
    prov->finish(prov->keys());
  }
  root.finish();
  return hp;
}

void writeHomePosture(const std::string& path, const model::RobotModel& m, const model::HomePosture& posture) {
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  out << YAML::Key << "schema_version" << YAML::Value << kRobotSchemaVersion;
  out << YAML::Key << "world_T_base" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "position" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int k = 0; k < 3; ++k) out << posture.q[k];
  out << YAML::EndSeq;
  out << YAML::Key << "quaternion_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (int k = 0; k < 4; ++k) out << posture.q[3 + k];
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginMap;
  for (int j = 0; j < m.nj(); ++j) out << YAML::Key << m.jointNames()[j] << YAML::Value << posture.q[7 + j];
  out << YAML::EndMap;
  out << YAML::Key << "provenance" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : posture.provenance) out << YAML::Key << k << YAML::Value << v;
  out << YAML::EndMap << YAML::EndMap;
  std::ofstream f(path);
  if (!f) throw Error("cannot write home posture file '" + path + "'");
  f << "# Home posture of " << m.name() << ", written by `locoman model home`. Units: m, rad.\n";
  f << "# Do not edit by hand: regenerate it with the command in provenance.command.\n";
  f << out.c_str() << "\n";
}

}  // namespace locoman::io
