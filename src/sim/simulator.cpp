#include "locoman/sim/simulator.hpp"

#include <dart/collision/CollisionGroup.hpp>
#include <dart/collision/CollisionObject.hpp>
#include <dart/collision/fcl/FCLCollisionDetector.hpp>
#include <dart/constraint/ConstraintSolver.hpp>
#include <dart/constraint/JointConstraint.hpp>
#include <dart/constraint/WeldJointConstraint.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/CapsuleShape.hpp>
#include <dart/dynamics/CylinderShape.hpp>
#include <dart/dynamics/EllipsoidShape.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/RevoluteJoint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <dart/dynamics/SphereShape.hpp>
#include <dart/dynamics/WeldJoint.hpp>
#include <dart/simulation/World.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "../model/robot_model_impl.hpp"

namespace locoman::sim {

namespace dd = dart::dynamics;

void SimulatorSettings::validate() const {
  auto positive = [](double value, const char* what) {
    if (!(value > 0.0) || !std::isfinite(value)) {
      throw std::invalid_argument(std::string("sim: ") + what + " must be positive and finite, got " +
                                  std::to_string(value));
    }
  };
  positive(time_step, "time_step");
  positive(gravity, "gravity");
  positive(friction, "friction");
  positive(contact_force_threshold, "contact_force_threshold");
  positive(default_effort_limit, "default_effort_limit");
  positive(default_velocity_limit, "default_velocity_limit");
  if (servo != "contact_chains" && servo != "foot_chains" && servo != "all" && servo != "implicit_pd" &&
      servo != "bounded") {
    throw std::invalid_argument("sim: servo must be contact_chains, foot_chains, all, implicit_pd or bounded, got '" +
                                servo + "'");
  }
  if (servo == "bounded" && !servo_saturation) {
    throw std::invalid_argument("sim: servo 'bounded' needs servo_saturation: true (every joint's effort bounded)");
  }
  positive(servo_position_gain, "servo_position_gain");
  if (!(servo_encoder_resolution >= 0.0 && servo_encoder_resolution <= 0.1)) {
    throw std::invalid_argument("sim: servo_encoder_resolution must be in [0, 0.1] rad, got " +
                                std::to_string(servo_encoder_resolution));
  }
  if (!(servo_velocity_lag >= 0.0 && servo_velocity_lag <= 1.0)) {
    throw std::invalid_argument("sim: servo_velocity_lag must be in [0, 1] s, got " +
                                std::to_string(servo_velocity_lag));
  }
  if (!(servo_constraint_mixing >= 1e-9 && servo_constraint_mixing <= 1.0)) {
    throw std::invalid_argument("sim: servo_constraint_mixing must be in [1e-9, 1], got " +
                                std::to_string(servo_constraint_mixing));
  }
  if (servo_position_gain * time_step > 1.0) {
    throw std::invalid_argument("sim: servo_position_gain * time_step must be at most 1 (the servo error shrinks by "
                                "1 - gain * time_step per step), got " + std::to_string(servo_position_gain) +
                                " * " + std::to_string(time_step));
  }
  if (!(servo_engage_height >= 0.0 && servo_engage_height <= 0.1)) {
    throw std::invalid_argument("sim: servo_engage_height must be in [0, 0.1] m, got " +
                                std::to_string(servo_engage_height));
  }
  positive(servo_full_effort_error, "servo_full_effort_error");
  positive(servo_time_constant, "servo_time_constant");
  if (!(joint_damping >= 0.0)) throw std::invalid_argument("sim: joint_damping must be >= 0");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const SceneBox& o = objects[i];
    const std::string where = "sim: objects[" + std::to_string(i) + "] ('" + o.name + "'): ";
    if (o.name.empty()) throw std::invalid_argument(where + "needs a name");
    if (!(o.size.minCoeff() > 0.0) || !o.size.allFinite()) {
      throw std::invalid_argument(where + "size must be positive and finite");
    }
    if (!(o.mass >= 0.0) || !std::isfinite(o.mass)) throw std::invalid_argument(where + "mass must be >= 0 kg");
    if (!(o.friction > 0.0) || !std::isfinite(o.friction)) throw std::invalid_argument(where + "friction must be > 0");
    if (!o.world_T_box.matrix().allFinite()) throw std::invalid_argument(where + "pose must be finite");
    for (std::size_t j = 0; j < i; ++j) {
      if (objects[j].name == o.name) throw std::invalid_argument(where + "the name is used twice");
    }
  }
  for (std::size_t i = 0; i < contact_spheres.size(); ++i) {
    const ContactSphere& c = contact_spheres[i];
    const std::string where = "sim: contact_spheres[" + std::to_string(i) + "] ('" + c.link + "'): ";
    if (c.link.empty()) throw std::invalid_argument(where + "needs a link");
    if (!(c.radius > 0.0) || !std::isfinite(c.radius) || !c.centre.allFinite()) {
      throw std::invalid_argument(where + "radius must be > 0 m and the centre finite");
    }
  }
  if (grasp_links.size() > 30) throw std::invalid_argument("sim: at most 30 grasp_links");
  if (!(grasp_friction >= 0.0) || !std::isfinite(grasp_friction)) {
    throw std::invalid_argument("sim: grasp_friction must be >= 0, got " + std::to_string(grasp_friction));
  }
  if (!(mismatch.link_mass_spread >= 0.0 && mismatch.link_mass_spread <= 0.5)) {
    throw std::invalid_argument("sim: mismatch.link_mass_spread must be in [0, 0.5], got " +
                                std::to_string(mismatch.link_mass_spread));
  }
  if (!(mismatch.link_com_spread >= 0.0 && mismatch.link_com_spread <= 0.5)) {
    throw std::invalid_argument("sim: mismatch.link_com_spread must be in [0, 0.5], got " +
                                std::to_string(mismatch.link_com_spread));
  }
  if (!(joint_friction >= 0.0) || !std::isfinite(joint_friction)) {
    throw std::invalid_argument("sim: joint_friction must be >= 0 N m and finite, got " +
                                std::to_string(joint_friction));
  }
  for (std::size_t i = 0; i < pushes.size(); ++i) {
    const Push& p = pushes[i];
    if (!(p.start >= 0.0) || !std::isfinite(p.start) || !(p.duration > 0.0) || !std::isfinite(p.duration) ||
        !p.force.allFinite()) {
      throw std::invalid_argument("sim: pushes[" + std::to_string(i) +
                                  "]: expected a start >= 0 s, a duration > 0 s and a finite force, got start " +
                                  std::to_string(p.start) + " s, duration " + std::to_string(p.duration) + " s");
    }
  }
  if (!mismatch.com_offset.allFinite() || mismatch.com_offset.cwiseAbs().maxCoeff() > 0.05) {
    throw std::invalid_argument("sim: mismatch.com_offset must be finite with components in [-0.05, 0.05] m");
  }
  if (!(grasp_effort_scale > 0.0 && grasp_effort_scale <= 1.0)) {
    throw std::invalid_argument("sim: grasp_effort_scale must be in (0, 1], got " + std::to_string(grasp_effort_scale));
  }
}

Push parsePush(const std::string& text) {
  auto fail = [&](const std::string& why) {
    return std::invalid_argument("push '" + text + "': " + why +
                                 "; expected T:FX,FY,FZ:D (start s >= 0, force N in the world frame, duration s > 0)");
  };
  const std::size_t a = text.find(':');
  const std::size_t b = a == std::string::npos ? a : text.find(':', a + 1);
  if (b == std::string::npos || text.find(':', b + 1) != std::string::npos) throw fail("not three ':'-separated fields");
  auto number = [&](const std::string& field, const char* what) {
    std::size_t used = 0;
    double value = 0.0;
    try {
      value = std::stod(field, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (field.empty() || used != field.size() || !std::isfinite(value)) {
      throw fail(std::string(what) + " '" + field + "' is not a finite number");
    }
    return value;
  };
  Push p;
  p.start = number(text.substr(0, a), "the start");
  const std::string force = text.substr(a + 1, b - a - 1);
  std::size_t from = 0;
  for (int k = 0; k < 3; ++k) {
    const std::size_t comma = force.find(',', from);
    if ((k < 2) != (comma != std::string::npos)) throw fail("the force needs three ','-separated components");
    p.force[k] = number(force.substr(from, k < 2 ? comma - from : std::string::npos), "a force component");
    from = comma + 1;
  }
  p.duration = number(text.substr(b + 1), "the duration");
  if (p.start < 0.0) throw fail("the start is negative");
  if (!(p.duration > 0.0)) throw fail("the duration must be positive");
  return p;
}

namespace {

// An overloaded joint (a bounded constraint servo) is velocity-driven again below this share of its effort limit.
constexpr double kReleaseRatio = 0.9;
// s: a foot's chain opens (its joints velocity-driven) once the foot has been without contact this long.
constexpr double kOpenAfter = 0.005;

// The lowest world z (m) of a shape: exact for boxes, spheres, cylinders, capsules and ellipsoids (their local
// frames are centred, cylinders and capsules along z); other shapes by their local bounding box.
double lowestPoint(const dd::ShapeNode& sn) noexcept {
  const Eigen::Isometry3d& T = sn.getWorldTransform();
  const Eigen::RowVector3d up = T.linear().row(2);  // world z of the shape's axes
  const dd::Shape* shape = sn.getShape().get();
  const double z = T.translation().z();
  if (const auto* box = dynamic_cast<const dd::BoxShape*>(shape)) {
    return z - 0.5 * up.cwiseAbs().dot(box->getSize().transpose());
  }
  if (const auto* sphere = dynamic_cast<const dd::SphereShape*>(shape)) return z - sphere->getRadius();
  if (const auto* cyl = dynamic_cast<const dd::CylinderShape*>(shape)) {
    const double c = std::abs(up.z());
    return z - 0.5 * cyl->getHeight() * c - cyl->getRadius() * std::sqrt(std::max(0.0, 1.0 - c * c));
  }
  if (const auto* cap = dynamic_cast<const dd::CapsuleShape*>(shape)) {
    return z - 0.5 * cap->getHeight() * std::abs(up.z()) - cap->getRadius();
  }
  if (const auto* ell = dynamic_cast<const dd::EllipsoidShape*>(shape)) {
    return z - 0.5 * up.cwiseProduct(ell->getDiameters().transpose()).norm();
  }
  const dart::math::BoundingBox& bb = shape->getBoundingBox();
  const Eigen::Vector3d centre = 0.5 * (bb.getMin() + bb.getMax());
  const Eigen::Vector3d half = 0.5 * (bb.getMax() - bb.getMin());
  return z + up.dot(centre) - up.cwiseAbs().dot(half);
}

}  // namespace

struct Simulator::Impl {
  const model::RobotModel& model;
  SimulatorSettings s;
  dart::simulation::WorldPtr world;
  dd::SkeletonPtr robot, ground;
  dd::FreeJoint* root = nullptr;
  std::vector<dd::Joint*> joints;  // configuration order
  std::vector<std::size_t> dof;    // configuration order -> DART DOF of the merged skeleton
  // Every URDF link: the merged body it belongs to and its pose in it.
  std::unordered_map<std::string, std::pair<dd::BodyNode*, Eigen::Isometry3d>> links;
  dd::BodyNode* foot_body[2] = {nullptr, nullptr};
  std::vector<dd::SkeletonPtr> objects;  // settings.objects order
  std::vector<dd::BodyNode*> grasp_body;  // settings.grasp_links order: the merged bodies
  std::vector<bool> grasp_touch;         // a contact with an object in the last step
  std::vector<int> grasp_object;         // the object touched in the last step (-1: none)
  std::shared_ptr<dart::constraint::WeldJointConstraint> weld;  // grasp_weld: the object held by the first link
  int weld_object = -1;
  double weld_release_time = 0.0;  // s the second grasp link has been off the welded object
  std::vector<double> grasp_untouched;   // s since the last one
  Eigen::VectorXd command, effort, vmax, efforts;
  std::vector<double> urdf_damping;
  std::vector<bool> saturated;
  std::vector<JointDrive> drive;        // configuration order: how each joint is driven in the next step
  // configuration order: bit 0/1, on the chain of the left/right foot; bit 2 + k, on the chain of grasp link k.
  std::vector<std::uint32_t> chain_of;
  std::vector<bool> overloaded;         // a velocity-driven joint that needed more than its effort limit
  std::vector<bool> implicit_pd;        // settings.implicit_pd_joints
  enum class Mode { kContactChains, kFootChains, kAll, kImplicitPd, kBounded } servo_mode = Mode::kContactChains;
  bool foot_touch[2] = {false, false};  // a contact point on the foot in the last step
  double untouched[2] = {0.0, 0.0};     // s since the foot's last contact point
  Eigen::VectorXd v_servo;  // constraint servos: the lagged velocity command
  Eigen::VectorXd q_ref, kp, kd;  // servo reference (rad) and gains (N m/rad, N m s/rad)
  ContactState contacts;
  Disturbances disturbances;
  std::vector<bool> push_begun;  // settings.pushes order
  // The constraint solver collides the feet with the ground; the other links' shapes are only checked against
  // the ground plane (a touch is a fall): their lowest points, from the shape's geometry.
  std::vector<const dd::ShapeNode*> other_shapes;
  std::vector<const dd::ShapeNode*> foot_shapes[2];
  Impl(const model::RobotModel& m, const SimulatorSettings& settings) : model(m), s(settings) {}
  void build();
  void updateContacts() noexcept;
  void setDrive(std::size_t i, JointDrive mode, double bound_scale = 1.0) noexcept;
  std::vector<double> drive_scale;  // configuration order: the effort-bound scale the drive was set with
  JointDrive wantedDrive(std::size_t i, bool chain_closed) const noexcept;
};

// A joint changes drive: constraint servo (no spring or damper in DART; the velocity command's lag starts from the
// joint's velocity, so the command is continuous), velocity-driven (DART's kinematic VELOCITY actuator, likewise)
// or implicit PD (spring at the reference, damper).
void Simulator::Impl::setDrive(std::size_t i, JointDrive mode, double bound_scale) noexcept {
  const int j = static_cast<int>(i);
  dd::Joint* joint = joints[i];
  drive[i] = mode;
  drive_scale[i] = bound_scale;
  saturated[i] = false;
  const bool pd = mode == JointDrive::kImplicitPd;
  joint->setActuatorType(pd ? dd::Joint::FORCE
                            : mode == JointDrive::kConstraintServo ? dd::Joint::SERVO : dd::Joint::VELOCITY);
  const double bound =
      pd || s.servo_saturation ? bound_scale * effort[j] : std::numeric_limits<double>::infinity();
  joint->setForceLowerLimit(0, -bound);
  joint->setForceUpperLimit(0, bound);
  joint->setSpringStiffness(0, pd ? kp[j] : 0.0);
  joint->setDampingCoefficient(0, (pd ? kd[j] : 0.0) + urdf_damping[i]);
  joint->setRestPosition(0, q_ref[j]);
  joint->setCommand(0, 0.0);
  if (!pd) v_servo[j] = robot->getVelocity(dof[i]);
}

// The drive a joint should have: with "contact_chains", a joint of a foot's chain is a constraint servo while the
// chain is closed by the ground, every other joint velocity-driven but those of implicit_pd_joints; "foot_chains"
// keeps the chains' joints constraint servos. A velocity-driven joint that needed more than its effort limit is a
// bounded constraint servo until it needs less than kReleaseRatio of the limit again.
JointDrive Simulator::Impl::wantedDrive(std::size_t i, bool chain_closed) const noexcept {
  if (servo_mode == Mode::kAll) return JointDrive::kConstraintServo;
  if (servo_mode == Mode::kBounded) {
    // The feet's chains always constraint servos, a grasp chain while an object closes it; every other joint
    // implicit PD saturated at its effort limit: no joint's torque exceeds its limit (but at a joint stop).
    return (chain_of[i] & 3u) != 0u || chain_closed ? JointDrive::kConstraintServo : JointDrive::kImplicitPd;
  }
  if (servo_mode == Mode::kImplicitPd || implicit_pd[i]) return JointDrive::kImplicitPd;
  const bool servo = chain_of[i] != 0 && (servo_mode == Mode::kFootChains || chain_closed);
  return servo || overloaded[i] ? JointDrive::kConstraintServo : JointDrive::kVelocity;
}

void Simulator::Impl::build() {
  const dd::SkeletonPtr& full = model.impl().skeleton;
  robot = dd::Skeleton::create(model.name());
  const std::size_t nb = full->getNumBodyNodes();
  std::vector<dd::BodyNode*> seg(nb, nullptr);
  std::vector<Eigen::Isometry3d> seg_T_body(nb, Eigen::Isometry3d::Identity());
  for (std::size_t i = 0; i < nb; ++i) {
    dd::BodyNode* b = full->getBodyNode(i);
    dd::Joint* j = b->getParentJoint();
    dd::BodyNode* parent = b->getParentBodyNode();
    if (parent == nullptr) {
      dd::FreeJoint::Properties jp;
      jp.mName = j->getName();
      dd::BodyNode::Properties bp;
      bp.mName = b->getName();
      seg[i] = robot->createJointAndBodyNodePair<dd::FreeJoint>(nullptr, jp, bp).second;
      continue;
    }
    const std::size_t p = parent->getIndexInSkeleton();
    if (j->getNumDofs() == 0) {
      seg[i] = seg[p];
      seg_T_body[i] = seg_T_body[p] * j->getTransformFromParentBodyNode() *
                      j->getTransformFromChildBodyNode().inverse();
      continue;
    }
    auto* rj = dynamic_cast<dd::RevoluteJoint*>(j);
    if (rj == nullptr) {
      throw std::runtime_error("sim: joint '" + j->getName() + "' is a " + j->getType() +
                               "; only revolute and fixed joints are supported");
    }
    dd::RevoluteJoint::Properties jp = rj->getRevoluteJointProperties();
    jp.mT_ParentBodyToJoint = seg_T_body[p] * jp.mT_ParentBodyToJoint;
    dd::BodyNode::Properties bp;
    bp.mName = b->getName();
    seg[i] = robot->createJointAndBodyNodePair<dd::RevoluteJoint>(seg[p], jp, bp).second;
  }
  // Inertias: every body's mass, CoM and rotational inertia expressed in its segment, summed exactly.
  struct Acc {
    double m = 0.0;
    Eigen::Vector3d mc = Eigen::Vector3d::Zero();
  };
  std::unordered_map<dd::BodyNode*, Acc> acc;
  for (std::size_t i = 0; i < nb; ++i) {
    const dd::BodyNode* b = full->getBodyNode(i);
    Acc& a = acc[seg[i]];
    a.m += b->getMass();
    a.mc += b->getMass() * (seg_T_body[i] * b->getLocalCOM());
  }
  std::unordered_map<dd::BodyNode*, Eigen::Matrix3d> inertia;
  for (std::size_t i = 0; i < nb; ++i) {
    const dd::BodyNode* b = full->getBodyNode(i);
    const Acc& a = acc[seg[i]];
    const Eigen::Vector3d com = a.mc / a.m;
    const Eigen::Matrix3d R = seg_T_body[i].linear();
    const Eigen::Vector3d d = seg_T_body[i] * b->getLocalCOM() - com;
    const Eigen::Matrix3d I = R * b->getInertia().getMoment() * R.transpose() +
                              b->getMass() * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    auto it = inertia.find(seg[i]);
    if (it == inertia.end()) {
      inertia.emplace(seg[i], I);
    } else {
      it->second += I;
    }
  }
  // The model mismatch (none by default), over the segments in the URDF's order.
  std::mt19937 rng(s.mismatch.seed);
  std::uniform_real_distribution<double> spread(-s.mismatch.link_mass_spread, s.mismatch.link_mass_spread);
  std::vector<dd::BodyNode*> segments;
  for (std::size_t i = 0; i < nb; ++i) {
    if (std::find(segments.begin(), segments.end(), seg[i]) == segments.end()) segments.push_back(seg[i]);
  }
  for (dd::BodyNode* body : segments) {
    const Acc& a = acc[body];
    double scale = 1.0;
    if (s.mismatch.link_mass_spread > 0.0) scale += spread(rng);
    Eigen::Vector3d com = a.mc / a.m;
    if (s.mismatch.link_com_spread > 0.0) {
      std::uniform_real_distribution<double> com_spread(-s.mismatch.link_com_spread, s.mismatch.link_com_spread);
      for (int k = 0; k < 3; ++k) com[k] *= 1.0 + com_spread(rng);
    }
    // At the zero configuration the base is at the world's origin, unrotated: the base-frame offset seen from the
    // segment's frame.
    const Eigen::Vector3d shift = body->getWorldTransform().linear().transpose() * s.mismatch.com_offset;
    body->setInertia(dd::Inertia(scale * a.m, com + shift, scale * inertia[body]));
  }
  // Collision shapes, and the link table.
  for (std::size_t i = 0; i < nb; ++i) {
    dd::BodyNode* b = full->getBodyNode(i);
    links.emplace(b->getName(), std::make_pair(seg[i], seg_T_body[i]));
    for (dd::ShapeNode* sn : b->getShapeNodesWith<dd::CollisionAspect>()) {
      dd::ShapeNode* copy = seg[i]->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(sn->getShape());
      copy->setRelativeTransform(seg_T_body[i] * sn->getRelativeTransform());
      copy->getDynamicsAspect()->setFrictionCoeff(s.friction);
      copy->getDynamicsAspect()->setRestitutionCoeff(0.0);
    }
  }
  root = dynamic_cast<dd::FreeJoint*>(robot->getRootJoint());

  // Joints in configuration order, servoed within the limits.
  const int nj = model.nj();
  const auto& lim = model.limits();
  effort = lim.effort;
  vmax = lim.velocity;
  for (int j = 0; j < nj; ++j) {
    if (!std::isfinite(effort[j])) effort[j] = s.default_effort_limit;
    if (!std::isfinite(vmax[j])) vmax[j] = s.default_velocity_limit;
    dd::Joint* joint = robot->getJoint(model.jointNames()[j]);
    if (joint == nullptr || joint->getNumDofs() != 1) {
      throw std::runtime_error("sim: joint '" + model.jointNames()[j] + "' is not a 1-DOF joint of the skeleton");
    }
    joints.push_back(joint);
    dof.push_back(joint->getDof(0)->getIndexInSkeleton());
    joint->setActuatorType(dd::Joint::FORCE);
    joint->setForceLowerLimit(0, -effort[j]);
    joint->setForceUpperLimit(0, effort[j]);
    joint->setVelocityLowerLimit(0, -vmax[j]);
    joint->setVelocityUpperLimit(0, vmax[j]);
    joint->setPositionLowerLimit(0, lim.lower[j]);
    joint->setPositionUpperLimit(0, lim.upper[j]);
    joint->setLimitEnforcement(true);
    urdf_damping.push_back(joint->getDampingCoefficient(0) + s.joint_damping);
    if (s.joint_friction > 0.0) joint->setCoulombFriction(0, joint->getCoulombFriction(0) + s.joint_friction);
  }
  robot->setSelfCollisionCheck(false);
  chain_of.assign(nj, 0u);

  for (int side = 0; side < 2; ++side) {
    const std::string& frame = side == 0 ? s.left_sole_frame : s.right_sole_frame;
    auto it = links.find(frame);
    if (frame.empty()) {
      throw std::invalid_argument("sim: left_sole_frame and right_sole_frame must name the robot's sole frames");
    }
    if (it == links.end()) throw std::runtime_error("sim: unknown sole frame '" + frame + "'");
    foot_body[side] = it->second.first;
    // The joints of the chain from this foot up to the floating base.
    for (dd::BodyNode* b = foot_body[side]; b != nullptr && b->getParentJoint() != root; b = b->getParentBodyNode()) {
      for (int j = 0; j < nj; ++j) {
        if (joints[j] == b->getParentJoint()) chain_of[j] |= 1u << side;
      }
    }
  }
  for (const ContactSphere& c : s.contact_spheres) {
    if (std::find(s.grasp_links.begin(), s.grasp_links.end(), c.link) == s.grasp_links.end()) {
      s.grasp_links.push_back(c.link);
    }
  }
  for (std::size_t k = 0; k < s.grasp_links.size(); ++k) {
    auto it = links.find(s.grasp_links[k]);
    if (it == links.end()) {
      throw std::invalid_argument("sim: grasp_links: '" + s.grasp_links[k] + "' is not a link of the robot");
    }
    grasp_body.push_back(it->second.first);
    if (s.grasp_friction > 0.0) {
      for (dd::ShapeNode* sn : it->second.first->getShapeNodesWith<dd::DynamicsAspect>()) {
        sn->getDynamicsAspect()->setFrictionCoeff(s.grasp_friction);
      }
    }
    for (dd::BodyNode* b = it->second.first; b != nullptr && b->getParentJoint() != root; b = b->getParentBodyNode()) {
      for (int j = 0; j < nj; ++j) {
        if (joints[j] == b->getParentJoint()) chain_of[j] |= 1u << (2 + k);
      }
    }
  }
  grasp_touch.assign(grasp_body.size(), false);
  grasp_object.assign(grasp_body.size(), -1);
  grasp_untouched.assign(grasp_body.size(), 1.0);
  servo_mode = s.servo == "all"           ? Mode::kAll
               : s.servo == "bounded"     ? Mode::kBounded
               : s.servo == "implicit_pd" ? Mode::kImplicitPd
               : s.servo == "foot_chains" ? Mode::kFootChains
                                          : Mode::kContactChains;  // validate() admits only these
  drive.assign(nj, JointDrive::kImplicitPd);
  drive_scale.assign(nj, 1.0);
  implicit_pd.assign(nj, false);
  for (const std::string& name : s.implicit_pd_joints) {
    const auto it = std::find(model.jointNames().begin(), model.jointNames().end(), name);
    if (it == model.jointNames().end()) {
      throw std::invalid_argument("sim: implicit_pd_joints: '" + name + "' is not a joint of the robot");
    }
    const auto j = static_cast<std::size_t>(it - model.jointNames().begin());
    if ((chain_of[j] & 3u) != 0u) {
      throw std::invalid_argument("sim: implicit_pd_joints: '" + name + "' is on a foot's chain (those are servos)");
    }
    implicit_pd[j] = true;
  }
  overloaded.assign(nj, false);

  // The ground: a 20 m x 20 m x 0.1 m box whose top face is z = 0.
  ground = dd::Skeleton::create("ground");
  auto* gb = ground->createJointAndBodyNodePair<dd::WeldJoint>().second;
  auto* gs = gb->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(
      std::make_shared<dd::BoxShape>(Eigen::Vector3d(20.0, 20.0, 0.1)));
  Eigen::Isometry3d ground_T = Eigen::Isometry3d::Identity();
  ground_T.translation().z() = -0.05;
  gs->setRelativeTransform(ground_T);
  gs->getDynamicsAspect()->setFrictionCoeff(s.friction);
  gs->getDynamicsAspect()->setRestitutionCoeff(0.0);

  world = dart::simulation::World::create("locoman");
  world->setTimeStep(s.time_step);
  world->setGravity(Eigen::Vector3d(0.0, 0.0, -s.gravity));
  // FCL on the primitive shapes with DART's contact points: box-box gives the four corners of a flat foot
  // (meshes give dozens of points and are 3x slower here; DART's own detector is 5x slower).
  auto detector = dart::collision::FCLCollisionDetector::create();
  {
    // DART warns on std::cerr that FCL's primitives were incomplete "until 0.4.0"; Debian 12 has FCL 0.7.
    std::ostringstream quiet;
    std::streambuf* const old = std::cerr.rdbuf(quiet.rdbuf());
    detector->setPrimitiveShapeType(dart::collision::FCLCollisionDetector::PRIMITIVE);
    std::cerr.rdbuf(old);
  }
  detector->setContactPointComputationMethod(dart::collision::FCLCollisionDetector::DART);
  world->getConstraintSolver()->setCollisionDetector(detector);
  world->addSkeleton(robot);
  world->addSkeleton(ground);
  for (const SceneBox& o : s.objects) {
    dd::SkeletonPtr obj = dd::Skeleton::create(o.name);
    dd::BodyNode* body = nullptr;
    if (o.mass > 0.0) {
      body = obj->createJointAndBodyNodePair<dd::FreeJoint>().second;
      const Eigen::Vector3d& a = o.size;
      const Eigen::Matrix3d I = (o.mass / 12.0) * Eigen::Vector3d(a.y() * a.y() + a.z() * a.z(),
                                                                   a.x() * a.x() + a.z() * a.z(),
                                                                   a.x() * a.x() + a.y() * a.y()).asDiagonal();
      body->setInertia(dd::Inertia(o.mass, Eigen::Vector3d::Zero(), I));
      dynamic_cast<dd::FreeJoint*>(body->getParentJoint())->setPositions(dd::FreeJoint::convertToPositions(o.world_T_box));
    } else {
      auto pair = obj->createJointAndBodyNodePair<dd::WeldJoint>();
      pair.first->setTransformFromParentBodyNode(o.world_T_box);
      body = pair.second;
    }
    auto* sn = body->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(std::make_shared<dd::BoxShape>(o.size));
    sn->getDynamicsAspect()->setFrictionCoeff(o.friction);
    sn->getDynamicsAspect()->setRestitutionCoeff(0.0);
    world->addSkeleton(obj);
    objects.push_back(obj);
  }
  {
    auto group = world->getConstraintSolver()->getCollisionGroup();
    group->removeShapeFramesOf(robot.get());
    group->addShapeFramesOf(foot_body[0]);
    group->addShapeFramesOf(foot_body[1]);
    for (std::size_t k = 0; k < grasp_body.size(); ++k) {
      std::vector<const dd::ShapeNode*> spheres;
      for (const ContactSphere& c : s.contact_spheres) {
        if (c.link != s.grasp_links[k]) continue;
        auto* sn = grasp_body[k]->createShapeNodeWith<dd::CollisionAspect, dd::DynamicsAspect>(
            std::make_shared<dd::SphereShape>(c.radius));
        Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
        T.translation() = c.centre;
        sn->setRelativeTransform(links.at(c.link).second * T);
        sn->getDynamicsAspect()->setFrictionCoeff(s.grasp_friction > 0.0 ? s.grasp_friction : s.friction);
        sn->getDynamicsAspect()->setRestitutionCoeff(0.0);
        spheres.push_back(sn);
      }
      if (spheres.empty()) {
        group->addShapeFramesOf(grasp_body[k]);
      } else {
        for (const dd::ShapeNode* sn : spheres) group->addShapeFrame(sn);
      }
    }
    for (std::size_t i = 0; i < robot->getNumBodyNodes(); ++i) {
      dd::BodyNode* b = robot->getBodyNode(i);
      if (b == foot_body[0] || b == foot_body[1]) {
        for (const dd::ShapeNode* sn : b->getShapeNodesWith<dd::CollisionAspect>()) {
          foot_shapes[b == foot_body[0] ? 0 : 1].push_back(sn);
        }
        continue;
      }
      for (const dd::ShapeNode* sn : b->getShapeNodesWith<dd::CollisionAspect>()) other_shapes.push_back(sn);
    }
  }

  contacts.grasp_force.assign(grasp_body.size(), 0.0);
  contacts.grasp_contact.assign(grasp_body.size(), false);
  command = Eigen::VectorXd::Zero(nj);
  efforts = Eigen::VectorXd::Zero(nj);
  q_ref = Eigen::VectorXd::Zero(nj);
  kp = Eigen::VectorXd::Zero(nj);
  kd = Eigen::VectorXd::Zero(nj);
  v_servo = Eigen::VectorXd::Zero(nj);
  contacts.other_link.reserve(128);
  push_begun.assign(s.pushes.size(), false);
}

Simulator::Simulator(const model::RobotModel& model, const SimulatorSettings& settings)
    : impl_(std::make_unique<Impl>(model, settings)) {
  settings.validate();
  impl_->build();
}

Simulator::~Simulator() = default;

void Simulator::reset(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v) {
  Impl& d = *impl_;
  const int nj = d.model.nj();
  if (q.size() != d.model.nq() || v.size() != d.model.nv() || !q.allFinite() || !v.allFinite()) {
    throw std::invalid_argument("sim: reset needs a finite q of size " + std::to_string(d.model.nq()) +
                                " and v of size " + std::to_string(d.model.nv()));
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix();
  T.translation() = q.head<3>();
  d.root->setPositions(dd::FreeJoint::convertToPositions(T));
  Eigen::Vector6d V;
  V.head<3>() = T.linear().transpose() * v.segment<3>(3);
  V.tail<3>() = T.linear().transpose() * v.head<3>();
  d.root->setVelocities(V);
  for (int j = 0; j < nj; ++j) {
    d.robot->setPosition(d.dof[j], q[7 + j]);
    d.robot->setVelocity(d.dof[j], v[6 + j]);
  }
  d.command.setZero();
  // Servo gains: the P term reaches the effort limit at servo_full_effort_error; kd = kp * servo_time_constant.
  // (Gains from each joint's effective inertia in the free-floating tree would be far too weak for the stance
  // ankle and knee, which move the whole robot once the foot is on the ground.)
  for (int j = 0; j < nj; ++j) {
    d.kp[j] = d.effort[j] / d.s.servo_full_effort_error;
    d.kd[j] = d.kp[j] * d.s.servo_time_constant;
    d.q_ref[j] = q[7 + j];
  }
  d.saturated.assign(d.joints.size(), false);
  d.overloaded.assign(d.joints.size(), false);
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    // "contact_chains" starts as if every foot were on the ground; the first step's contacts then decide.
    d.setDrive(i, d.wantedDrive(i, true));
  }
  d.efforts.setZero();
  d.world->reset();
  d.world->setTime(0.0);
  for (std::size_t i = 0; i < d.objects.size(); ++i) {
    const SceneBox& o = d.s.objects[i];
    if (o.mass <= 0.0) continue;
    auto* joint = dynamic_cast<dd::FreeJoint*>(d.objects[i]->getRootJoint());
    joint->setPositions(dd::FreeJoint::convertToPositions(o.world_T_box));
    joint->setVelocities(Eigen::Vector6d::Zero());
  }
  d.contacts = ContactState{};
  d.contacts.grasp_force.assign(d.grasp_body.size(), 0.0);
  d.contacts.grasp_contact.assign(d.grasp_body.size(), false);
  std::fill(d.grasp_touch.begin(), d.grasp_touch.end(), false);
  std::fill(d.grasp_object.begin(), d.grasp_object.end(), -1);
  std::fill(d.grasp_untouched.begin(), d.grasp_untouched.end(), 1.0);
  if (d.weld) d.world->getConstraintSolver()->removeConstraint(d.weld);
  d.weld.reset();
  d.weld_object = -1;
  d.foot_touch[0] = d.foot_touch[1] = true;
  d.untouched[0] = d.untouched[1] = 0.0;
  d.disturbances = Disturbances{};
  d.push_begun.assign(d.s.pushes.size(), false);
}

void Simulator::setJointVelocityCommand(const Eigen::Ref<const Eigen::VectorXd>& qdot) noexcept {
  Impl& d = *impl_;
  if (qdot.size() != d.command.size()) return;
  for (int j = 0; j < d.command.size(); ++j) {
    const double c = std::isfinite(qdot[j]) ? qdot[j] : 0.0;
    d.command[j] = std::clamp(c, -d.vmax[j], d.vmax[j]);
  }
}

void Simulator::setJointReference(const Eigen::Ref<const Eigen::VectorXd>& q_ref,
                                  const Eigen::Ref<const Eigen::VectorXd>& qdot) noexcept {
  Impl& d = *impl_;
  if (q_ref.size() != d.q_ref.size() || !q_ref.allFinite()) return;
  setJointVelocityCommand(qdot);
  d.q_ref = q_ref;
}

void Simulator::step() noexcept {
  Impl& d = *impl_;
  const double dt = d.s.time_step;
  const auto& lim = d.model.limits();
  // A chain whose foot touches the ground is closed by it, and stays so until the foot has been without contact for
  // kOpenAfter (a loaded foot loses its contact points for single steps); a foot coming down within
  // servo_engage_height of the ground closes it before the touchdown.
  bool closed[2];
  for (int side = 0; side < 2; ++side) {
    d.untouched[side] = d.foot_touch[side] ? 0.0 : d.untouched[side] + dt;
    closed[side] = d.untouched[side] < kOpenAfter - 0.5 * dt;
    if (closed[side] || d.s.servo_engage_height <= 0.0 || d.foot_body[side]->getLinearVelocity().z() >= 0.0) continue;
    for (const dd::ShapeNode* sn : d.foot_shapes[side]) {
      closed[side] = closed[side] || lowestPoint(*sn) < d.s.servo_engage_height;
    }
  }
  // A grasp link's chain is closed by an object it touches (with the same hysteresis as a foot's).
  std::uint32_t closed_mask = (closed[0] ? 1u : 0u) | (closed[1] ? 2u : 0u);
  for (std::size_t k = 0; k < d.grasp_body.size(); ++k) {
    d.grasp_untouched[k] = d.grasp_touch[k] ? 0.0 : d.grasp_untouched[k] + dt;
    if (d.grasp_untouched[k] < kOpenAfter - 0.5 * dt) closed_mask |= 1u << (2 + k);
  }
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    const std::uint32_t closing = d.chain_of[i] & closed_mask;
    const JointDrive want = d.wantedDrive(i, closing != 0u);
    // A chain closed only by a grasp contact has the grasp's torque budget (an overloaded joint its full limit).
    const double scale = want == JointDrive::kConstraintServo && (closing & 3u) == 0u && closing != 0u &&
                                 !d.overloaded[i]
                             ? d.s.grasp_effort_scale
                             : 1.0;
    if (want != d.drive[i] || scale != d.drive_scale[i]) d.setDrive(i, want, scale);
  }
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    const int j = static_cast<int>(i);
    dd::Joint* joint = d.joints[i];
    const double q_true = d.robot->getPosition(d.dof[i]);
    const double qd = d.robot->getVelocity(d.dof[i]);
    // The servo's position feedback: its encoder's reading (servo_encoder_resolution).
    const double res = d.s.servo_encoder_resolution;
    const double q = res > 0.0 ? res * std::round(q_true / res) : q_true;
    // The reference integrates the velocity command, within the joint's range.
    d.q_ref[j] = std::clamp(d.q_ref[j] + dt * d.command[j], lim.lower[j], lim.upper[j]);
    if (d.drive[i] != JointDrive::kImplicitPd) {
      // The constraint solver (or DART's kinematic actuator) holds the joint velocity at the command (the servo
      // within the effort limits); DART resets commands after every step, so it is set each step. The motor's
      // velocity loop: the command reaches the joint through a first-order lag (a step of the controller's
      // velocity at a control tick would otherwise be an impulse at the effort bound).
      const double raw = d.command[j] + d.s.servo_position_gain * (d.q_ref[j] - q);
      const double lag = d.s.servo_velocity_lag;
      d.v_servo[j] = lag > 0.0 ? d.v_servo[j] + std::min(1.0, dt / lag) * (raw - d.v_servo[j]) : raw;
      double v_cmd = std::clamp(d.v_servo[j], -d.vmax[j], d.vmax[j]);
      if (d.drive[i] == JointDrive::kVelocity) {
        // DART enforces no position limit on a kinematic joint: the command stays inside the range.
        v_cmd = std::clamp(v_cmd, std::min(0.0, (lim.lower[j] - q_true) / dt),
                           std::max(0.0, (lim.upper[j] - q_true) / dt));
      }
      joint->setCommand(0, v_cmd);
      continue;
    }
    // tau = kp (q_ref - q) + kd (qdot_cmd - qdot). In the linear range DART integrates the spring -kp (q - q_ref)
    // and the damper -kd qdot implicitly (stiff servos stay stable) and kd qdot_cmd is applied as a force; where
    // the PD would exceed the effort limit the actuator is saturated: a constant torque at the limit.
    const double tau = d.kp[j] * (d.q_ref[j] - q) + d.kd[j] * (d.command[j] - qd);
    const bool saturated = d.s.servo_saturation && std::abs(tau) > d.effort[j];
    if (saturated != d.saturated[i]) {
      joint->setSpringStiffness(0, saturated ? 0.0 : d.kp[j]);
      joint->setDampingCoefficient(0, d.urdf_damping[i] + (saturated ? 0.0 : d.kd[j]));
      d.saturated[i] = saturated;
    }
    if (saturated) {
      joint->setForce(0, std::copysign(d.effort[j], tau));
      d.efforts[j] = std::copysign(d.effort[j], tau);
    } else {
      // DART's spring acts on the exact position: its rest shifted by the reading's error, kp (q_ref - q_read).
      joint->setRestPosition(0, d.q_ref[j] + (q_true - q));
      joint->setForce(0, d.kd[j] * d.command[j]);
      d.efforts[j] = tau;
    }
  }
  // DART's mixing is a process-wide static: set before every step, so that simulators with different settings
  // in one process each step with their own.
  dart::constraint::JointConstraint::setConstraintForceMixing(d.s.servo_constraint_mixing);
  // Pushes: the force on the base's centre of mass in every step that begins inside a push's interval (DART clears
  // external forces after each step).
  if (!d.s.pushes.empty()) {
    const double t0 = d.world->getTime();
    dd::BodyNode* base = d.robot->getRootBodyNode();
    for (std::size_t k = 0; k < d.s.pushes.size(); ++k) {
      const Push& p = d.s.pushes[k];
      if (t0 + 0.5 * dt < p.start || t0 + 0.5 * dt >= p.start + p.duration) continue;
      base->addExtForce(p.force, base->getLocalCOM(), false, true);
      if (!d.push_begun[k]) {
        d.push_begun[k] = true;
        ++d.disturbances.pushes;
      }
      d.disturbances.push_impulse += p.force.norm() * dt;
    }
  }
  d.world->step();
  // Efforts: a constraint servo's is its constraint impulse; a velocity-driven joint's is the inverse dynamics of
  // the step's motion (its subtree has no contact: a leg's foot is in the air, and the other links are not in the
  // contact problem).
  bool velocity_driven = false;
  for (std::size_t i = 0; i < d.joints.size(); ++i) {
    velocity_driven = velocity_driven || d.drive[i] == JointDrive::kVelocity;
    if (d.drive[i] == JointDrive::kConstraintServo) {
      const int j = static_cast<int>(i);
      d.efforts[j] = d.joints[i]->getConstraintImpulse(0) / dt;
      if (d.overloaded[i] && std::abs(d.efforts[j]) < kReleaseRatio * d.effort[j]) d.overloaded[i] = false;
    }
  }
  if (velocity_driven) {
    // The inverse dynamics of the step's acceleration at the new state, plus the joint damping d qdot (DART's own
    // damping term is the implicit d (qdot + dt qddot)).
    d.robot->computeInverseDynamics(false, false, false);
    for (std::size_t i = 0; i < d.joints.size(); ++i) {
      if (d.drive[i] != JointDrive::kVelocity) continue;
      const int j = static_cast<int>(i);
      d.efforts[j] = d.joints[i]->getForce(0) + d.urdf_damping[i] * d.robot->getVelocity(d.dof[i]);
      if (d.s.servo_saturation && std::abs(d.efforts[j]) > d.effort[j]) d.overloaded[i] = true;
    }
  }
  d.updateContacts();
  // The weld of a grasp: made while the first two grasp links touch the same free object, released once the second
  // one has been off it for 0.1 s.
  if (d.s.grasp_weld && d.grasp_body.size() >= 2) {
    if (!d.weld && d.grasp_object[0] >= 0 && d.grasp_object[0] == d.grasp_object[1] &&
        d.s.objects[static_cast<std::size_t>(d.grasp_object[0])].mass > 0.0) {
      d.weld_object = d.grasp_object[0];
      d.weld = std::make_shared<dart::constraint::WeldJointConstraint>(
          d.objects[static_cast<std::size_t>(d.weld_object)]->getRootBodyNode(), d.grasp_body[0]);
      d.world->getConstraintSolver()->addConstraint(d.weld);
      d.weld_release_time = 0.0;
      ++d.contacts.welds;
    } else if (d.weld) {
      d.weld_release_time = d.grasp_object[1] == d.weld_object ? 0.0 : d.weld_release_time + dt;
      if (d.weld_release_time >= 0.1 - 0.5 * dt) {
        d.world->getConstraintSolver()->removeConstraint(d.weld);
        d.weld.reset();
        d.weld_object = -1;
      }
    }
  }
  d.contacts.welded_object = d.weld_object;
}

void Simulator::Impl::updateContacts() noexcept {
  ContactState& c = contacts;
  c.foot_force[0] = c.foot_force[1] = 0.0;
  c.foot_wrench[0].setZero();
  c.foot_wrench[1].setZero();
  Eigen::Vector2d moment[2] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  Eigen::Vector2d total_moment = Eigen::Vector2d::Zero();
  c.total_force = 0.0;
  c.other_contact = false;
  c.other_link.clear();
  c.num_contacts = 0;
  foot_touch[0] = foot_touch[1] = false;
  std::fill(grasp_touch.begin(), grasp_touch.end(), false);
  std::fill(grasp_object.begin(), grasp_object.end(), -1);
  std::fill(c.grasp_force.begin(), c.grasp_force.end(), 0.0);
  const auto& result = world->getLastCollisionResult();
  for (std::size_t i = 0; i < result.getNumContacts(); ++i) {
    const auto& contact = result.getContact(i);
    const dd::BodyNode* b1 = contact.collisionObject1->getShapeFrame()->asShapeNode()->getBodyNodePtr().get();
    const dd::BodyNode* b2 = contact.collisionObject2->getShapeFrame()->asShapeNode()->getBodyNodePtr().get();
    const dd::BodyNode* body = b1->getSkeleton() == robot ? b1 : b2;
    const dd::BodyNode* other = body == b1 ? b2 : b1;
    if (body->getSkeleton() != robot) continue;  // between objects, or an object and the ground
    if (other->getSkeleton() != ground) {
      // A grasp link on an object.
      for (std::size_t k = 0; k < grasp_body.size(); ++k) {
        if (grasp_body[k] != body) continue;
        grasp_touch[k] = true;
        for (std::size_t o = 0; o < objects.size(); ++o) {
          if (other->getSkeleton() == objects[o]) grasp_object[k] = static_cast<int>(o);
        }
        c.grasp_force[k] += std::abs(contact.force.dot(contact.normal));
      }
      continue;
    }
    // The feet on the ground (a grasp link on the ground is a fall, found from the shapes below).
    if (body != foot_body[0] && body != foot_body[1]) continue;
    // DART's Contact::force acts on collisionObject1's body (and its opposite on the other one).
    const Eigen::Vector3d f = body == b1 ? contact.force : Eigen::Vector3d(-contact.force);
    const double fz = f.z();
    const Eigen::Vector2d p = contact.point.head<2>();
    ++c.num_contacts;
    c.total_force += fz;
    total_moment += fz * p;
    const int side = body == foot_body[0] ? 0 : 1;
    foot_touch[side] = true;
    c.foot_force[side] += fz;
    moment[side] += fz * p;
    c.foot_wrench[side].head<3>() += f;
    c.foot_wrench[side].tail<3>() += contact.point.cross(f);
  }
  for (const dd::ShapeNode* sn : other_shapes) {
    if (lowestPoint(*sn) < 0.0) {
      c.other_contact = true;
      c.other_link.append(sn->getBodyNodePtr()->getName());
      break;
    }
  }
  for (std::size_t k = 0; k < grasp_body.size(); ++k) c.grasp_contact[k] = grasp_touch[k];
  for (int side = 0; side < 2; ++side) {
    c.foot_contact[side] = c.foot_force[side] > s.contact_force_threshold;
    if (c.foot_force[side] > 0.0) c.foot_cop[side] = moment[side] / c.foot_force[side];
  }
  if (c.total_force > 0.0) c.zmp = total_moment / c.total_force;
}

void Simulator::state(Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> v) const noexcept {
  const Impl& d = *impl_;
  const dd::BodyNode* base = d.robot->getRootBodyNode();
  const Eigen::Isometry3d& T = base->getWorldTransform();
  q.head<3>() = T.translation();
  const Eigen::Quaterniond quat(T.linear());
  q[3] = quat.x();
  q[4] = quat.y();
  q[5] = quat.z();
  q[6] = quat.w();
  v.head<3>() = base->getLinearVelocity();
  v.segment<3>(3) = base->getAngularVelocity();
  for (std::size_t j = 0; j < d.dof.size(); ++j) {
    q[7 + static_cast<int>(j)] = d.robot->getPosition(d.dof[j]);
    v[6 + static_cast<int>(j)] = d.robot->getVelocity(d.dof[j]);
  }
}

const ContactState& Simulator::contacts() const noexcept { return impl_->contacts; }
double Simulator::time() const noexcept { return impl_->world->getTime(); }
const Eigen::VectorXd& Simulator::jointEfforts() const noexcept { return impl_->efforts; }
const Eigen::VectorXd& Simulator::effortLimit() const noexcept { return impl_->effort; }
const std::vector<JointDrive>& Simulator::jointDrives() const noexcept { return impl_->drive; }
const Disturbances& Simulator::disturbances() const noexcept { return impl_->disturbances; }
const Eigen::VectorXd& Simulator::velocityLimit() const noexcept { return impl_->vmax; }
int Simulator::numBodies() const noexcept { return static_cast<int>(impl_->robot->getNumBodyNodes()); }
double Simulator::totalMass() const noexcept { return impl_->robot->getMass(); }
Eigen::Vector3d Simulator::com() const noexcept { return impl_->robot->getCOM(); }
double Simulator::kineticEnergy() const noexcept { return impl_->robot->computeKineticEnergy(); }

int Simulator::numObjects() const noexcept { return static_cast<int>(impl_->objects.size()); }
Eigen::Isometry3d Simulator::objectPose(int index) const noexcept {
  if (index < 0 || index >= numObjects()) return Eigen::Isometry3d::Identity();
  return impl_->objects[static_cast<std::size_t>(index)]->getRootBodyNode()->getWorldTransform();
}
Eigen::Vector3d Simulator::objectVelocity(int index) const noexcept {
  if (index < 0 || index >= numObjects()) return Eigen::Vector3d::Zero();
  return impl_->objects[static_cast<std::size_t>(index)]->getRootBodyNode()->getLinearVelocity();
}

Eigen::Isometry3d Simulator::framePose(const std::string& name) const {
  auto it = impl_->links.find(name);
  if (it == impl_->links.end()) throw std::invalid_argument("sim: unknown link or frame '" + name + "'");
  return it->second.first->getWorldTransform() * it->second.second;
}

}  // namespace locoman::sim
