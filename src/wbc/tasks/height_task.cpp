// `height`: a frame origin's height z, 1 row (world, m). Target: setTarget(z, z velocity).
#include "locoman/wbc/task_registry.hpp"
#include "wbc/tasks/task_support.hpp"

namespace locoman::wbc::tasks {
namespace {

class HeightTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    const Eigen::Isometry3d x = detail::frameJacobianAndPose(model, kin, frame_, J6_);
    J_ = J6_.row(2);
    e_[0] = z_ - x.translation().z();
    r_[0] = z_velocity_ + gain() * e_[0];
  }
  bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                 const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept override {
    if (value.size() != 1 || velocity.size() != 1) return false;
    z_ = value[0];
    z_velocity_ = velocity[0];
    return true;
  }
  void holdCurrent(const model::RobotModel& model, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    z_ = kin.framePose(model, frame_).translation().z();
    z_velocity_ = 0.0;
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) override {
    frame_ = detail::resolveFrame(model, settings.frame);
    // The z row of the linear part: base z, base roll and pitch rates (a yaw rate moves the frame horizontally),
    // the chain's joints.
    pattern.columns = detail::patternColumns({2, 3, 4}, detail::chainJoints(model, frame_));
    J6_ = Eigen::MatrixXd::Zero(6, model.nv());
    return 1;
  }
  model::FrameId frame_ = -1;
  Eigen::MatrixXd J6_;
  double z_ = 0.0, z_velocity_ = 0.0;
};

}  // namespace

TaskTypeInfo heightTaskType() {
  TaskTypeInfo t;
  t.name = "height";
  t.summary = "a frame origin's height z, 1 row (world)";
  t.needs_frame = true;
  t.create = [] { return std::make_unique<HeightTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
