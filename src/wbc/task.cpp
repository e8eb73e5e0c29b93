#include "locoman/wbc/task.hpp"

#include <algorithm>
#include <stdexcept>

namespace locoman::wbc {

// ---- TaskParameters ----

void TaskParameters::setString(const std::string& key, std::string value) {
  Value v;
  v.kind = Kind::kString;
  v.text = std::move(value);
  values_[key] = std::move(v);
}

void TaskParameters::setStrings(const std::string& key, std::vector<std::string> values) {
  Value v;
  v.kind = Kind::kStrings;
  v.list = std::move(values);
  values_[key] = std::move(v);
}

void TaskParameters::setNumber(const std::string& key, double value) {
  Value v;
  v.kind = Kind::kNumber;
  v.number = value;
  values_[key] = std::move(v);
}

void TaskParameters::erase(const std::string& key) { values_.erase(key); }

bool TaskParameters::has(std::string_view key) const noexcept { return values_.find(key) != values_.end(); }

std::vector<std::string> TaskParameters::keys() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : values_) out.push_back(k);
  return out;
}

namespace {
const char* kindName(TaskParameters::Kind kind) {
  switch (kind) {
    case TaskParameters::Kind::kString: return "a string";
    case TaskParameters::Kind::kStrings: return "a list of strings";
    case TaskParameters::Kind::kNumber: return "a number";
  }
  return "?";
}
}  // namespace

TaskParameters::Kind TaskParameters::kind(std::string_view key) const {
  const auto it = values_.find(key);
  if (it == values_.end()) throw std::invalid_argument("no parameter '" + std::string(key) + "'");
  return it->second.kind;
}

const TaskParameters::Value& TaskParameters::get(std::string_view key, Kind kind) const {
  const auto it = values_.find(key);
  if (it == values_.end()) throw std::invalid_argument("missing parameter '" + std::string(key) + "'");
  if (it->second.kind != kind) {
    throw std::invalid_argument("parameter '" + std::string(key) + "' must be " + kindName(kind) + ", got " +
                                kindName(it->second.kind));
  }
  return it->second;
}

const std::string& TaskParameters::string(std::string_view key) const { return get(key, Kind::kString).text; }
const std::vector<std::string>& TaskParameters::strings(std::string_view key) const {
  return get(key, Kind::kStrings).list;
}
double TaskParameters::number(std::string_view key) const { return get(key, Kind::kNumber).number; }
std::string TaskParameters::string(std::string_view key, const std::string& fallback) const {
  return has(key) ? string(key) : fallback;
}
double TaskParameters::number(std::string_view key, double fallback) const { return has(key) ? number(key) : fallback; }

// ---- Task ----

Task::~Task() = default;

void Task::configure(const model::RobotModel& model, const TaskSettings& settings) {
  JacobianPattern pattern;
  int rows = 0;
  const std::string where = "wbc: task '" + settings.name + "' (" + settings.type + "): ";
  try {
    rows = doConfigure(model, settings, pattern);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(where + e.what());
  }
  const int nv = model.nv();
  if (rows <= 0) throw std::logic_error(where + "the type declared " + std::to_string(rows) + " rows");
  for (size_t i = 0; i < pattern.columns.size(); ++i) {
    const int c = pattern.columns[i];
    if (c < 0 || c >= nv) throw std::logic_error(where + "pattern column " + std::to_string(c) + " outside 0.." +
                                                 std::to_string(nv - 1));
    if (pattern.kind == JacobianPattern::Kind::kDense && i > 0 && c <= pattern.columns[i - 1]) {
      throw std::logic_error(where + "dense pattern columns must be sorted and unique");
    }
  }
  if (pattern.kind == JacobianPattern::Kind::kSelection) {
    std::vector<int> sorted = pattern.columns;
    std::sort(sorted.begin(), sorted.end());
    if (static_cast<int>(pattern.columns.size()) != rows ||
        std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end()) {
      throw std::logic_error(where + "a selection pattern needs one distinct column per row");
    }
  }
  settings_ = settings;
  rows_ = rows;
  pattern_ = std::move(pattern);
  J_ = Eigen::MatrixXd::Zero(rows, nv);
  e_ = Eigen::VectorXd::Zero(rows);
  r_ = Eigen::VectorXd::Zero(rows);
  if (pattern_.kind == JacobianPattern::Kind::kSelection) {
    for (int i = 0; i < rows; ++i) J_(i, pattern_.columns[i]) = 1.0;
  }
}

bool Task::setTarget(const Eigen::Ref<const Eigen::VectorXd>& /*value*/,
                     const Eigen::Ref<const Eigen::VectorXd>& /*velocity*/) noexcept {
  return false;
}

bool Task::setPoseTarget(const Eigen::Isometry3d& /*world_T_frame*/, const Eigen::Vector3d& /*linear_velocity*/,
                         const Eigen::Vector3d& /*angular_velocity*/) noexcept {
  return false;
}

Eigen::Vector3d orientationError(const Eigen::Matrix3d& world_R_target, const Eigen::Matrix3d& world_R_frame) noexcept {
  const Eigen::AngleAxisd aa(world_R_target * world_R_frame.transpose());
  return aa.angle() * aa.axis();
}

}  // namespace locoman::wbc
