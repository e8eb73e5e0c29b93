// `com`: the centre of mass position, 3 rows (world, m). Target: setTarget(position, velocity).
#include "locoman/wbc/task_registry.hpp"

namespace locoman::wbc::tasks {
namespace {

class ComTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    kin.comJacobian(model, J_);
    e_ = target_ - kin.com();
    r_ = velocity_ + gain() * e_;
  }
  bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                 const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept override {
    if (value.size() != 3 || velocity.size() != 3) return false;
    target_ = value;
    velocity_ = velocity;
    return true;
  }
  void holdCurrent(const model::RobotModel& /*model*/, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    target_ = kin.com();
    velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& /*settings*/,
                  JacobianPattern& pattern) override {
    // Every segment's mass moves the CoM: every column.
    pattern.kind = JacobianPattern::Kind::kDense;
    for (int c = 0; c < model.nv(); ++c) pattern.columns.push_back(c);
    return 3;
  }
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace

TaskTypeInfo comTaskType() {
  TaskTypeInfo t;
  t.name = "com";
  t.summary = "centre of mass position, 3 rows (world)";
  t.create = [] { return std::make_unique<ComTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
