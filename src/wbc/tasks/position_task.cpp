// `position`: a frame's origin, 3 rows (world, m). Targets: setTarget(position, velocity) or the translation and
// linear velocity of setPoseTarget.
#include "locoman/wbc/task_registry.hpp"
#include "wbc/tasks/task_support.hpp"

namespace locoman::wbc::tasks {
namespace {

class PositionTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    const Eigen::Isometry3d x = detail::frameJacobianAndPose(model, kin, frame_, J6_);
    J_ = J6_.topRows<3>();
    e_ = position_ - x.translation();
    r_ = velocity_ + gain() * e_;
  }
  bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                 const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept override {
    if (value.size() != 3 || velocity.size() != 3) return false;
    position_ = value;
    velocity_ = velocity;
    return true;
  }
  bool setPoseTarget(const Eigen::Isometry3d& world_T_frame, const Eigen::Vector3d& linear_velocity,
                     const Eigen::Vector3d& /*angular_velocity*/) noexcept override {
    position_ = world_T_frame.translation();
    velocity_ = linear_velocity;
    return true;
  }
  void holdCurrent(const model::RobotModel& model, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    position_ = kin.framePose(model, frame_).translation();
    velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) override {
    frame_ = detail::resolveFrame(model, settings.frame);
    // Linear rows: the base translation and rotation, and the chain's joints.
    pattern.columns = detail::patternColumns({0, 1, 2, 3, 4, 5}, detail::chainJoints(model, frame_));
    J6_ = Eigen::MatrixXd::Zero(6, model.nv());
    return 3;
  }
  model::FrameId frame_ = -1;
  Eigen::MatrixXd J6_;
  Eigen::Vector3d position_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace

TaskTypeInfo positionTaskType() {
  TaskTypeInfo t;
  t.name = "position";
  t.summary = "a frame's origin, 3 rows (world)";
  t.needs_frame = true;
  t.create = [] { return std::make_unique<PositionTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
