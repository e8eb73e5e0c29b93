#include "locoman/wbc/task_registry.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace locoman::wbc {

namespace tasks {
#define LOCOMAN_WBC_TASK_TYPE(f) TaskTypeInfo f();
#include "wbc/tasks/task_types.def"
#undef LOCOMAN_WBC_TASK_TYPE
}  // namespace tasks

namespace {

std::string joined(const std::vector<std::string>& names, const char* empty = "none") {
  if (names.empty()) return empty;
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

// The keys a task of this type takes, in the order a configuration writes them.
std::vector<std::string> keysOf(const TaskTypeInfo& type) {
  std::vector<std::string> keys = {"type"};
  if (type.needs_frame) keys.push_back("frame");
  for (const auto& k : commonTaskKeys()) {
    if (k != "type") keys.push_back(k);
  }
  for (const auto& p : type.parameters) keys.push_back(p.key);
  return keys;
}

}  // namespace

const char* toString(ParameterKind kind) noexcept {
  switch (kind) {
    case ParameterKind::kFrame: return "a frame name";
    case ParameterKind::kJointList: return "a list of joint names";
    case ParameterKind::kChoice: return "one of a set of names";
    case ParameterKind::kNumber: return "a number";
  }
  return "?";
}

const std::vector<std::string>& commonTaskKeys() noexcept {
  static const std::vector<std::string> keys = {"type", "gain", "weight", "priority", "enabled"};
  return keys;
}

void TaskRegistry::add(TaskTypeInfo type) {
  if (type.name.empty()) throw std::invalid_argument("wbc: a task type needs a name");
  if (find(type.name) != nullptr) throw std::invalid_argument("wbc: task type '" + type.name + "' is registered twice");
  if (!type.create) throw std::invalid_argument("wbc: task type '" + type.name + "' has no factory");
  std::vector<std::string> seen = commonTaskKeys();
  seen.push_back("frame");
  seen.push_back("name");
  for (const auto& p : type.parameters) {
    if (p.key.empty() || std::find(seen.begin(), seen.end(), p.key) != seen.end()) {
      throw std::invalid_argument("wbc: task type '" + type.name + "': parameter key '" + p.key +
                                  "' is empty, common to every task, or declared twice");
    }
    if (p.kind == ParameterKind::kChoice && p.choices.empty()) {
      throw std::invalid_argument("wbc: task type '" + type.name + "': choice '" + p.key + "' has no choices");
    }
    seen.push_back(p.key);
  }
  types_.push_back(std::move(type));
}

const TaskTypeInfo* TaskRegistry::find(std::string_view name) const noexcept {
  for (const auto& t : types_) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

const TaskTypeInfo& TaskRegistry::get(std::string_view name) const {
  if (const TaskTypeInfo* t = find(name)) return *t;
  throw std::invalid_argument("unknown task type '" + std::string(name) + "' (known types: " + joined(names()) + ")");
}

std::vector<std::string> TaskRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& t : types_) out.push_back(t.name);
  return out;
}

std::vector<std::string> TaskRegistry::typesWithParameter(std::string_view key) const {
  std::vector<std::string> out;
  for (const auto& t : types_) {
    const bool has = (key == "frame" && t.needs_frame) ||
                     std::any_of(t.parameters.begin(), t.parameters.end(), [&](const ParameterSpec& p) {
                       return p.key == key;
                     });
    if (has) out.push_back(t.name);
  }
  return out;
}

void TaskRegistry::check(const TaskSettings& s) const {
  const std::string where = "wbc: task '" + s.name + "'";
  const TaskTypeInfo* type = find(s.type);
  if (type == nullptr) {
    throw std::invalid_argument(where + ": unknown task type '" + s.type + "' (known types: " + joined(names()) + ")");
  }
  const std::string here = where + " (" + type->name + "): ";
  if (type->needs_frame && s.frame.empty()) throw std::invalid_argument(here + "needs a frame");
  if (!type->needs_frame && !s.frame.empty()) {
    throw std::invalid_argument(here + "a " + type->name + " task takes no frame (got '" + s.frame + "')");
  }
  for (const std::string& key : s.parameters.keys()) {
    const auto it = std::find_if(type->parameters.begin(), type->parameters.end(),
                                 [&](const ParameterSpec& p) { return p.key == key; });
    if (it == type->parameters.end()) {
      throw std::invalid_argument(here + "unknown key '" + key + "' (keys of a " + type->name +
                                  " task: " + joined(keysOf(*type)) + ")");
    }
  }
  for (const ParameterSpec& p : type->parameters) {
    if (!s.parameters.has(p.key)) {
      if (p.required) throw std::invalid_argument(here + "missing key '" + p.key + "' (" + p.description + ")");
      continue;
    }
    const TaskParameters::Kind kind = s.parameters.kind(p.key);
    const bool is_list = p.kind == ParameterKind::kJointList;
    const bool is_number = p.kind == ParameterKind::kNumber;
    const TaskParameters::Kind want = is_list     ? TaskParameters::Kind::kStrings
                                      : is_number ? TaskParameters::Kind::kNumber
                                                  : TaskParameters::Kind::kString;
    if (kind != want) {
      throw std::invalid_argument(here + "'" + p.key + "' must be " + toString(p.kind) + " (" + p.description + ")");
    }
    if (p.kind == ParameterKind::kChoice) {
      const std::string& v = s.parameters.string(p.key);
      if (std::find(p.choices.begin(), p.choices.end(), v) == p.choices.end()) {
        throw std::invalid_argument(here + "'" + p.key + "' must be one of " + joined(p.choices) + ", got '" + v + "'");
      }
    }
    if (p.kind == ParameterKind::kFrame && s.parameters.string(p.key).empty()) {
      throw std::invalid_argument(here + "'" + p.key + "' must name a frame");
    }
    if (p.kind == ParameterKind::kJointList) {
      std::vector<std::string> names = s.parameters.strings(p.key);
      if (names.empty()) throw std::invalid_argument(here + "'" + p.key + "' must list at least one joint");
      std::sort(names.begin(), names.end());
      const auto dup = std::adjacent_find(names.begin(), names.end());
      if (dup != names.end()) throw std::invalid_argument(here + "'" + p.key + "' names joint '" + *dup + "' twice");
    }
    if (p.kind == ParameterKind::kNumber && !std::isfinite(s.parameters.number(p.key))) {
      throw std::invalid_argument(here + "'" + p.key + "' must be finite");
    }
  }
}

std::unique_ptr<Task> TaskRegistry::create(const TaskSettings& settings, const model::RobotModel& model) const {
  check(settings);
  std::unique_ptr<Task> task = get(settings.type).create();
  task->configure(model, settings);
  return task;
}

const TaskRegistry& defaultTaskRegistry() {
  static const TaskRegistry registry = [] {
    TaskRegistry r;
#define LOCOMAN_WBC_TASK_TYPE(f) r.add(tasks::f());
#include "wbc/tasks/task_types.def"
#undef LOCOMAN_WBC_TASK_TYPE
    return r;
  }();
  return registry;
}

}  // namespace locoman::wbc
