#include "locoman/model/robot_model.hpp"

#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/RevoluteJoint.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/utils/urdf/DartLoader.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "locoman/core/error.hpp"
#include "model/skew.hpp"
#include "locoman/core/strings.hpp"
#include "model/robot_model_impl.hpp"
#include "model/urdf_check.hpp"

namespace locoman::model {

namespace {

using detail::skew;

}  // namespace

RobotModel::RobotModel(const RobotModelSettings& settings) : impl_(std::make_unique<Impl>()) {
  urdf_path_ = settings.urdf_path;
  impl_->base_link = checkUrdfStructure(settings.urdf_path);

  const double m0 = settings.massless_link_mass;
  if (!(m0 > 0.0) || !std::isfinite(m0)) {
    throw std::invalid_argument("RobotModelSettings::massless_link_mass must be positive and finite, got " +
                                std::to_string(m0));
  }
  dart::utils::DartLoader::Options options;
  options.mDefaultRootJointType = dart::utils::DartLoader::RootJointType::FLOATING;
  options.mDefaultInertia = dart::dynamics::Inertia(m0, Eigen::Vector3d::Zero(), m0 * Eigen::Matrix3d::Identity());
  dart::utils::DartLoader loader(options);
  const std::string absolute = std::filesystem::absolute(settings.urdf_path).string();
  auto skeleton = loader.parseSkeleton(dart::common::Uri::createFromPath(absolute));
  if (!skeleton) {
    throw ModelError("DART could not build a skeleton from '" + settings.urdf_path +
                     "' (it needs every <mesh> file to resolve; see DART's message above)");
  }
  impl_->skeleton = skeleton;
  name_ = skeleton->getName();

  // Frames: one per body node, in DART's (topological) order.
  const size_t nb = skeleton->getNumBodyNodes();
  for (size_t i = 0; i < nb; ++i) {
    const std::string& n = skeleton->getBodyNode(i)->getName();
    impl_->frame_index.emplace(n, static_cast<int>(i));
    impl_->frame_names.push_back(n);
  }

  // Movable joints of the URDF, and the configured order.
  std::vector<std::string> movable;
  for (size_t i = 0; i < skeleton->getNumJoints(); ++i) {
    const auto* j = skeleton->getJoint(i);
    if (j->getNumDofs() == 1) movable.push_back(j->getName());
  }
  std::set<std::string> seen;
  for (const auto& jn : settings.joints) {
    if (!seen.insert(jn).second) {
      throw UnknownNameError("joint", jn, "joint '" + jn + "' is listed twice");
    }
    const auto* j = skeleton->getJoint(jn);
    if (j == nullptr) {
      throw UnknownNameError("joint", jn,
                             "no joint '" + jn + "' in '" + settings.urdf_path + "' (closest: '" +
                                 closestName(jn, movable) + "')");
    }
    if (j->getNumDofs() != 1) {
      throw UnknownNameError("joint", jn, "joint '" + jn + "' in '" + settings.urdf_path +
                                              "' is not movable (it has " + std::to_string(j->getNumDofs()) +
                                              " degrees of freedom; expected 1)");
    }
  }
  for (const auto& m : movable) {
    if (seen.count(m) == 0) {
      throw UnknownNameError("joint", m,
                             "movable joint '" + m + "' of '" + settings.urdf_path +
                                 "' is missing from the joint list (expected all " + std::to_string(movable.size()) +
                                 " movable joints, got " + std::to_string(settings.joints.size()) + ")");
    }
  }
  for (const auto& [jn, ov] : settings.limit_overrides) {
    if (seen.count(jn) == 0) {
      throw UnknownNameError("joint", jn,
                             "limit override for unknown joint '" + jn + "' (closest: '" +
                                 closestName(jn, settings.joints) + "')");
    }
  }
  joint_names_ = settings.joints;
  nj_ = static_cast<int>(joint_names_.size());
  std::unordered_map<std::string, int> joint_index;
  for (int i = 0; i < nj_; ++i) joint_index.emplace(joint_names_[i], i);

  // Limits.
  const double inf = std::numeric_limits<double>::infinity();
  limits_.lower.resize(nj_);
  limits_.upper.resize(nj_);
  limits_.velocity.resize(nj_);
  limits_.effort.resize(nj_);
  impl_->dart_dof_of_joint.resize(nj_);
  for (int i = 0; i < nj_; ++i) {
    const auto* dof = skeleton->getJoint(joint_names_[i])->getDof(0);
    impl_->dart_dof_of_joint[i] = static_cast<int>(dof->getIndexInSkeleton());
    auto unplaceholder = [&](double v) { return std::abs(v) >= settings.placeholder_limit ? inf : std::abs(v); };
    limits_.lower[i] = dof->getPositionLowerLimit();
    limits_.upper[i] = dof->getPositionUpperLimit();
    limits_.velocity[i] = unplaceholder(dof->getVelocityUpperLimit());
    limits_.effort[i] = unplaceholder(dof->getForceUpperLimit());
    if (auto it = settings.limit_overrides.find(joint_names_[i]); it != settings.limit_overrides.end()) {
      const auto& ov = it->second;
      if (ov.lower) limits_.lower[i] = *ov.lower;
      if (ov.upper) limits_.upper[i] = *ov.upper;
      if (ov.velocity) limits_.velocity[i] = *ov.velocity;
      if (ov.effort) limits_.effort[i] = *ov.effort;
    }
    if (!(limits_.lower[i] <= limits_.upper[i])) {
      throw ModelError("joint '" + joint_names_[i] + "': lower position limit " + std::to_string(limits_.lower[i]) +
                       " rad is above the upper limit " + std::to_string(limits_.upper[i]) + " rad");
    }
  }

  // Flatten the tree: one segment per movable joint, fixed joints folded into constant offsets.
  std::vector<int> segment_of_node(nb, -1);
  std::vector<Eigen::Isometry3d> segment_T_node(nb, Eigen::Isometry3d::Identity());
  tree_.parent.push_back(-1);
  tree_.joint.push_back(-1);
  tree_.parent_T_joint.push_back(Eigen::Isometry3d::Identity());
  tree_.axis.push_back(Eigen::Vector3d::Zero());
  for (size_t i = 0; i < nb; ++i) {
    const auto* bn = skeleton->getBodyNode(i);
    const auto* joint = bn->getParentJoint();
    const auto* parent = bn->getParentBodyNode();
    if (parent == nullptr) {
      if (i != 0) throw ModelError("'" + settings.urdf_path + "': more than one root body");
      segment_of_node[i] = 0;
      continue;
    }
    const size_t pi = parent->getIndexInSkeleton();
    if (segment_of_node[pi] < 0) throw ModelError("internal: DART body order is not topological");
    const Eigen::Isometry3d parent_to_joint = segment_T_node[pi] * joint->getTransformFromParentBodyNode();
    if (joint->getNumDofs() == 0) {
      segment_of_node[i] = segment_of_node[pi];
      segment_T_node[i] = parent_to_joint * joint->getTransformFromChildBodyNode().inverse();
      continue;
    }
    const auto* revolute = dynamic_cast<const dart::dynamics::RevoluteJoint*>(joint);
    if (revolute == nullptr) {
      throw ModelError("'" + settings.urdf_path + "': joint '" + joint->getName() + "' of type " +
                       joint->getType() + " is not supported (revolute, continuous, fixed)");
    }
    const int s = static_cast<int>(tree_.parent.size());
    tree_.parent.push_back(segment_of_node[pi]);
    tree_.joint.push_back(joint_index.at(joint->getName()));
    tree_.parent_T_joint.push_back(parent_to_joint);
    tree_.axis.push_back(revolute->getAxis().normalized());
    segment_of_node[i] = s;
    segment_T_node[i] = joint->getTransformFromChildBodyNode().inverse();
  }
  const size_t ns = tree_.parent.size();
  tree_.mass.assign(ns, 0.0);
  std::vector<Eigen::Vector3d> mc(ns, Eigen::Vector3d::Zero());
  total_mass_ = 0.0;
  for (size_t i = 0; i < nb; ++i) {
    const auto* bn = skeleton->getBodyNode(i);
    const double m = bn->getMass();
    if (m <= 10.0 * m0) continue;  // a frame link: massless in the URDF
    const int s = segment_of_node[i];
    tree_.mass[s] += m;
    mc[s] += m * (segment_T_node[i] * bn->getLocalCOM());
    total_mass_ += m;
  }
  tree_.com.resize(ns);
  for (size_t s = 0; s < ns; ++s) {
    tree_.com[s] = tree_.mass[s] > 0.0 ? Eigen::Vector3d(mc[s] / tree_.mass[s]) : Eigen::Vector3d::Zero();
  }
  tree_.frame_segment = segment_of_node;
  tree_.segment_T_frame = segment_T_node;
  if (!(total_mass_ > 0.0)) throw ModelError("'" + settings.urdf_path + "': the robot has no mass");
}

RobotModel::~RobotModel() = default;
RobotModel::RobotModel(RobotModel&&) noexcept = default;
RobotModel& RobotModel::operator=(RobotModel&&) noexcept = default;

const std::string& RobotModel::baseLink() const noexcept { return impl_->base_link; }

int RobotModel::jointIndex(std::string_view name) const {
  for (int i = 0; i < nj_; ++i) {
    if (joint_names_[i] == name) return i;
  }
  throw UnknownNameError("joint", std::string(name),
                         "no joint '" + std::string(name) + "' in robot '" + name_ + "' (closest: '" +
                             closestName(name, joint_names_) + "')");
}

int RobotModel::numFrames() const noexcept { return static_cast<int>(impl_->frame_names.size()); }

bool RobotModel::hasFrame(std::string_view name) const noexcept {
  return impl_->frame_index.count(std::string(name)) != 0;
}

FrameId RobotModel::frameId(std::string_view name) const {
  auto it = impl_->frame_index.find(std::string(name));
  if (it == impl_->frame_index.end()) {
    throw UnknownNameError("frame", std::string(name),
                           "no frame (link) '" + std::string(name) + "' in '" + urdf_path_ + "' (closest: '" +
                               closestName(name, impl_->frame_names) + "')");
  }
  return it->second;
}

const std::string& RobotModel::frameName(FrameId id) const { return impl_->frame_names.at(id); }

Eigen::VectorXd RobotModel::zeroConfiguration() const {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(nq());
  q[6] = 1.0;  // quaternion w
  return q;
}

Eigen::VectorXd RobotModel::neutralConfiguration() const {
  Eigen::VectorXd q = zeroConfiguration();
  for (int i = 0; i < nj_; ++i) {
    const double lo = limits_.lower[i];
    const double hi = limits_.upper[i];
    if (0.0 < lo || 0.0 > hi) q[7 + i] = 0.5 * (lo + hi);  // DART's rule for an out-of-range zero
  }
  return q;
}

KinematicsData RobotModel::createData() const { return KinematicsData(*this); }

void RobotModel::integrate(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v,
                           double dt, Eigen::Ref<Eigen::VectorXd> q_out) const noexcept {
  q_out.head<3>() = q.head<3>() + dt * v.head<3>();
  const Eigen::Quaterniond q0(q[6], q[3], q[4], q[5]);
  const Eigen::Vector3d w = dt * v.segment<3>(3);
  const double angle = w.norm();
  Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
  if (angle > 0.0) dq = Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle));
  Eigen::Quaterniond q1 = dq * q0;
  q1.normalize();
  q_out.segment<4>(3) = q1.coeffs();
  q_out.tail(nj_) = q.tail(nj_) + dt * v.tail(nj_);
}

void RobotModel::difference(const Eigen::Ref<const Eigen::VectorXd>& q0, const Eigen::Ref<const Eigen::VectorXd>& q1,
                            Eigen::Ref<Eigen::VectorXd> v_out) const noexcept {
  v_out.head<3>() = q1.head<3>() - q0.head<3>();
  const Eigen::Quaterniond a(q0[6], q0[3], q0[4], q0[5]);
  const Eigen::Quaterniond b(q1[6], q1[3], q1[4], q1[5]);
  const Eigen::AngleAxisd aa(b.normalized() * a.normalized().conjugate());
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > M_PI) {
    angle -= 2.0 * M_PI;
  }
  v_out.segment<3>(3) = angle * axis;
  v_out.tail(nj_) = q1.tail(nj_) - q0.tail(nj_);
}

// ---------------------------------------------------------------------------------------------------------------
// KinematicsData

KinematicsData::KinematicsData(const RobotModel& model) {
  const size_t ns = model.tree().parent.size();
  world_T_segment_.assign(ns, Eigen::Isometry3d::Identity());
  axis_world_.assign(ns, Eigen::Vector3d::Zero());
  subtree_mc_.assign(ns, Eigen::Vector3d::Zero());
  subtree_mass_.assign(ns, 0.0);
}

void KinematicsData::update(const RobotModel& model, const Eigen::Ref<const Eigen::VectorXd>& q,
                            const Eigen::Ref<const Eigen::VectorXd>& v) noexcept {
  const auto& t = model.tree();
  const size_t ns = t.parent.size();
  Eigen::Quaterniond quat(q[6], q[3], q[4], q[5]);
  const double qn = quat.norm();
  if (qn > 0.0 && std::isfinite(qn)) {
    quat.coeffs() /= qn;
  } else {
    quat = Eigen::Quaterniond::Identity();
  }
  world_T_segment_[0].linear() = quat.toRotationMatrix();
  world_T_segment_[0].translation() = q.head<3>();
  for (size_t s = 1; s < ns; ++s) {
    const Eigen::Isometry3d& parent = world_T_segment_[t.parent[s]];
    const Eigen::Matrix3d r_joint = parent.linear() * t.parent_T_joint[s].linear();
    Eigen::Isometry3d& out = world_T_segment_[s];
    out.translation().noalias() = parent.linear() * t.parent_T_joint[s].translation();
    out.translation() += parent.translation();
    out.linear().noalias() = r_joint * Eigen::AngleAxisd(q[7 + t.joint[s]], t.axis[s]).toRotationMatrix();
    axis_world_[s].noalias() = r_joint * t.axis[s];
  }
  for (size_t s = 0; s < ns; ++s) {
    subtree_mass_[s] = t.mass[s];
    subtree_mc_[s].noalias() = t.mass[s] * (world_T_segment_[s] * t.com[s]);
  }
  for (size_t s = ns - 1; s >= 1; --s) {
    subtree_mass_[t.parent[s]] += subtree_mass_[s];
    subtree_mc_[t.parent[s]] += subtree_mc_[s];
  }
  const double total = subtree_mass_[0];
  com_ = subtree_mc_[0] / total;

  const Eigen::Vector3d& p_base = world_T_segment_[0].translation();
  com_velocity_ = v.head<3>() + v.segment<3>(3).cross(com_ - p_base);
  for (size_t s = 1; s < ns; ++s) {
    const Eigen::Vector3d lever = (subtree_mc_[s] - subtree_mass_[s] * world_T_segment_[s].translation()) / total;
    com_velocity_ += v[6 + t.joint[s]] * axis_world_[s].cross(lever);
  }
}

Eigen::Isometry3d KinematicsData::framePose(const RobotModel& model, FrameId frame) const noexcept {
  const auto& t = model.tree();
  return world_T_segment_[t.frame_segment[frame]] * t.segment_T_frame[frame];
}

void KinematicsData::frameJacobian(const RobotModel& model, FrameId frame, Eigen::Ref<Eigen::MatrixXd> J) const noexcept {
  const auto& t = model.tree();
  const Eigen::Vector3d x = framePose(model, frame).translation();
  const Eigen::Vector3d& p_base = world_T_segment_[0].translation();
  J.setZero();
  J.block<3, 3>(0, 0).setIdentity();
  J.block<3, 3>(0, 3) = -skew(x - p_base);
  J.block<3, 3>(3, 3).setIdentity();
  for (int s = t.frame_segment[frame]; s > 0; s = t.parent[s]) {
    const int col = 6 + t.joint[s];
    J.col(col).head<3>() = axis_world_[s].cross(x - world_T_segment_[s].translation());
    J.col(col).tail<3>() = axis_world_[s];
  }
}

void KinematicsData::comJacobian(const RobotModel& model, Eigen::Ref<Eigen::MatrixXd> J) const noexcept {
  const auto& t = model.tree();
  const double total = subtree_mass_[0];
  J.setZero();
  J.block<3, 3>(0, 0).setIdentity();
  J.block<3, 3>(0, 3) = -skew(com_ - world_T_segment_[0].translation());
  for (size_t s = 1; s < t.parent.size(); ++s) {
    const Eigen::Vector3d lever = (subtree_mc_[s] - subtree_mass_[s] * world_T_segment_[s].translation()) / total;
    J.col(6 + t.joint[s]) = axis_world_[s].cross(lever);
  }
}

}  // namespace locoman::model
