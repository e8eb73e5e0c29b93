// `pose`: a frame's position and orientation, 6 rows [linear; angular] (world). Target: setPoseTarget.
#include "locoman/wbc/task_registry.hpp"
#include "wbc/tasks/task_support.hpp"

namespace locoman::wbc::tasks {
namespace {

class PoseTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    kin.frameJacobian(model, frame_, J_);
    const Eigen::Isometry3d x = kin.framePose(model, frame_);
    const double k = gain();
    e_.head<3>() = position_ - x.translation();
    e_.tail<3>() = orientationError(rotation_, x.linear());
    r_.head<3>() = linear_velocity_ + k * e_.head<3>();
    r_.tail<3>() = angular_velocity_ + k * e_.tail<3>();
  }
  bool setPoseTarget(const Eigen::Isometry3d& world_T_frame, const Eigen::Vector3d& linear_velocity,
                     const Eigen::Vector3d& angular_velocity) noexcept override {
    position_ = world_T_frame.translation();
    rotation_ = world_T_frame.linear();
    linear_velocity_ = linear_velocity;
    angular_velocity_ = angular_velocity;
    return true;
  }
  void holdCurrent(const model::RobotModel& model, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    const Eigen::Isometry3d x = kin.framePose(model, frame_);
    position_ = x.translation();
    rotation_ = x.linear();
    linear_velocity_.setZero();
    angular_velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) override {
    frame_ = detail::resolveFrame(model, settings.frame);
    pattern.columns = detail::patternColumns({0, 1, 2, 3, 4, 5}, detail::chainJoints(model, frame_));
    return 6;
  }
  model::FrameId frame_ = -1;
  Eigen::Vector3d position_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d linear_velocity_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d angular_velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace

TaskTypeInfo poseTaskType() {
  TaskTypeInfo t;
  t.name = "pose";
  t.summary = "a frame's position and orientation, 6 rows [linear; angular] (world)";
  t.needs_frame = true;
  t.create = [] { return std::make_unique<PoseTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
