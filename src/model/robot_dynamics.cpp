#include "locoman/model/robot_dynamics.hpp"

#include <dart/dynamics/DegreeOfFreedom.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/Skeleton.hpp>

#include "model/robot_model_impl.hpp"

namespace locoman::model {

struct RobotDynamics::Impl {
  const RobotModel* model = nullptr;
  dart::dynamics::SkeletonPtr skeleton;
  Eigen::MatrixXd T;        // v_dart = T v  (orthogonal)
  Eigen::VectorXd e;        // DART acceleration offset: a_dart = T a + e
  Eigen::VectorXd v;
  Eigen::MatrixXd M;
  Eigen::VectorXd h;
  Eigen::VectorXd g;
  Eigen::VectorXd q_dart, v_dart, tmp;
};

RobotDynamics::RobotDynamics(const RobotModel& model) : impl_(std::make_unique<Impl>()) {
  auto& d = *impl_;
  d.model = &model;
  d.skeleton = model.impl().skeleton->cloneSkeleton();
  // Rigid-body dynamics only: the URDF's joint damping (and any spring or Coulomb friction) is a property of the
  // actuators, which the simulator models; DART would otherwise add it inside forward dynamics but not in h.
  for (size_t i = 0; i < d.skeleton->getNumDofs(); ++i) {
    auto* dof = d.skeleton->getDof(i);
    dof->setDampingCoefficient(0.0);
    dof->setSpringStiffness(0.0);
    dof->setCoulombFriction(0.0);
  }
  const int nv = model.nv();
  d.T = Eigen::MatrixXd::Zero(nv, nv);
  d.e = Eigen::VectorXd::Zero(nv);
  d.v = Eigen::VectorXd::Zero(nv);
  d.q_dart = Eigen::VectorXd::Zero(nv);
  d.v_dart = Eigen::VectorXd::Zero(nv);
  d.tmp = Eigen::VectorXd::Zero(nv);
  setState(model.neutralConfiguration(), Eigen::VectorXd::Zero(nv));
}

RobotDynamics::~RobotDynamics() = default;
RobotDynamics::RobotDynamics(RobotDynamics&&) noexcept = default;
RobotDynamics& RobotDynamics::operator=(RobotDynamics&&) noexcept = default;

void RobotDynamics::setState(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v) {
  auto& d = *impl_;
  const RobotModel& m = *d.model;
  const auto& dofs = m.impl().dart_dof_of_joint;
  Eigen::Isometry3d world_T_base = Eigen::Isometry3d::Identity();
  world_T_base.linear() = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix();
  world_T_base.translation() = q.head<3>();
  const Eigen::Matrix3d Rt = world_T_base.linear().transpose();
  d.q_dart.head<6>() = dart::dynamics::FreeJoint::convertToPositions(world_T_base);
  d.T.setZero();
  d.T.block<3, 3>(0, 3) = Rt;  // DART: [angular; linear] in the body frame
  d.T.block<3, 3>(3, 0) = Rt;
  for (int j = 0; j < m.nj(); ++j) {
    d.q_dart[dofs[j]] = q[7 + j];
    d.T(dofs[j], 6 + j) = 1.0;
  }
  d.v = v;
  d.v_dart.noalias() = d.T * v;
  d.e.setZero();
  d.e.segment<3>(3) = -Rt * v.segment<3>(3).cross(v.head<3>());
  d.skeleton->setPositions(d.q_dart);
  d.skeleton->setVelocities(d.v_dart);
}

const Eigen::MatrixXd& RobotDynamics::massMatrix() {
  auto& d = *impl_;
  d.M.noalias() = d.T.transpose() * d.skeleton->getMassMatrix() * d.T;
  return d.M;
}

const Eigen::VectorXd& RobotDynamics::biasForces() {
  auto& d = *impl_;
  d.tmp = d.skeleton->getCoriolisAndGravityForces();
  d.tmp.noalias() += d.skeleton->getMassMatrix() * d.e;
  d.h.noalias() = d.T.transpose() * d.tmp;
  return d.h;
}

const Eigen::VectorXd& RobotDynamics::gravityForces() {
  auto& d = *impl_;
  d.g.noalias() = d.T.transpose() * d.skeleton->getGravityForces();
  return d.g;
}

void RobotDynamics::forwardDynamics(const Eigen::Ref<const Eigen::VectorXd>& tau, Eigen::Ref<Eigen::VectorXd> vdot) {
  auto& d = *impl_;
  d.tmp.noalias() = d.T * tau;  // T orthogonal: tau_dart = T^-T tau = T tau
  d.skeleton->setForces(d.tmp);
  d.skeleton->computeForwardDynamics();
  d.tmp = d.skeleton->getAccelerations() - d.e;
  vdot.noalias() = d.T.transpose() * d.tmp;
  d.skeleton->resetCommands();
}

double RobotDynamics::kineticEnergy() const { return impl_->skeleton->computeKineticEnergy(); }

Eigen::Vector3d RobotDynamics::gravity() const { return impl_->skeleton->getGravity(); }

}  // namespace locoman::model
