#include "locoman/io/gait_config.hpp"
#include "io/text_readers.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <sstream>

#include "io/yaml_reader.hpp"
#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/model/step_envelope.hpp"

namespace locoman::io {

namespace fs = std::filesystem;

namespace {

// The step envelope costs about 170 ms of CPU (a grid of leg IK solves), and a sweep reads the configuration of
// every case before any runs (issue 17): a one-parameter sweep of an IS-MPC weight would recompute the same box per
// case. Its result is memoised per process, keyed by everything it depends on: the texts of the robot file and the
// URDF (hashed), the home posture and every field of the problem. A changed file, posture or field is a new key.
std::string fileText(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string envelopeKey(const std::string& robot_file, const std::string& urdf_file, const Eigen::VectorXd& home,
                        const model::StepEnvelopeProblem& p) {
  const std::string robot_text = fileText(robot_file), urdf_text = fileText(urdf_file);
  if (robot_text.empty() || urdf_text.empty()) return {};  // not cached
  std::ostringstream k;
  k.precision(17);
  k << std::hash<std::string>{}(robot_text) << '/' << robot_text.size() << '/' << std::hash<std::string>{}(urdf_text)
    << '/' << urdf_text.size() << '|';
  for (Eigen::Index i = 0; i < home.size(); ++i) k << home[i] << ',';
  k << '|' << p.left_sole << '|' << p.right_sole << '|' << p.sole.length << ',' << p.sole.width << ','
    << p.sole.centre.x() << ',' << p.sole.centre.y() << ',' << p.sole.face_below_frame << '|' << p.theta_max << ','
    << p.joint_limit_margin << ',' << p.foot_clearance << ',' << p.nominal_lateral << ',' << p.resolution << ','
    << p.yaw_samples << ',' << p.max_extent << ',' << p.min_forward << '|';
  for (const double f : p.pelvis_fractions) k << f << ',';
  return k.str();
}

model::StepEnvelope cachedStepEnvelope(const model::RobotModel& m, const std::string& robot_file,
                                       const Eigen::VectorXd& home, const model::StepEnvelopeProblem& p) {
  static std::mutex mutex;
  static std::map<std::string, model::StepEnvelope> cache;
  const std::string key = envelopeKey(robot_file, m.urdfPath(), home, p);
  if (!key.empty()) {
    const std::lock_guard<std::mutex> lock(mutex);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  model::StepEnvelope e = model::computeStepEnvelope(m, home, p);  // throws: nothing is cached
  if (!key.empty()) {
    const std::lock_guard<std::mutex> lock(mutex);
    if (cache.size() >= 64) cache.clear();
    cache.emplace(key, e);
  }
  return e;
}

}  // namespace

namespace {
GaitConfig fromYaml(const YAML::Node& node, const std::string& path);
}  // namespace

GaitConfig loadGaitConfig(const std::string& path) {
  return fromYaml(loadYamlFile(path), path);
}

GaitConfig parseGaitConfig(std::string_view yaml, const std::string& path) {
  return fromYaml(loadYamlText(yaml, path), path);
}

namespace {

GaitConfig fromYaml(const YAML::Node& node, const std::string& path) {
  MapReader root(node, path, "");
  requireSchemaVersion(root, 1);
  GaitConfig c;
  c.source_file = path;
  const fs::path robot_rel = root.string("robot");
  c.robot_file = (robot_rel.is_absolute() ? robot_rel : fs::path(path).parent_path() / robot_rel).lexically_normal().string();
  auto& s = c.settings;
  model::StepEnvelopeProblem envelope;
  bool derive_box = false;
  {
    MapReader lip = root.map("lip");
    s.com_height = lip.positive("com_height");
    s.gravity = lip.positive("gravity");
    s.dt = lip.positive("dt");
    lip.finish();
  }
  {
    MapReader m = root.map("mpc");
    s.control_horizon = m.positive("control_horizon");
    const std::string tail = m.string("tail");
    if (!gait::parseTail(tail, s.tail)) {
      throw m.error("tail", "expected truncated, periodic or anticipative, got '" + tail + "'");
    }
    s.beta = m.positive("beta");
    const std::string objective = m.string("objective", "candidates");
    if (!gait::parseObjective(objective, s.objective)) {
      throw m.error("objective", "expected candidates (T-RO 2020) or velocity (Humanoids 2016), got '" + objective + "'");
    }
    if (auto v = m.optionalMap("velocity")) {
      s.velocity_weight = v->positive("weight");
      s.velocity_samples = v->integer("samples");
      if (s.velocity_samples < 0) throw v->error("samples", "expected an integer >= 0 (0: the control horizon's C)");
      s.velocity_footstep_weight = v->positive("footstep_weight");
      v->finish();
    }
    s.max_zmp_velocity = m.positive("max_zmp_velocity");
    s.solver = m.string("solver");
    s.reinit_threshold = m.number("reinit_threshold", 0.0);
    if (!(s.reinit_threshold >= 0.0)) throw m.error("reinit_threshold", "expected >= 0 m (0: never)");
    m.finish();
  }
  {
    MapReader z = root.map("zmp_box");
    s.zmp_box_x = z.positive("x");
    s.zmp_box_y = z.positive("y");
    z.finish();
  }
  {
    MapReader t = root.map("timing");
    auto& f = s.footsteps;
    f.nominal_step_duration = t.positive("nominal_step_duration");
    f.cruise_velocity = t.positive("cruise_velocity");
    f.timing_alpha = t.positive("alpha");
    f.min_step_duration = t.positive("min_step_duration");
    f.max_step_duration = t.positive("max_step_duration");
    s.double_support_fraction = t.positive("double_support_fraction");
    s.initial_double_support = t.positive("initial_double_support");
    f.preview = t.positive("preview");
    t.finish();
  }
  {
    MapReader fsr = root.map("footsteps");
    auto& f = s.footsteps;
    f.theta_max = fsr.positive("theta_max");
    f.lateral_distance = fsr.positive("lateral_distance");
    const std::string box = fsr.string("kinematic_box");
    if (box == "fixed") {
      f.kinematic_box_x = fsr.positive("kinematic_box_x");
      f.kinematic_box_y = fsr.positive("kinematic_box_y");
    } else if (box == "model") {
      MapReader env = fsr.map("envelope");
      envelope.joint_limit_margin = env.number("joint_limit_margin");
      envelope.foot_clearance = env.number("foot_clearance");
      envelope.resolution = env.positive("resolution");
      envelope.pelvis_fractions = env.numberList("pelvis_fractions");
      for (size_t k = 0; k < envelope.pelvis_fractions.size(); ++k) {
        const double v = envelope.pelvis_fractions[k];
        if (!(v >= 0.0 && v <= 1.0)) throw env.elementError("pelvis_fractions", k, "expected a fraction in [0, 1]");
      }
      if (envelope.joint_limit_margin < 0.0) throw env.error("joint_limit_margin", "expected >= 0 rad");
      if (envelope.foot_clearance < 0.0) throw env.error("foot_clearance", "expected >= 0 m");
      env.finish();
      derive_box = true;
    } else {
      throw fsr.error("kinematic_box", "expected model or fixed, got '" + box + "'");
    }
    f.timing_box_fill = fsr.number("timing_box_fill", 0.0);
    if (!(f.timing_box_fill >= 0.0 && f.timing_box_fill <= 1.0)) {
      throw fsr.error("timing_box_fill", "expected a fraction in [0, 1], got " + std::to_string(f.timing_box_fill));
    }
    s.swing_apex = fsr.number("swing_apex");
    fsr.finish();
  }
  root.finish();
  try {
    s.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path, 0, "", e.what());
  }
  if (s.footsteps.preview < s.previewBound() - 1e-12) {
    throw root.error("timing", "preview " + std::to_string(s.footsteps.preview) +
                                   " s is below the T-RO recursive-feasibility bound " +
                                   std::to_string(s.previewBound()) + " s (T_c + log(2 v_max / (eta min(d_zx, d_zy))) / eta)");
  }
  // Initial feet: the sole frames at the robot's home posture.
  const Robot robot = loadRobot(c.robot_file);
  if (!robot.description.home) {
    throw ConfigError(c.robot_file, 0, "home_posture", "no home posture stored; run `locoman model home`");
  }
  auto data = robot.model->createData();
  data.update(*robot.model, robot.description.home->q, Eigen::VectorXd::Zero(robot.model->nv()));
  auto pose = [&](const std::string& frame) {
    const Eigen::Isometry3d T = data.framePose(*robot.model, robot.model->frameId(frame));
    return Eigen::Vector3d(T.translation().x(), T.translation().y(), std::atan2(T.linear()(1, 0), T.linear()(0, 0)));
  };
  c.left_foot = pose(robot.description.frames.left_sole);
  c.right_foot = pose(robot.description.frames.right_sole);
  if (derive_box) {
    auto& f = s.footsteps;
    envelope.left_sole = robot.description.frames.left_sole;
    envelope.right_sole = robot.description.frames.right_sole;
    envelope.sole = robot.description.sole;
    envelope.theta_max = f.theta_max;
    envelope.nominal_lateral = f.lateral_distance;
    envelope.min_forward = f.cruise_velocity * f.nominal_step_duration;  // the cruise step L_bar
    try {
      c.envelope = cachedStepEnvelope(*robot.model, c.robot_file, robot.description.home->q, envelope);
      c.envelope_problem = envelope;
    } catch (const ModelError& e) {
      throw ConfigError(path, 0, "footsteps.envelope", e.what());
    } catch (const std::invalid_argument& e) {
      throw ConfigError(path, 0, "footsteps.envelope", e.what());
    }
    const auto& e = *c.envelope;
    f.kinematic_box_x = e.x_max - e.x_min;
    f.kinematic_box_y = e.y_max - e.y_min;
    f.kinematic_box_centre_x = 0.5 * (e.x_max + e.x_min);
    f.kinematic_box_centre_y = 0.5 * (e.y_max + e.y_min);
    f.inner_lateral = e.inner_lateral;
    try {
      s.validate();
    } catch (const std::invalid_argument& ex) {
      throw ConfigError(path, 0, "footsteps", ex.what());
    }
  }
  return c;
}

}  // namespace

std::string gaitConfigYaml(const GaitConfig& c) {
  const auto& s = c.settings;
  YAML::Emitter out;
  out.SetDoublePrecision(12);
  out << YAML::BeginMap;
  out << YAML::Key << "schema_version" << YAML::Value << 1;
  out << YAML::Key << "robot" << YAML::Value << c.robot_file;
  out << YAML::Key << "lip" << YAML::Value << YAML::BeginMap << YAML::Key << "com_height" << YAML::Value << s.com_height
      << YAML::Key << "gravity" << YAML::Value << s.gravity << YAML::Key << "dt" << YAML::Value << s.dt << YAML::EndMap;
  out << YAML::Key << "mpc" << YAML::Value << YAML::BeginMap << YAML::Key << "control_horizon" << YAML::Value
      << s.control_horizon << YAML::Key << "tail" << YAML::Value << gait::toString(s.tail) << YAML::Key << "beta"
      << YAML::Value << s.beta << YAML::Key << "objective" << YAML::Value << gait::toString(s.objective) << YAML::Key
      << "velocity" << YAML::Value << YAML::BeginMap << YAML::Key << "weight" << YAML::Value << s.velocity_weight
      << YAML::Key << "samples" << YAML::Value << s.velocity_samples << YAML::Key << "footstep_weight" << YAML::Value
      << s.velocity_footstep_weight << YAML::EndMap << YAML::Key << "max_zmp_velocity" << YAML::Value << s.max_zmp_velocity << YAML::Key
      << "solver" << YAML::Value << s.solver << YAML::Key << "reinit_threshold" << YAML::Value << s.reinit_threshold
      << YAML::EndMap;
  out << YAML::Key << "zmp_box" << YAML::Value << YAML::BeginMap << YAML::Key << "x" << YAML::Value << s.zmp_box_x
      << YAML::Key << "y" << YAML::Value << s.zmp_box_y << YAML::EndMap;
  const auto& f = s.footsteps;
  out << YAML::Key << "timing" << YAML::Value << YAML::BeginMap << YAML::Key << "nominal_step_duration" << YAML::Value
      << f.nominal_step_duration << YAML::Key << "cruise_velocity" << YAML::Value << f.cruise_velocity << YAML::Key
      << "alpha" << YAML::Value << f.timing_alpha << YAML::Key << "min_step_duration" << YAML::Value
      << f.min_step_duration << YAML::Key << "max_step_duration" << YAML::Value << f.max_step_duration << YAML::Key
      << "double_support_fraction" << YAML::Value << s.double_support_fraction << YAML::Key << "initial_double_support"
      << YAML::Value << s.initial_double_support << YAML::Key << "preview" << YAML::Value << f.preview << YAML::EndMap;
  out << YAML::Key << "footsteps" << YAML::Value << YAML::BeginMap << YAML::Key << "theta_max" << YAML::Value
      << f.theta_max << YAML::Key << "lateral_distance" << YAML::Value << f.lateral_distance << YAML::Key
      << "kinematic_box" << YAML::Value << (c.envelope_problem ? "model" : "fixed");
  if (c.envelope_problem) {
    const auto& p = *c.envelope_problem;
    out << YAML::Key << "envelope" << YAML::Value << YAML::BeginMap << YAML::Key << "joint_limit_margin"
        << YAML::Value << p.joint_limit_margin << YAML::Key << "foot_clearance" << YAML::Value << p.foot_clearance
        << YAML::Key << "resolution" << YAML::Value << p.resolution << YAML::Key << "pelvis_fractions" << YAML::Value
        << YAML::Flow << p.pelvis_fractions << YAML::EndMap;
  } else {
    out << YAML::Key << "kinematic_box_x" << YAML::Value << f.kinematic_box_x << YAML::Key << "kinematic_box_y"
        << YAML::Value << f.kinematic_box_y;
  }
  out << YAML::Key << "timing_box_fill" << YAML::Value << f.timing_box_fill << YAML::Key
      << "swing_apex" << YAML::Value << s.swing_apex << YAML::EndMap;
  out << YAML::Key << "derived" << YAML::Value << YAML::BeginMap << YAML::Key << "eta" << YAML::Value
      << std::sqrt(s.gravity / s.com_height) << YAML::Key << "control_samples" << YAML::Value
      << static_cast<int>(std::lround(s.control_horizon / s.dt)) << YAML::Key << "preview_samples" << YAML::Value
      << static_cast<int>(std::lround(f.preview / s.dt)) << YAML::Key << "preview_bound" << YAML::Value
      << s.previewBound() << YAML::Key << "initial_left_sole" << YAML::Value << YAML::Flow << YAML::BeginSeq
      << c.left_foot.x() << c.left_foot.y() << c.left_foot.z() << YAML::EndSeq << YAML::Key << "initial_right_sole"
      << YAML::Value << YAML::Flow << YAML::BeginSeq << c.right_foot.x() << c.right_foot.y() << c.right_foot.z()
      << YAML::EndSeq << YAML::Key << "kinematic_box_centre" << YAML::Value << YAML::Flow << YAML::BeginSeq
      << f.kinematic_box_centre_x << (f.kinematic_box_centre_y > 0.0 ? f.kinematic_box_centre_y : f.lateral_distance)
      << YAML::EndSeq;
  if (c.envelope) {
    const auto& e = *c.envelope;
    out << YAML::Key << "envelope" << YAML::Value << YAML::BeginMap << YAML::Key << "x" << YAML::Value << YAML::Flow
        << YAML::BeginSeq << e.x_min << e.x_max << YAML::EndSeq << YAML::Key << "y" << YAML::Value << YAML::Flow
        << YAML::BeginSeq << e.y_min << e.y_max << YAML::EndSeq << YAML::Key << "x_min_cause" << YAML::Value
        << e.x_min_cause << YAML::Key << "x_max_cause" << YAML::Value << e.x_max_cause << YAML::Key << "y_min_cause"
        << YAML::Value << e.y_min_cause << YAML::Key << "y_max_cause" << YAML::Value << e.y_max_cause << YAML::Key
        << "inner_lateral" << YAML::Value << YAML::Flow << e.inner_lateral << YAML::EndMap;
  }
  out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

}  // namespace locoman::io
