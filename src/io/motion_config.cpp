#include "locoman/io/motion_config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "io/yaml_reader.hpp"
#include "io/text_readers.hpp"
#include "locoman/core/error.hpp"
#include "locoman/core/strings.hpp"

namespace locoman::io {

namespace fs = std::filesystem;

namespace {

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& w : v) s += (s.empty() ? "" : ", ") + w;
  return s;
}

Eigen::Vector3d vec3(MapReader& m, const std::string& key) {
  const std::vector<double> v = m.numberList(key, 3);
  return {v[0], v[1], v[2]};
}

double fraction(MapReader& m, const std::string& key) {
  const double v = m.number(key);
  if (!(v > 0.0 && v <= 1.0)) throw m.error(key, "expected a fraction in (0, 1], got " + std::to_string(v));
  return v;
}

double nonNegative(MapReader& m, const std::string& key) {
  const double v = m.number(key);
  if (!(v >= 0.0)) throw m.error(key, "expected a number >= 0, got " + std::to_string(v));
  return v;
}

}  // namespace

namespace {
MotionConfig fromYaml(const YAML::Node& node, const std::string& path);
}  // namespace

MotionConfig loadMotionConfig(const std::string& path) {
  return fromYaml(loadYamlFile(path), path);
}

MotionConfig parseMotionConfig(std::string_view yaml, const std::string& path) {
  return fromYaml(loadYamlText(yaml, path), path);
}

namespace {

MotionConfig fromYaml(const YAML::Node& node, const std::string& path) {
  MapReader root(node, path, "");
  requireSchemaVersion(root, kMotionSchemaVersion);
  MotionConfig c;
  offline::MotionSpec& s = c.spec;
  s.source_file = path;
  s.name = root.string("name");
  if (s.name.empty() || s.name.find_first_of(" \t/") != std::string::npos) {
    throw root.error("name", "expected a name without spaces or slashes, got '" + s.name + "'");
  }
  {
    const fs::path rel = root.string("robot");
    s.robot_file = (rel.is_absolute() ? rel : fs::path(path).parent_path() / rel).lexically_normal().string();
    try {
      c.robot = loadRobot(s.robot_file);
    } catch (const ConfigError&) {
      throw;
    } catch (const Error& e) {
      throw root.error("robot", e.what());
    }
    if (!c.robot.description.home) {
      throw root.error("robot", "the robot has no solved home posture (run `locoman model home --robot " +
                                    s.robot_file + "`)");
    }
  }
  const model::RobotModel& model = *c.robot.model;
  const std::string kind = root.string("motion");
  if (kind == "foot_spread") {
    s.kind = offline::MotionKind::kFootSpread;
  } else if (kind == "return_home") {
    s.kind = offline::MotionKind::kReturnHome;
  } else if (kind == "stand_up") {
    s.kind = offline::MotionKind::kStandUp;
  } else if (kind == "sit_to_stand") {
    s.kind = offline::MotionKind::kSitToStand;
  } else {
    throw root.error("motion", "unknown motion '" + kind + "' (expected foot_spread, return_home, stand_up or sit_to_stand)");
  }
  const bool stepping = s.kind == offline::MotionKind::kFootSpread || s.kind == offline::MotionKind::kReturnHome;
  if (stepping) {
    const std::string side = root.string("side");
    if (side != "left" && side != "right") throw root.error("side", "expected left or right, got '" + side + "'");
    s.left = side == "left";
    s.spread_distance = root.number("spread_distance", 0.06);
    if (!(s.spread_distance > 0.0)) {
      throw root.error("spread_distance", "expected a positive distance (m, outward), got " + std::to_string(s.spread_distance));
    }
    MapReader sw = root.map("swing");
    s.swing_height = sw.positive("height");
    s.swing_clearance_tolerance = nonNegative(sw, "clearance_tolerance");
    sw.finish();
    s.com_tolerance = root.number("com_tolerance", s.com_tolerance);
    if (!(s.com_tolerance > 0.0)) throw root.error("com_tolerance", "expected a positive tolerance (m)");
    const std::string end_com = root.string("end_com", "home_offset");
    if (end_com != "home_offset" && end_com != "sole_centres") {
      throw root.error("end_com", "expected home_offset or sole_centres, got '" + end_com + "'");
    }
    s.end_com_home_offset = end_com == "home_offset";
  }
  if (s.kind == offline::MotionKind::kStandUp) {
    s.crouch_depth = root.number("crouch_depth");
    if (!(s.crouch_depth >= 0.15)) {
      throw root.error("crouch_depth", "a deep crouch puts the CoM at least 0.15 m below the home height, got " +
                                           std::to_string(s.crouch_depth) + " m");
    }
  }
  if (s.kind == offline::MotionKind::kSitToStand) {
    MapReader seat = root.map("seat");
    offline::SeatSpec ss;
    {
      MapReader box = seat.map("box");
      ss.box.centre = vec3(box, "centre");
      ss.box.size = vec3(box, "size");
      for (int i = 0; i < 3; ++i) {
        if (!(ss.box.size[i] > 0.0)) throw box.error("size", "the box sizes must be positive");
      }
      if (ss.box.centre.z() - 0.5 * ss.box.size.z() < -1e-9) {
        throw box.error("centre", "the box must stand on the ground (its bottom at z >= 0)");
      }
      box.finish();
    }
    const YAML::Node list = seat.raw("contacts");
    if (!list.IsSequence() || list.size() == 0) throw seat.error("contacts", "expected a list of {frame, point}");
    for (size_t i = 0; i < list.size(); ++i) {
      MapReader e(list[i], path, seat.keyPath("contacts") + "[" + std::to_string(i) + "]");
      offline::SeatPoint p;
      p.frame = e.string("frame");
      if (!model.hasFrame(p.frame)) {
        std::vector<std::string> names;
        for (int f = 0; f < model.numFrames(); ++f) names.push_back(model.frameName(f));
        throw e.error("frame", "unknown frame '" + p.frame + "' (did you mean '" + closestName(p.frame, names) + "'?)");
      }
      p.point = vec3(e, "point");
      e.finish();
      ss.points.push_back(p);
    }
    if (auto posture = seat.optionalMap("posture")) {
      const auto& names = model.jointNames();
      for (const auto& j : posture->keys()) {
        if (std::find(names.begin(), names.end(), j) == names.end()) {
          throw posture->error(j, "unknown joint '" + j + "' (did you mean '" + closestName(j, names) + "'?)");
        }
        ss.posture[j] = posture->number(j);
      }
      posture->finish();
    }
    seat.finish();
    s.seat = ss;
  }
  s.knot_interval = root.positive("knot_interval");
  {
    MapReader ph = root.map("phases");
    const std::vector<std::string> names = offline::phaseNames(s.kind);
    for (const auto& n : names) {
      const double d = ph.positive(n);
      const double r = d / s.knot_interval;
      if (std::abs(r - std::round(r)) > 1e-9 * std::max(1.0, r)) {
        throw ph.error(n, "the duration " + std::to_string(d) + " s is not a whole number of knot intervals (" +
                              std::to_string(s.knot_interval) + " s)");
      }
      s.phases.emplace_back(n, d);
    }
    for (const auto& k : ph.keys()) {
      if (std::find(names.begin(), names.end(), k) == names.end()) {
        throw ph.error(k, "unknown phase '" + k + "' for motion " + kind + " (expected " + joined(names) + ")");
      }
    }
    ph.finish();
  }
  {
    MapReader ct = root.map("contact");
    s.friction = ct.positive("friction");
    s.contact_margin = nonNegative(ct, "margin");
    s.min_normal_force = nonNegative(ct, "min_normal_force");
    s.force_rate_limit = ct.positive("force_rate_limit");
    const double half = 0.5 * std::min(c.robot.description.sole.length, c.robot.description.sole.width);
    if (!(s.contact_margin < half)) {
      throw ct.error("margin", "a margin of " + std::to_string(s.contact_margin) + " m leaves no sole area (half width " +
                                   std::to_string(half) + " m)");
    }
    ct.finish();
  }
  {
    MapReader lim = root.map("limits");
    s.position_margin = nonNegative(lim, "position_margin");
    s.velocity_fraction = fraction(lim, "velocity_fraction");
    s.torque_fraction = fraction(lim, "torque_fraction");
    lim.finish();
  }
  s.frozen_joints = root.stringList("frozen_joints");
  for (size_t i = 0; i < s.frozen_joints.size(); ++i) {
    const auto& j = s.frozen_joints[i];
    const auto& names = model.jointNames();
    if (std::find(names.begin(), names.end(), j) == names.end()) {
      throw root.elementError("frozen_joints", i, "unknown joint '" + j + "' (did you mean '" + closestName(j, names) + "'?)");
    }
  }
  {
    MapReader w = root.map("weights");
    auto& ww = s.weights;
    ww.acceleration = nonNegative(w, "acceleration");
    ww.posture = nonNegative(w, "posture");
    ww.posture_legs = nonNegative(w, "posture_legs");
    ww.force_rate = nonNegative(w, "force_rate");
    ww.force = nonNegative(w, "force");
    ww.torso_tilt = nonNegative(w, "torso_tilt");
    ww.swing = w.number("swing", ww.swing);
    ww.com_height = w.number("com_height", ww.com_height);
    if (!(ww.swing >= 0.0) || !(ww.com_height >= 0.0)) throw w.error("swing", "weights must be >= 0");
    w.finish();
  }
  {
    MapReader sv = root.map("solver");
    auto& o = s.solver;
    try {
      o.hessian = qp::hessianModeFromString(sv.string("hessian"));
    } catch (const std::invalid_argument& e) {
      throw sv.error("hessian", e.what());
    }
    o.tol = sv.positive("tol");
    o.constr_viol_tol = sv.positive("constr_viol_tol");
    o.acceptable_tol = sv.number("acceptable_tol", o.acceptable_tol);
    o.acceptable_iter = sv.has("acceptable_iter") ? sv.integer("acceptable_iter") : o.acceptable_iter;
    o.max_iter = sv.integer("max_iter");
    o.max_wall_time = sv.positive("max_wall_time");
    o.limited_memory_max_history =
        sv.has("limited_memory_max_history") ? sv.integer("limited_memory_max_history") : o.limited_memory_max_history;
    o.mu_strategy = sv.string("mu_strategy", o.mu_strategy);
    o.linear_solver = sv.string("linear_solver", o.linear_solver);
    if (sv.has("mumps_pivot_order")) o.mumps_pivot_order = sv.integer("mumps_pivot_order");
    if (auto extra = sv.optionalMap("extra")) {
      for (const auto& k : extra->keys()) o.extra[k] = extra->string(k);
      extra->finish();
    }
    sv.finish();
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      throw sv.error("tol", e.what());
    }
  }
  root.finish();
  return c;
}

}  // namespace

namespace {
TrajectoryMeta metaFromYaml(const YAML::Node& node, const std::string& path);
}  // namespace

TrajectoryMeta readTrajectoryMeta(const std::string& folder) {
  const std::string path = (fs::path(folder) / "meta.yaml").string();
  return metaFromYaml(loadYamlFile(path), path);
}

TrajectoryMeta parseTrajectoryMeta(std::string_view yaml, const std::string& folder) {
  const std::string path = (fs::path(folder) / "meta.yaml").string();
  return metaFromYaml(loadYamlText(yaml, path), path);
}

namespace {

TrajectoryMeta metaFromYaml(const YAML::Node& node, const std::string& path) {
  MapReader root(node, path, "");
  requireSchemaVersion(root, 1);
  TrajectoryMeta m;
  m.source_file = path;
  m.motion = root.string("motion");
  auto file = [&](const char* key, std::string& f, std::string& h) {
    MapReader r = root.map(key);
    f = r.string("file");
    h = r.string("sha256");
    r.finish();
  };
  file("spec", m.spec_file, m.spec_sha256);
  file("robot", m.robot_file, m.robot_sha256);
  file("urdf", m.urdf_file, m.urdf_sha256);
  file("home_posture", m.home_file, m.home_sha256);
  m.commit = root.string("commit");
  m.status = root.string("status");
  m.converged = root.boolean("converged", false);
  m.iterations = root.integer("iterations");
  m.objective = root.number("objective");
  m.max_violation = root.number("max_violation");
  m.wall_time = root.number("wall_time_s");
  // The rest (solver options, statistics, library versions) is informative.
  root.finish({"kind", "command", "generated_utc", "solver", "solver_status", "explanation", "worst_row", "setup_time_s",
               "initial_guess_max_violation", "problem", "cost_terms", "libraries", "seat_box"});
  return m;
}

}  // namespace

}  // namespace locoman::io
