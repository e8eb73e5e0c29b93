#include "io/controller_config.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>

#include "locoman/core/strings.hpp"
#include "locoman/qp/solver.hpp"

namespace locoman::io::detail {

namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
  return list;
}

std::string didYouMean(const std::string& name, const std::vector<std::string>& candidates) {
  const std::string c = closestName(name, candidates);
  return c.empty() ? std::string() : " (did you mean '" + c + "'?)";
}

std::vector<std::string> frameNames(const model::RobotModel& model) {
  std::vector<std::string> names;
  for (int f = 0; f < model.numFrames(); ++f) names.push_back(model.frameName(f));
  return names;
}

std::string readFrame(MapReader& t, const std::string& key, const model::RobotModel& model) {
  const std::string frame = t.string(key);
  if (!model.hasFrame(frame)) {
    throw t.error(key, "unknown frame '" + frame + "'" + didYouMean(frame, frameNames(model)));
  }
  return frame;
}

// One task: common keys, the frame when the type takes one, the type's own keys by their declared kind.
wbc::TaskSettings readTask(MapReader& tasks, const std::string& name, double dt, const model::RobotModel& model,
                           const wbc::TaskRegistry& registry) {
  MapReader t = tasks.map(name);
  wbc::TaskSettings ts;
  ts.name = name;
  ts.type = t.string("type");
  const wbc::TaskTypeInfo* type = registry.find(ts.type);
  if (type == nullptr) {
    throw t.error("type", "unknown task type '" + ts.type + "' (known types: " + joined(registry.names()) + ")" +
                              didYouMean(ts.type, registry.names()));
  }
  // A key of another type (a frame on a com task, relative_to on a pose task): say whose key it is.
  std::vector<std::string> own = wbc::commonTaskKeys();
  if (type->needs_frame) own.push_back("frame");
  for (const auto& p : type->parameters) own.push_back(p.key);
  for (const std::string& key : t.keys()) {
    if (std::find(own.begin(), own.end(), key) != own.end()) continue;
    const std::vector<std::string> owners = registry.typesWithParameter(key);
    if (!owners.empty()) {
      throw t.error(key, "a " + ts.type + " task takes no '" + key + "' (a key of " + joined(owners) +
                             " tasks; a " + ts.type + " task takes " + joined(own) + ")");
    }
  }
  if (type->needs_frame) ts.frame = readFrame(t, "frame", model);
  ts.gain = t.number("gain");
  if (ts.gain < 0.0) throw t.error("gain", "expected a number >= 0 (1/s), got " + std::to_string(ts.gain));
  if (ts.gain * dt >= 1.0) {
    throw t.error("gain", "gain * dt must be below 1 (got " + std::to_string(ts.gain) + " 1/s * " +
                              std::to_string(dt) + " s = " + std::to_string(ts.gain * dt) + ")");
  }
  ts.weight = t.positive("weight");
  if (t.has("priority")) {
    ts.priority = t.integer("priority");
    if (ts.priority < 0) throw t.error("priority", "expected an integer >= 0 (0 is the highest level)");
  }
  ts.enabled = t.boolean("enabled", true);
  for (const wbc::ParameterSpec& p : type->parameters) {
    if (!p.required && !t.has(p.key)) continue;
    switch (p.kind) {
      case wbc::ParameterKind::kFrame:
        ts.parameters.setString(p.key, readFrame(t, p.key, model));
        break;
      case wbc::ParameterKind::kChoice: {
        const std::string v = t.string(p.key);
        if (std::find(p.choices.begin(), p.choices.end(), v) == p.choices.end()) {
          throw t.error(p.key, "expected one of " + joined(p.choices) + ", got '" + v + "'");
        }
        ts.parameters.setString(p.key, v);
        break;
      }
      case wbc::ParameterKind::kJointList: {
        const std::vector<std::string> joints = t.stringList(p.key);
        if (joints.empty()) throw t.error(p.key, "expected a non-empty list of joint names");
        const auto& names = model.jointNames();
        for (size_t i = 0; i < joints.size(); ++i) {
          if (std::find(names.begin(), names.end(), joints[i]) == names.end()) {
            throw t.elementError(p.key, i, "unknown joint '" + joints[i] + "'" + didYouMean(joints[i], names));
          }
          if (std::find(joints.begin(), joints.begin() + static_cast<std::ptrdiff_t>(i), joints[i]) !=
              joints.begin() + static_cast<std::ptrdiff_t>(i)) {
            throw t.elementError(p.key, i, "joint '" + joints[i] + "' is listed twice");
          }
        }
        ts.parameters.setStrings(p.key, joints);
        break;
      }
      case wbc::ParameterKind::kNumber:
        ts.parameters.setNumber(p.key, t.number(p.key));
        break;
    }
  }
  t.finish();
  // What only the type itself can tell (e.g. two frames that must differ): build it once against the model.
  try {
    (void)registry.create(ts, model);
  } catch (const std::invalid_argument& e) {
    throw tasks.error(name, e.what());
  }
  return ts;
}

}  // namespace

wbc::ControllerSettings readControllerSettings(MapReader m, const model::RobotModel& model,
                                               const wbc::TaskRegistry& registry) {
  wbc::ControllerSettings k;
  k.dt = m.positive("dt");
  k.contact_gain = m.positive("contact_gain");
  if (k.contact_gain * k.dt >= 1.0) {
    throw m.error("contact_gain", "contact_gain * dt must be below 1 (got " + std::to_string(k.contact_gain * k.dt) +
                                      ")");
  }
  k.regularization = m.positive("regularization");
  k.hierarchy_tolerance = m.positive("hierarchy_tolerance");
  k.joint_limit_margin = m.number("joint_limit_margin");
  if (k.joint_limit_margin < 0.0) throw m.error("joint_limit_margin", "expected a number >= 0 (rad)");
  k.default_velocity_limit = m.positive("default_velocity_limit");
  k.default_effort_limit = m.positive("default_effort_limit");
  k.torque_activation = m.positive("torque_activation");
  k.max_torque_rows = m.integer("max_torque_rows");
  if (k.max_torque_rows < 0) throw m.error("max_torque_rows", "expected an integer >= 0");
  if (m.has("contact_moment_arm")) k.contact_moment_arm = m.positive("contact_moment_arm");
  k.solver = m.string("solver");
  {
    std::vector<std::string> names;
    for (const auto n : qp::solverNames()) names.emplace_back(n);
    if (std::find(names.begin(), names.end(), k.solver) == names.end()) {
      throw m.error("solver", "unknown QP solver '" + k.solver + "' (expected one of " + joined(names) + ")");
    }
  }
  MapReader tasks = m.map("tasks");
  const std::vector<std::string> names = tasks.keys();
  if (names.empty()) throw m.error("tasks", "expected at least one task (name: {type: ..., gain: ..., weight: ...})");
  std::set<std::string> seen;
  for (const std::string& name : names) {
    if (!seen.insert(name).second) throw tasks.error(name, "task name '" + name + "' is used twice");
    k.tasks.push_back(readTask(tasks, name, k.dt, model, registry));
  }
  tasks.finish();
  int lowest = 0;
  for (const auto& t : k.tasks) lowest = std::max(lowest, t.priority);
  for (const auto& t : k.tasks) {
    if (registry.get(t.type).lowest_priority_only && t.priority != lowest) {
      MapReader tm = tasks.map(t.name);
      throw tm.error("priority", "a " + t.type + " task spans every joint, so it must be in the lowest priority " +
                                     "level (" + std::to_string(lowest) + "), got " + std::to_string(t.priority));
    }
  }
  m.finish();
  try {
    k.validate(registry);
  } catch (const std::invalid_argument& e) {
    throw m.error("tasks", e.what());
  }
  return k;
}

std::string controllerSettingsYaml(const wbc::ControllerSettings& s, const std::string& indent) {
  std::ostringstream o;
  o.precision(10);
  o << indent << "dt: " << s.dt << "\n"
    << indent << "contact_gain: " << s.contact_gain << "\n"
    << indent << "regularization: " << s.regularization << "\n"
    << indent << "hierarchy_tolerance: " << s.hierarchy_tolerance << "\n"
    << indent << "joint_limit_margin: " << s.joint_limit_margin << "\n"
    << indent << "default_velocity_limit: " << s.default_velocity_limit << "\n"
    << indent << "default_effort_limit: " << s.default_effort_limit << "\n"
    << indent << "torque_activation: " << s.torque_activation << "\n"
    << indent << "max_torque_rows: " << s.max_torque_rows << "\n"
    << indent << "contact_moment_arm: " << s.contact_moment_arm << "\n"
    << indent << "solver: " << s.solver << "\n"
    << indent << "tasks:\n";
  for (const auto& t : s.tasks) {
    o << indent << "  " << t.name << ": {type: " << t.type;
    if (!t.frame.empty()) o << ", frame: " << t.frame;
    o << ", gain: " << t.gain << ", weight: " << t.weight << ", priority: " << t.priority
      << ", enabled: " << (t.enabled ? "true" : "false");
    for (const std::string& key : t.parameters.keys()) {
      o << ", " << key << ": ";
      switch (t.parameters.kind(key)) {
        case wbc::TaskParameters::Kind::kString: o << t.parameters.string(key); break;
        case wbc::TaskParameters::Kind::kStrings: o << "[" << joined(t.parameters.strings(key)) << "]"; break;
        case wbc::TaskParameters::Kind::kNumber: o << t.parameters.number(key); break;
      }
    }
    o << "}\n";
  }
  return o.str();
}

}  // namespace locoman::io::detail
