// `posture`: every joint position, nj rows (rad). Target: setTarget(joints, joint velocities).
#include "locoman/wbc/task_registry.hpp"

namespace locoman::wbc::tasks {
namespace {

class PostureTask final : public Task {
 public:
  void update(const model::RobotModel& /*model*/, const model::KinematicsData& /*kin*/,
              const Eigen::Ref<const Eigen::VectorXd>& q) noexcept override {
    // J = [0 I] (selection pattern, filled at configure time).
    e_ = target_ - q.tail(target_.size());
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
    target_ = q.tail(target_.size());
    velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& /*settings*/,
                  JacobianPattern& pattern) override {
    const int nj = model.nj();
    pattern.kind = JacobianPattern::Kind::kSelection;
    for (int j = 0; j < nj; ++j) pattern.columns.push_back(6 + j);
    target_ = Eigen::VectorXd::Zero(nj);
    velocity_ = Eigen::VectorXd::Zero(nj);
    return nj;
  }
  Eigen::VectorXd target_, velocity_;
};

}  // namespace

TaskTypeInfo postureTaskType() {
  TaskTypeInfo t;
  t.name = "posture";
  t.summary = "every joint position, nj rows";
  t.lowest_priority_only = true;
  t.create = [] { return std::make_unique<PostureTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
