// `relative_position`: the origin of `frame` relative to the frame `relative_to`, 3 rows (m): the coordinates
// relative_to_p_frame = world_R_ref' (world_p_frame - world_p_ref) (`expressed_in: relative_to`, the default), or
// the world-aligned difference world_p_frame - world_p_ref (`expressed_in: world`). Two hands holding a box: the
// right hand relative to the left one keeps the grip whatever the arms' common motion; a hand relative to the
// pelvis is what a retargeted hand offset prescribes. Target: setTarget(position, velocity), in the same
// coordinates.
//
// Jacobian, with d = p_frame - p_ref (world) and J_lin, J_ang the frames' world-aligned Jacobian rows:
//   world:       d' = (J_lin,frame - J_lin,ref) v
//   relative_to: (R_ref' d)' = R_ref' (d' - omega_ref x d) = R_ref' (J_lin,frame - J_lin,ref + [d]x J_ang,ref) v
// In the reference's coordinates the base motion and the joints both frames share move the two rigidly and drop
// out exactly: the pattern holds the joints of one chain only (the symmetric difference of the two chains). In
// world coordinates a base translation cancels, a base rotation and the shared joints turn d.
#include <algorithm>
#include <iterator>

#include "locoman/wbc/task_registry.hpp"
#include "wbc/tasks/task_support.hpp"

namespace locoman::wbc::tasks {
namespace {

class RelativePositionTask final : public Task {
 public:
  void update(const model::RobotModel& model, const model::KinematicsData& kin,
              const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    kin.frameJacobian(model, frame_, Jf_);
    kin.frameJacobian(model, reference_, Jr_);
    const Eigen::Isometry3d xf = kin.framePose(model, frame_);
    const Eigen::Isometry3d xr = kin.framePose(model, reference_);
    const Eigen::Vector3d d = xf.translation() - xr.translation();
    const std::vector<int>& columns = pattern().columns;
    if (in_reference_) {
      const Eigen::Matrix3d Rt = xr.linear().transpose();
      for (const int c : columns) {
        const Eigen::Vector3d world = Jf_.col(c).head<3>() - Jr_.col(c).head<3>() + d.cross(Jr_.col(c).tail<3>());
        J_.col(c) = Rt * world;
      }
      e_ = target_ - Rt * d;
    } else {
      for (const int c : columns) J_.col(c) = Jf_.col(c).head<3>() - Jr_.col(c).head<3>();
      e_ = target_ - d;
    }
    r_ = velocity_ + gain() * e_;
  }
  bool setTarget(const Eigen::Ref<const Eigen::VectorXd>& value,
                 const Eigen::Ref<const Eigen::VectorXd>& velocity) noexcept override {
    if (value.size() != 3 || velocity.size() != 3) return false;
    target_ = value;
    velocity_ = velocity;
    return true;
  }
  void holdCurrent(const model::RobotModel& model, const model::KinematicsData& kin,
                   const Eigen::Ref<const Eigen::VectorXd>& /*q*/) noexcept override {
    const Eigen::Isometry3d xf = kin.framePose(model, frame_);
    const Eigen::Isometry3d xr = kin.framePose(model, reference_);
    const Eigen::Vector3d d = xf.translation() - xr.translation();
    target_ = in_reference_ ? Eigen::Vector3d(xr.linear().transpose() * d) : d;
    velocity_.setZero();
  }

 private:
  int doConfigure(const model::RobotModel& model, const TaskSettings& settings, JacobianPattern& pattern) override {
    frame_ = detail::resolveFrame(model, settings.frame);
    const std::string& ref = settings.parameters.string("relative_to");
    reference_ = detail::resolveFrame(model, ref, "relative_to");
    if (reference_ == frame_) throw std::invalid_argument("relative_to must differ from frame ('" + ref + "')");
    in_reference_ = settings.parameters.string("expressed_in", "relative_to") == "relative_to";
    const std::vector<int> a = detail::chainJoints(model, frame_), b = detail::chainJoints(model, reference_);
    std::vector<int> joints;
    if (in_reference_) {
      std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(joints));
      pattern.columns = detail::patternColumns({}, joints);
    } else {
      std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(joints));
      pattern.columns = detail::patternColumns({3, 4, 5}, joints);
    }
    if (pattern.columns.empty()) {
      throw std::invalid_argument("frame '" + settings.frame + "' is rigidly attached to '" + ref +
                                  "': no joint moves one relative to the other");
    }
    Jf_ = Eigen::MatrixXd::Zero(6, model.nv());
    Jr_ = Eigen::MatrixXd::Zero(6, model.nv());
    return 3;
  }
  model::FrameId frame_ = -1, reference_ = -1;
  bool in_reference_ = true;
  Eigen::MatrixXd Jf_, Jr_;
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace

TaskTypeInfo relativePositionTaskType() {
  TaskTypeInfo t;
  t.name = "relative_position";
  t.summary = "the origin of frame relative to the frame relative_to, 3 rows (in relative_to's or world axes)";
  t.needs_frame = true;
  t.parameters = {
      {"relative_to", ParameterKind::kFrame, true, {}, "the reference frame"},
      {"expressed_in", ParameterKind::kChoice, false, {"relative_to", "world"},
       "the axes of the position, its target and its rows (optional, relative_to)"},
  };
  t.create = [] { return std::make_unique<RelativePositionTask>(); };
  return t;
}

}  // namespace locoman::wbc::tasks
