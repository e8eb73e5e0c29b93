// `orientation`: a frame's orientation, 3 rows (world angular velocity; error log(world_R_target world_R_frame')).
// Target: the rotation and angular velocity of setPoseTarget.
#include "locoman/wbc/task_registry.hpp"
#include "wbc/tasks/task_support.hpp"

namespace locoman::wbc::tasks {
namespace {

class OrientationTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    const Eigen::Isometry3d x = detail::frameJacobianAndPose(model, kin, frame_, J6_);
    J_ = J6_.bottomRows<3>();
    e_ = orientationError(rotation_, x.linear());
    r_ = angular_velocity_ + gain() * e_;
  }
  bool setPoseTarget(const Eigen::Isometry3d& world_T_frame, const Eigen::Vector3d& /*linear_velocity*/,
                     const Eigen::Vector3d& angular_velocity) noexcept override {
    rotation_ = world_T_frame.linear();
    angular_velocity_ = angular_velocity;
    return true;
  }
  void holdCurrent(const model::RobotModel& model, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    rotation_ = kin.framePose(model, frame_).linear();
    angular_velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) override {
    frame_ = detail::resolveFrame(model, settings.frame);
    // Angular rows: the base rotation and the chain's joints (a base translation turns nothing).
    pattern.columns = detail::patternColumns({3, 4, 5}, detail::chainJoints(model, frame_));
    J6_ = Eigen::MatrixXd::Zero(6, model.nv());
    return 3;
  }
  model::FrameId frame_ = -1;
  Eigen::MatrixXd J6_;
  Eigen::Matrix3d rotation_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d angular_velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace

TaskTypeInfo orientationTaskType() {
  TaskTypeInfo t;
  t.name = "orientation";
  t.summary = "a frame's orientation, 3 rows (world angular velocity)";
  t.needs_frame = true;
  t.create = [] { return std::make_unique<OrientationTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
