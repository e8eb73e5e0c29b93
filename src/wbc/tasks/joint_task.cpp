// `joint`: the positions of the named joints, one row each (rad), in the order of `joints`. Unlike `posture` it
// may sit at any priority level (a neck or a wrist held while the rest is free). Target: setTarget(positions,
// velocities).
#include <algorithm>

#include "locoman/core/strings.hpp"
#include "locoman/wbc/task_registry.hpp"

namespace locoman::wbc::tasks {
namespace {

class JointTask final : public Task {
 public:
  void update(const model::RobotModel& /*model*/, const model::KinematicsData& /*kin*/,
              const Eigen::Ref<const Eigen::VectorXd>& q) noexcept override {
    // J selects the joints' columns (selection pattern, filled at configure time).
    for (size_t i = 0; i < joints_.size(); ++i) e_[static_cast<Eigen::Index>(i)] = target_[i] - q[7 + joints_[i]];
    r_ = velocity_ + gain() * e_;
  }
  bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                 const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept override {
    if (value.size() != target_.size() || velocity.size() != target_.size()) return false;
    target_ = value;
    velocity_ = velocity;
    return true;
  }
  void holdCurrent(const model::RobotModel& /*model*/, const model::KinematicsData& /*kin*/,
                   const Eigen::Ref<const Eigen::VectorXd>& q) noexcept override {
    for (size_t i = 0; i < joints_.size(); ++i) target_[static_cast<Eigen::Index>(i)] = q[7 + joints_[i]];
    velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) override {
    joints_.clear();
    for (const std::string& name : settings.parameters.strings("joints")) {
      const auto& names = model.jointNames();
      if (std::find(names.begin(), names.end(), name) == names.end()) {
        throw std::invalid_argument("joints: unknown joint '" + name + "' (did you mean '" + closestName(name, names) +
                                    "'?)");
      }
      joints_.push_back(model.jointIndex(name));
    }
    pattern.kind = JacobianPattern::Kind::kSelection;
    for (const int j : joints_) pattern.columns.push_back(6 + j);
    const auto n = static_cast<Eigen::Index>(joints_.size());
    target_ = Eigen::VectorXd::Zero(n);
    velocity_ = Eigen::VectorXd::Zero(n);
    return static_cast<int>(n);
  }
  std::vector<int> joints_;
  Eigen::VectorXd target_, velocity_;
};

}  // namespace

TaskTypeInfo jointTaskType() {
  TaskTypeInfo t;
  t.name = "joint";
  t.summary = "the positions of the named joints, one row each";
  t.parameters = {{"joints", ParameterKind::kJointList, true, {}, "the controlled joints, in row order"}};
  t.create = [] { return std::make_unique<JointTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
