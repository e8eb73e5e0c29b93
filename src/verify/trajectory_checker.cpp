// The independent checker of a trajectory file (include/locoman/verify/trajectory_checker.hpp). It uses no
// optimiser code: the trajectory file and its splines (locoman::trajectory), the URDF loaded through
// model::RobotModel into DART, DART's dynamics (model::RobotDynamics), DART's own body transforms and Jacobians
// for the contact points, DART/FCL for distances, and the project's QP solver for the force distribution.
#include "locoman/verify/trajectory_checker.hpp"

#include <dart/collision/CollisionObject.hpp>
#include <dart/collision/DistanceFilter.hpp>
#include <dart/collision/DistanceOption.hpp>
#include <dart/collision/DistanceResult.hpp>
#include <dart/collision/fcl/FCLCollisionDetector.hpp>
#include <dart/dynamics/BodyNode.hpp>
#include <dart/dynamics/BoxShape.hpp>
#include <dart/dynamics/CylinderShape.hpp>
#include <dart/dynamics/SphereShape.hpp>
#include <dart/dynamics/FreeJoint.hpp>
#include <dart/dynamics/ShapeNode.hpp>
#include <dart/dynamics/SimpleFrame.hpp>
#include <dart/dynamics/Skeleton.hpp>
#include <tinyxml2.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>
#include <stdexcept>

#include <openssl/evp.h>

#include "locoman/core/error.hpp"
#include <dart/dynamics/DegreeOfFreedom.hpp>
#include "locoman/model/robot_model.hpp"
#include "locoman/qp/builder.hpp"
#include "locoman/qp/solver.hpp"
#include "locoman/trajectory/spline.hpp"
#include "locoman/trajectory/trajectory.hpp"
#include "model/robot_model_impl.hpp"

namespace locoman::verify {

namespace {

using trajectory::ContactGroup;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kGravity = 9.81;

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string sha256(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read " + path);
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  EVP_DigestInit_ex(ctx, EVP_sha256(), nullptr);
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    if (in.gcount() > 0) EVP_DigestUpdate(ctx, buf, static_cast<size_t>(in.gcount()));
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_DigestFinal_ex(ctx, md, &len);
  EVP_MD_CTX_free(ctx);
  std::string out;
  char hex[3];
  for (unsigned int i = 0; i < len; ++i) {
    std::snprintf(hex, sizeof hex, "%02x", md[i]);
    out += hex;
  }
  return out;
}

/// Sum of the <mass value> of every <link><inertial> of a URDF (its own XML reading, not DART's).
double urdfMass(const std::string& path) {
  tinyxml2::XMLDocument doc;
  if (doc.LoadFile(path.c_str()) != tinyxml2::XML_SUCCESS) throw ModelError("cannot parse " + path);
  const tinyxml2::XMLElement* robot = doc.FirstChildElement("robot");
  if (robot == nullptr) throw ModelError(path + ": no <robot>");
  double m = 0.0;
  for (const auto* link = robot->FirstChildElement("link"); link != nullptr; link = link->NextSiblingElement("link")) {
    const auto* in = link->FirstChildElement("inertial");
    if (in == nullptr) continue;
    const auto* mass = in->FirstChildElement("mass");
    if (mass != nullptr) m += mass->DoubleAttribute("value", 0.0);
  }
  return m;
}

double cross2(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

/// Signed distance of p to the convex hull of pts (positive inside).
double hullMargin(std::vector<Eigen::Vector2d> pts, const Eigen::Vector2d& p) {
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
  std::vector<Eigen::Vector2d> h(2 * pts.size());
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross2(h[k - 2], h[k - 1], pts[i]) <= 0) --k;
    h[k++] = pts[i];
  }
  for (size_t i = pts.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross2(h[k - 2], h[k - 1], pts[i - 1]) <= 0) --k;
    h[k++] = pts[i - 1];
  }
  h.resize(k - 1);
  double inside = kInf;
  bool out = false;
  double outside = kInf;
  for (size_t i = 0; i < h.size(); ++i) {
    const Eigen::Vector2d a = h[i], b = h[(i + 1) % h.size()];
    const Eigen::Vector2d e = b - a;
    const double d = cross2(a, b, p) / e.norm();  // > 0: left of the counter-clockwise edge (inside)
    inside = std::min(inside, d);
    if (d < 0.0) out = true;
    // Distance to the segment (for points outside).
    const double s = std::clamp((p - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
    outside = std::min(outside, (a + s * e - p).norm());
  }
  return out ? -outside : inside;
}

/// Distance between the segments [p0, p1] and [q0, q1] (closest points, clamped; Ericson, Real-Time Collision
/// Detection, 5.1.9).
double segmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& q0,
                       const Eigen::Vector3d& q1) {
  const Eigen::Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= 1e-18 && e <= 1e-18) return r.norm();
  if (a <= 1e-18) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= 1e-18) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), den = a * e - b * b;
      s = den > 1e-18 ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

/// The force-distribution QP for one set of active contact points (structure built once per combination).
struct DistributionQp {
  int P = 0, nt = 0;
  bool torque = false;
  qp::StructuredProblem sp;
  qp::ConstraintTermId wrench, friction, torques;
  qp::Block f;
  std::unique_ptr<qp::Solver> solver;
  bool ready = false;
};

}  // namespace

bool CheckReport::passed() const noexcept {
  if (items.empty()) return false;
  for (const auto& i : items) {
    if (!i.passed) return false;
  }
  return true;
}

const CheckItem* CheckReport::item(const std::string& name) const noexcept {
  for (const auto& i : items) {
    if (i.name == name) return &i;
  }
  return nullptr;
}

std::string CheckReport::text() const {
  std::ostringstream o;
  o << "# locoman check: " << file << "\n"
    << "samples: " << samples << " over " << duration << " s\n"
    << "mass_dart_kg: " << mass << "\nmass_urdf_kg: " << urdf_mass << "\n";
  for (const auto& i : items) {
    o << (i.passed ? "pass " : "FAIL ") << i.name << ": " << i.value << " " << i.unit << " (" << i.relation << " "
      << i.limit << ")" << (i.where.empty() ? "" : "  [" + i.where + "]") << "\n";
  }
  o << "verdict: " << (passed() ? "passed" : "FAILED") << "\n";
  return o.str();
}

std::string CheckReport::failures() const {
  std::string out;
  for (const auto& i : items) {
    if (!i.passed) out += "  " + i.name + ": " + std::to_string(i.value) + " " + i.unit + " (" + i.relation + " " +
                          std::to_string(i.limit) + ") " + i.where + "\n";
  }
  return out;
}

CheckReport checkTrajectory(const std::string& csv, const model::RobotDescription& robot, const CheckSettings& s) {
  if (!(s.sample_rate > 0.0) || !(s.collision_rate > 0.0) || !(s.friction_low > 0.0) || !(s.friction_high > 0.0)) {
    throw std::invalid_argument("check: rates and friction coefficients must be positive");
  }
  const trajectory::Trajectory tr = trajectory::readTrajectoryCsv(csv);
  const auto& hdr = tr.header;
  CheckReport rep;
  rep.file = csv;
  auto add = [&](const std::string& name, double value, const std::string& rel, double limit, const std::string& unit,
                 const std::string& where) {
    CheckItem it;
    it.name = name;
    it.value = value;
    it.limit = limit;
    it.relation = rel;
    it.unit = unit;
    it.passed = rel == "<=" ? value <= limit : value >= limit;
    it.where = where;
    rep.items.push_back(it);
  };

  // The robot as the file names it: the URDF with the file's joints in the file's order.
  model::RobotModelSettings ms = robot.model;
  ms.joints = hdr.joints;
  const model::RobotModel model(ms);
  const auto& impl = model.impl();
  dart::dynamics::SkeletonPtr skel = impl.skeleton->cloneSkeleton();
  // Rigid-body dynamics only: the URDF's joint damping and friction belong to the actuators.
  for (size_t i = 0; i < skel->getNumDofs(); ++i) {
    skel->getDof(i)->setDampingCoefficient(0.0);
    skel->getDof(i)->setSpringStiffness(0.0);
    skel->getDof(i)->setCoulombFriction(0.0);
  }
  rep.mass = skel->getMass();
  rep.urdf_mass = urdfMass(ms.urdf_path);
  add("mass", std::abs(rep.mass - rep.urdf_mass) / rep.urdf_mass, "<=", s.mass_tolerance, "relative",
      "DART " + fmt("%.4f", rep.mass) + " kg, URDF inertials " + fmt("%.4f", rep.urdf_mass) + " kg");
  {
    const std::string h = sha256(ms.urdf_path);
    add("urdf_hash", h == hdr.urdf_sha256 ? 0.0 : 1.0, "<=", 0.0, "", h == hdr.urdf_sha256 ? "" : "the file was made for another URDF");
  }
  const int nq = model.nq(), nv = model.nv(), nj = model.nj();
  const double m = rep.mass;

  // Contact points: the corners of the full sole rectangles (robot.yaml) and the file's seat points.
  struct Point {
    ContactGroup group;
    dart::dynamics::BodyNode* body;
    Eigen::Vector3d offset;  // in the body frame
  };
  std::vector<Point> pts;
  auto body = [&](const std::string& frame) {
    dart::dynamics::BodyNode* b = skel->getBodyNode(frame);
    if (b == nullptr) throw ModelError("check: the URDF has no link '" + frame + "' that the trajectory names");
    return b;
  };
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector2d c = robot.sole.centreFor(side == 0);
    for (double sx : {-0.5, 0.5}) {
      for (double sy : {-0.5, 0.5}) {
        pts.push_back({side == 0 ? ContactGroup::kLeftFoot : ContactGroup::kRightFoot,
                       body(side == 0 ? hdr.left_sole_frame : hdr.right_sole_frame),
                       Eigen::Vector3d(c.x() + sx * robot.sole.length, c.y() + sy * robot.sole.width,
                                       -robot.sole.face_below_frame)});
      }
    }
  }
  for (const auto& cp : hdr.contact_points) {
    if (cp.group == ContactGroup::kSeat) pts.push_back({ContactGroup::kSeat, body(cp.frame), cp.point});
  }
  const int P = static_cast<int>(pts.size());
  dart::dynamics::BodyNode* sole_body[2] = {body(hdr.left_sole_frame), body(hdr.right_sole_frame)};

  // Torque-limited joints (finite URDF effort) and their DART DOF.
  std::vector<int> tj;
  for (int j = 0; j < nj; ++j) {
    if (std::isfinite(model.limits().effort[j])) tj.push_back(j);
  }
  const int nt = static_cast<int>(tj.size());

  // QP structures per contact combination (left, right, seat) and kind (friction only / with torques).
  std::map<int, DistributionQp> qps;
  auto qpFor = [&](const std::array<bool, 3>& c, bool torque) -> DistributionQp& {
    const int key = (c[0] ? 1 : 0) | (c[1] ? 2 : 0) | (c[2] ? 4 : 0) | (torque ? 8 : 0);
    DistributionQp& d = qps[key];
    if (d.ready) return d;
    int n = 0;
    for (const auto& p : pts) n += c[static_cast<size_t>(p.group)] ? 1 : 0;
    d.P = n;
    d.torque = torque;
    d.nt = torque ? nt : 0;
    qp::ProblemBuilder b;
    d.f = b.addVariables("f", 3 * n);
    b.enableBox();
    (void)b.addCostTerm("force", qp::diagonalEntries(d.f), {});
    d.wrench = b.addConstraintTerm("wrench", 6, qp::denseRowEntries(6, d.f));
    std::vector<qp::Entry> fe;
    for (int i = 0; i < n; ++i) {
      for (int r = 0; r < 4; ++r) {
        fe.emplace_back(4 * i + r, 3 * i + r / 2);
        fe.emplace_back(4 * i + r, 3 * i + 2);
      }
    }
    d.friction = b.addConstraintTerm("friction", 4 * n, fe);
    if (torque && nt > 0) d.torques = b.addConstraintTerm("torque", nt, qp::denseRowEntries(nt, d.f));
    d.sp = b.build();
    d.solver = qp::makeSolver("active_set");
    qp::Settings qs;
    qs.eps_abs = 1e-9;
    qs.eps_rel = 1e-9;
    qs.max_iterations = 1000;
    qs.warm_start = false;
    if (d.solver->setup(d.sp.problem(), qs) != qp::Status::kSolved) throw Error("check: QP setup failed");
    d.ready = true;
    return d;
  };

  // Sampling.
  trajectory::ConfigurationSpline cs;
  cs.fit(0.0, hdr.knot_interval, tr.q);
  const double T = hdr.knot_interval * (tr.knots() - 1);
  const int S = static_cast<int>(std::floor(T * s.sample_rate + 1e-9)) + 1;
  rep.samples = S;
  rep.duration = T;
  Eigen::VectorXd q(nq), v(nv), qa(nq), va(nv), vb(nv), a(nv), tau_full(nv);
  constexpr double kDiff = 1e-5;
  const auto& dofs = impl.dart_dof_of_joint;
  auto setDart = [&](const Eigen::VectorXd& qq) {
    Eigen::VectorXd qd = skel->getPositions();
    Eigen::Isometry3d Tb = Eigen::Isometry3d::Identity();
    Tb.linear() = Eigen::Quaterniond(qq[6], qq[3], qq[4], qq[5]).normalized().toRotationMatrix();
    Tb.translation() = qq.head<3>();
    qd.head<6>() = dart::dynamics::FreeJoint::convertToPositions(Tb);
    for (int j = 0; j < nj; ++j) qd[dofs[static_cast<size_t>(j)]] = qq[7 + j];
    skel->setPositions(qd);
  };

  double worst_low = 0.0, worst_high = 0.0;       // infeasible sample counts
  std::string where_low, where_high;
  double max_res_low = 0.0;
  double zmp_margin = kInf, zmp_diff = 0.0;
  std::string where_zmp, where_diff;
  double pos_margin = kInf, vel_ratio = 0.0, torque_ratio = 0.0;
  std::string where_pos, where_vel, where_torque;
  double drift = 0.0, drift_ang = 0.0, sole_height = 0.0, seat_drift = 0.0;
  std::string where_drift, where_height, where_seat;
  std::array<bool, 2> was_contact = {false, false};
  std::array<Eigen::Isometry3d, 2> contact_pose;
  std::vector<Eigen::Vector3d> seat_start(static_cast<size_t>(P));
  bool was_seated = false;
  const double top = hdr.seat_box ? hdr.seat_box->top() : 0.0;
  const auto& lim = model.limits();
  for (int i = 0; i < S; ++i) {
    const double t = std::min(i / s.sample_rate, T);
    const int k = std::min(static_cast<int>(std::floor(t / hdr.knot_interval + 1e-9)), tr.knots() - 1);
    const auto& c = tr.contact[static_cast<size_t>(k)];
    const std::string at = "t = " + fmt("%.3f", t) + " s";
    cs.evaluate(t, q, v);
    cs.evaluate(std::max(t - kDiff, 0.0), qa, va);
    cs.evaluate(std::min(t + kDiff, T), qa, vb);
    a = (vb - va) / (std::min(t + kDiff, T) - std::max(t - kDiff, 0.0));
    // DART's inverse dynamics (recursive Newton-Euler on the skeleton, angular momentum included). DART's free
    // joint uses body-frame [angular; linear] velocities: v_dart = T v, a_dart = T a + e, tau = T' tau_dart.
    setDart(q);
    {
      const Eigen::Matrix3d Rt = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix().transpose();
      Eigen::VectorXd vd = Eigen::VectorXd::Zero(nv), ad = Eigen::VectorXd::Zero(nv);
      vd.head<3>() = Rt * v.segment<3>(3);
      vd.segment<3>(3) = Rt * v.head<3>();
      ad.head<3>() = Rt * a.segment<3>(3);
      ad.segment<3>(3) = Rt * a.head<3>() - Rt * v.segment<3>(3).cross(v.head<3>());
      for (int j = 0; j < nj; ++j) {
        vd[dofs[static_cast<size_t>(j)]] = v[6 + j];
        ad[dofs[static_cast<size_t>(j)]] = a[6 + j];
      }
      skel->setVelocities(vd);
      skel->setAccelerations(ad);
      skel->computeInverseDynamics(false, false, false);
      const Eigen::VectorXd fd = skel->getForces();
      tau_full.head<3>() = Rt.transpose() * fd.segment<3>(3);
      tau_full.segment<3>(3) = Rt.transpose() * fd.head<3>();
      for (int j = 0; j < nj; ++j) tau_full[6 + j] = fd[dofs[static_cast<size_t>(j)]];
    }
    const Eigen::Vector3d pb = q.head<3>();
    const Eigen::Vector3d F = tau_full.head<3>();
    const Eigen::Vector3d Mb = tau_full.segment<3>(3);  // about the base origin, world

    // Joint limits.
    for (int j = 0; j < nj; ++j) {
      const double mg = std::min(q[7 + j] - lim.lower[j], lim.upper[j] - q[7 + j]);
      if (mg < pos_margin) {
        pos_margin = mg;
        where_pos = at + ", " + model.jointNames()[static_cast<size_t>(j)];
      }
      if (std::isfinite(lim.velocity[j])) {
        const double r = std::abs(v[6 + j]) / (s.velocity_fraction * lim.velocity[j]);
        if (r > vel_ratio) {
          vel_ratio = r;
          where_vel = at + ", " + model.jointNames()[static_cast<size_t>(j)];
        }
      }
    }
    // Stance drift and sole height.
    for (int side = 0; side < 2; ++side) {
      const Eigen::Isometry3d Ts = sole_body[side]->getWorldTransform();
      if (c[static_cast<size_t>(side)]) {
        if (!was_contact[static_cast<size_t>(side)]) contact_pose[static_cast<size_t>(side)] = Ts;
        const double dp = (Ts.translation() - contact_pose[static_cast<size_t>(side)].translation()).norm();
        const double da = Eigen::AngleAxisd(Ts.linear() * contact_pose[static_cast<size_t>(side)].linear().transpose()).angle();
        if (dp > drift) {
          drift = dp;
          where_drift = at + (side == 0 ? ", left" : ", right");
        }
        drift_ang = std::max(drift_ang, da);
        const double hz = std::abs(Ts.translation().z() - robot.sole.face_below_frame);
        const double tilt = std::hypot(Ts.linear()(0, 2), Ts.linear()(1, 2)) * 0.5 * robot.sole.length;
        if (hz + tilt > sole_height) {
          sole_height = hz + tilt;
          where_height = at + (side == 0 ? ", left" : ", right");
        }
      }
      was_contact[static_cast<size_t>(side)] = c[static_cast<size_t>(side)];
    }
    // Active points, their positions and joint-column Jacobians (DART, world).
    std::vector<int> act;
    for (int p = 0; p < P; ++p) {
      if (c[static_cast<size_t>(pts[static_cast<size_t>(p)].group)]) act.push_back(p);
    }
    std::vector<Eigen::Vector3d> pw(static_cast<size_t>(P));
    for (int p : act) pw[static_cast<size_t>(p)] = pts[static_cast<size_t>(p)].body->getWorldTransform() * pts[static_cast<size_t>(p)].offset;
    if (c[2]) {
      for (int p : act) {
        if (pts[static_cast<size_t>(p)].group != ContactGroup::kSeat) continue;
        if (!was_seated) seat_start[static_cast<size_t>(p)] = pw[static_cast<size_t>(p)];
        const double dd = std::max((pw[static_cast<size_t>(p)] - seat_start[static_cast<size_t>(p)]).norm(),
                                   std::abs(pw[static_cast<size_t>(p)].z() - top));
        if (dd > seat_drift) {
          seat_drift = dd;
          where_seat = at;
        }
      }
    }
    was_seated = c[2];
    // Force distribution QPs.
    for (int pass = 0; pass < 2; ++pass) {
      const bool torque = pass == 1;
      const double mu = (torque ? s.friction_high : s.friction_low) / std::sqrt(2.0);
      DistributionQp& d = qpFor(c, torque);
      const int n = d.P;
      Eigen::VectorXd hv = Eigen::VectorXd::Ones(3 * n);
      d.sp.beginCost();
      d.sp.addCost(qp::CostTermId{0}, hv, Eigen::VectorXd());
      Eigen::MatrixXd W = Eigen::MatrixXd::Zero(6, 3 * n);
      for (int ii = 0; ii < n; ++ii) {
        const Eigen::Vector3d r = pw[static_cast<size_t>(act[static_cast<size_t>(ii)])] - pb;
        W.block<3, 3>(0, 3 * ii).setIdentity();
        Eigen::Matrix3d Sk;
        Sk << 0.0, -r.z(), r.y(), r.z(), 0.0, -r.x(), -r.y(), r.x(), 0.0;
        W.block<3, 3>(3, 3 * ii) = Sk;
      }
      Eigen::VectorXd wv(6 * 3 * n);
      for (int r = 0; r < 6; ++r) wv.segment(r * 3 * n, 3 * n) = W.row(r).transpose();
      Eigen::Matrix<double, 6, 1> w;
      w << F, Mb;
      d.sp.setConstraint(d.wrench, wv, w, w);
      Eigen::VectorXd fv(8 * n), flo = Eigen::VectorXd::Constant(4 * n, -kInf), fhi = Eigen::VectorXd::Zero(4 * n);
      for (int ii = 0; ii < n; ++ii) {
        for (int r = 0; r < 4; ++r) {
          fv[8 * ii + 2 * r] = (r % 2 == 0) ? 1.0 : -1.0;
          fv[8 * ii + 2 * r + 1] = -mu;
        }
      }
      d.sp.setConstraint(d.friction, fv, flo, fhi);
      Eigen::VectorXd xl = Eigen::VectorXd::Constant(3 * n, -kInf), xu = Eigen::VectorXd::Constant(3 * n, kInf);
      for (int ii = 0; ii < n; ++ii) xl[3 * ii + 2] = 0.0;
      d.sp.setBox(d.f, xl, xu);
      Eigen::MatrixXd Jt;  // nt x 3n: d tau_j / d f = -(J_i' )_j
      if (torque && nt > 0) {
        Jt = Eigen::MatrixXd::Zero(nt, 3 * n);
        for (int ii = 0; ii < n; ++ii) {
          const Point& pt = pts[static_cast<size_t>(act[static_cast<size_t>(ii)])];
          const dart::math::LinearJacobian J = pt.body->getLinearJacobian(pt.offset, dart::dynamics::Frame::World());
          for (int r = 0; r < nt; ++r) {
            const int dofi = dofs[static_cast<size_t>(tj[static_cast<size_t>(r)])];
            // The body's Jacobian covers its dependent DOFs only.
            for (size_t col = 0; col < pt.body->getNumDependentGenCoords(); ++col) {
              if (pt.body->getDependentGenCoordIndex(col) == static_cast<size_t>(dofi)) {
                Jt.block<1, 3>(r, 3 * ii) = -J.col(static_cast<Eigen::Index>(col)).transpose();
              }
            }
          }
        }
        Eigen::VectorXd tv(nt * 3 * n), tlo(nt), thi(nt);
        for (int r = 0; r < nt; ++r) {
          tv.segment(r * 3 * n, 3 * n) = Jt.row(r).transpose();
          const int j = tj[static_cast<size_t>(r)];
          const double L = s.torque_fraction * lim.effort[j];
          tlo[r] = -L - tau_full[6 + j];
          thi[r] = L - tau_full[6 + j];
        }
        d.sp.setConstraint(d.torques, tv, tlo, thi);
      }
      const qp::Status st = d.solver->solve(d.sp.problem());
      double res = kInf;
      Eigen::VectorXd fsol;
      if (st == qp::Status::kSolved || st == qp::Status::kSolvedInaccurate) {
        fsol = d.solver->x();
        res = (W * fsol - w).lpNorm<Eigen::Infinity>() / (m * kGravity);
        for (int ii = 0; ii < n; ++ii) {
          const Eigen::Vector3d f = fsol.segment<3>(3 * ii);
          res = std::max({res, -f.z() / (m * kGravity), (std::abs(f.x()) - mu * f.z()) / (m * kGravity),
                          (std::abs(f.y()) - mu * f.z()) / (m * kGravity)});
        }
      }
      const bool feasible = res <= 1e-6;
      if (!torque) {
        max_res_low = std::max(max_res_low, std::isfinite(res) ? res : 1.0);
        if (!feasible) {
          worst_low += 1.0;
          if (where_low.empty()) where_low = "first at " + at;
        }
      } else {
        if (!feasible) {
          worst_high += 1.0;
          if (where_high.empty()) where_high = "first at " + at;
        } else if (nt > 0) {
          const Eigen::VectorXd tau = Jt * fsol;
          for (int r = 0; r < nt; ++r) {
            const int j = tj[static_cast<size_t>(r)];
            const double ratio = std::abs(tau_full[6 + j] + tau[r]) / lim.effort[j];
            if (ratio > torque_ratio) {
              torque_ratio = ratio;
              where_torque = at + ", " + model.jointNames()[static_cast<size_t>(j)];
            }
          }
        }
      }
    }
    // ZMP of the required wrench (only on the feet: no seat contact).
    if (!c[2] && F.z() > 1e-6) {
      const Eigen::Vector3d Mo = Mb + pb.cross(F);
      const Eigen::Vector2d zmp(-Mo.y() / F.z(), Mo.x() / F.z());
      std::vector<Eigen::Vector2d> poly;
      for (int p : act) poly.push_back(pw[static_cast<size_t>(p)].head<2>());
      const double mgn = hullMargin(poly, zmp);
      if (mgn < zmp_margin) {
        zmp_margin = mgn;
        where_zmp = at + ", full ZMP (" + fmt("%.4f", zmp.x()) + ", " + fmt("%.4f", zmp.y()) + ")";
      }
      const double u = std::clamp(t / hdr.knot_interval - k, 0.0, 1.0);
      const int k1 = std::min(k + 1, tr.knots() - 1);
      const Eigen::Vector2d zf = (1.0 - u) * tr.zmp.col(k) + u * tr.zmp.col(k1);
      const double dz = (zmp - zf).norm();
      if (dz > zmp_diff) {
        zmp_diff = dz;
        where_diff = at;
      }
    }
  }
  add("friction_feasible_mu_low", worst_low, "<=", 0.0, "infeasible samples",
      "mu = " + fmt("%.2f", s.friction_low) + (where_low.empty() ? "" : ", " + where_low));
  add("friction_and_torque_feasible_mu_high", worst_high, "<=", 0.0, "infeasible samples",
      "mu = " + fmt("%.2f", s.friction_high) + ", torques within " + fmt("%.2f", s.torque_fraction) + " x effort" +
          (where_high.empty() ? "" : ", " + where_high));
  add("torque_ratio", torque_ratio, "<=", s.torque_fraction, "of effort", where_torque);
  add("zmp_margin", std::isfinite(zmp_margin) ? zmp_margin : 0.0, ">=", s.zmp_margin, "m", where_zmp);
  add("zmp_full_vs_model", zmp_diff, "<=", s.zmp_model_difference, "m", where_diff);
  add("joint_position_margin", pos_margin, ">=", 0.0, "rad", where_pos);
  add("joint_velocity_ratio", vel_ratio, "<=", 1.0, "of limit", where_vel);
  add("stance_drift", drift, "<=", s.drift, "m", where_drift);
  add("stance_drift_angle", drift_ang, "<=", s.drift_angle, "rad", "");
  add("sole_on_ground", sole_height, "<=", s.drift, "m", where_height);
  if (hdr.seat_box) add("seat_contact_drift", seat_drift, "<=", s.drift, "m", where_seat);

  // Distances (DART/FCL), at collision_rate, pair by pair (DART 6.12's CollisionGroup::distance within one group
  // returned 0.65 m for iCub standing, far above the real minimum: not used). A pair is only queried when the
  // distance of its bounding capsules is below the smallest distance found so far (so the minimum is exact) and
  // below the reported range (5 cm).
  {
    constexpr double kRange = 0.05;  // m: distances above this are reported as "at least"
    // FCL on DART's mesh approximation of the primitives: FCL's primitive distance routines return uninitialised
    // values for some cylinder pairs (DART 6.12, FCL 0.7; seen as 1e-321 m).
    auto detector = dart::collision::FCLCollisionDetector::create();
    detector->setPrimitiveShapeType(dart::collision::FCLCollisionDetector::MESH);
    // Each shape is bounded by a capsule (segment a-b in the shape frame, radius r): a cylinder by its own axis and
    // radius, a box by its longest axis and the half diagonal of the other two, a sphere by its centre. A pair is
    // queried only when the capsules' distance is below the smallest distance found so far.
    struct Capsule {
      const dart::dynamics::ShapeNode* node;
      Eigen::Vector3d a, b;
      double r;
    };
    struct Shaped {
      dart::dynamics::BodyNode* body;
      std::shared_ptr<dart::collision::CollisionGroup> group;
      std::vector<Capsule> capsules;
    };
    std::vector<Shaped> shaped;
    for (size_t bi = 0; bi < skel->getNumBodyNodes(); ++bi) {
      auto* bn = skel->getBodyNode(bi);
      if (bn->getNumShapeNodesWith<dart::dynamics::CollisionAspect>() == 0) continue;
      Shaped sh{bn, detector->createCollisionGroup(bn), {}};
      for (const auto* sn : bn->getShapeNodesWith<dart::dynamics::CollisionAspect>()) {
        const auto* shape = sn->getShape().get();
        Capsule c{sn, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0.0};
        if (const auto* cy = dynamic_cast<const dart::dynamics::CylinderShape*>(shape)) {
          c.a = Eigen::Vector3d(0.0, 0.0, -0.5 * cy->getHeight());
          c.b = -c.a;
          c.r = cy->getRadius();
        } else if (const auto* sp = dynamic_cast<const dart::dynamics::SphereShape*>(shape)) {
          c.r = sp->getRadius();
        } else {
          const auto& bb = shape->getBoundingBox();
          const Eigen::Vector3d h = bb.computeHalfExtents();
          Eigen::Index ax = 0;
          h.maxCoeff(&ax);
          c.a = bb.computeCenter();
          c.b = c.a;
          c.a[ax] -= h[ax];
          c.b[ax] += h[ax];
          double rr = 0.0;
          for (int d2 = 0; d2 < 3; ++d2) {
            if (d2 != ax) rr += h[d2] * h[d2];
          }
          c.r = std::sqrt(rr);
        }
        sh.capsules.push_back(c);
      }
      shaped.push_back(std::move(sh));
    }
    const size_t B = shaped.size();
    auto index = [&](const dart::dynamics::BodyNode* b) {
      for (size_t i = 0; i < B; ++i) {
        if (shaped[i].body == b) return static_cast<int>(i);
      }
      return -1;
    };
    auto shapedAncestor = [](dart::dynamics::BodyNode* b) {
      while (b != nullptr && b->getNumShapeNodesWith<dart::dynamics::CollisionAspect>() == 0) b = b->getParentBodyNode();
      return b;
    };
    // Excluded pairs: bodies one or two joints apart (through massless frames), and pairs closer than the
    // threshold at the robot's home posture (the primitive shapes overlap at iCub's shoulders by construction);
    // the latter are listed in the report.
    std::vector<std::vector<bool>> excluded(B, std::vector<bool>(B, false));
    for (size_t i = 0; i < B; ++i) {
      // Bodies up to two movable joints up the tree: iCub's hips, shoulders, ankles and wrists are two or three
      // joints with intersecting axes, their short intermediate links are primitives overlapping the neighbours'.
      int joints = 0;
      for (dart::dynamics::BodyNode* b = shaped[i].body; b->getParentBodyNode() != nullptr; b = b->getParentBodyNode()) {
        if (b->getParentJoint()->getNumDofs() > 0) ++joints;
        if (joints > 2) break;
        const int pi = index(b->getParentBodyNode());
        if (pi >= 0) excluded[i][static_cast<size_t>(pi)] = excluded[static_cast<size_t>(pi)][i] = true;
      }
    }
    auto pairDistance = [&](size_t i, size_t j) {
      dart::collision::DistanceOption o(false, -kInf, nullptr);
      return shaped[i].group->distance(shaped[j].group.get(), o, nullptr);
    };
    std::string home_pairs;
    if (robot.home) {
      Eigen::VectorXd qh = Eigen::VectorXd::Zero(nq);
      qh.head<7>() = robot.home->q.head<7>();
      for (int j = 0; j < nj; ++j) {
        const auto& names = robot.model.joints;
        const auto it = std::find(names.begin(), names.end(), model.jointNames()[static_cast<size_t>(j)]);
        if (it != names.end()) qh[7 + j] = robot.home->q[7 + (it - names.begin())];
      }
      setDart(qh);
      for (size_t i = 0; i < B; ++i) {
        for (size_t j = i + 1; j < B; ++j) {
          if (excluded[i][j]) continue;
          if (pairDistance(i, j) < s.self_collision) {
            excluded[i][j] = excluded[j][i] = true;
            home_pairs += (home_pairs.empty() ? "" : ", ") + shaped[i].body->getName() + "/" + shaped[j].body->getName();
          }
        }
      }
    }
    // Environment: the ground (a box below z = 0) and the seat box. The feet may touch the ground, the seat points'
    // bodies the box while seated; after seat-off those must not penetrate the box (their own item).
    std::shared_ptr<dart::dynamics::SimpleFrame> box;
    if (hdr.seat_box) {
      box = std::make_shared<dart::dynamics::SimpleFrame>(dart::dynamics::Frame::World(), "seat_box");
      box->setShape(std::make_shared<dart::dynamics::BoxShape>(hdr.seat_box->size));
      box->setTranslation(hdr.seat_box->centre);
    }
    std::vector<bool> is_foot(B, false), is_seat(B, false);
    for (int side = 0; side < 2; ++side) {
      const int i = index(shapedAncestor(sole_body[side]));
      if (i >= 0) is_foot[static_cast<size_t>(i)] = true;
    }
    // The seat bodies: the bodies from a seat point's link up to two movable joints above it (iCub's thigh: the
    // upper-leg cylinder and the hip links' shapes around the hip centre).
    for (int p = 0; p < P; ++p) {
      if (pts[static_cast<size_t>(p)].group != ContactGroup::kSeat) continue;
      int joints = 0;
      for (dart::dynamics::BodyNode* b = pts[static_cast<size_t>(p)].body; b != nullptr && joints <= 2;
           b = b->getParentBodyNode()) {
        const int i = index(b);
        if (i >= 0) is_seat[static_cast<size_t>(i)] = true;
        if (b->getParentJoint()->getNumDofs() > 0) ++joints;
      }
    }
    // Height of a body's lowest point above the ground, in closed form for boxes, spheres and cylinders (the
    // shapes of the project's URDFs; other shapes by their bounding box).
    auto lowestPoint = [](const dart::dynamics::BodyNode* bn) {
      double z = kInf;
      for (const auto* sn : bn->getShapeNodesWith<dart::dynamics::CollisionAspect>()) {
        const Eigen::Isometry3d Tw = sn->getWorldTransform();
        const auto* shape = sn->getShape().get();
        if (const auto* b = dynamic_cast<const dart::dynamics::BoxShape*>(shape)) {
          const Eigen::Vector3d h = 0.5 * b->getSize();
          z = std::min(z, Tw.translation().z() - Tw.linear().row(2).cwiseAbs().dot(h));
        } else if (const auto* sp = dynamic_cast<const dart::dynamics::SphereShape*>(shape)) {
          z = std::min(z, Tw.translation().z() - sp->getRadius());
        } else if (const auto* cy = dynamic_cast<const dart::dynamics::CylinderShape*>(shape)) {
          const double az = Tw.linear()(2, 2);  // the cylinder's axis is its local z
          z = std::min(z, Tw.translation().z() - 0.5 * cy->getHeight() * std::abs(az) -
                              cy->getRadius() * std::sqrt(std::max(0.0, 1.0 - az * az)));
        } else {
          const auto& bb = shape->getBoundingBox();
          const Eigen::Vector3d h = bb.computeHalfExtents();
          z = std::min(z, (Tw * bb.computeCenter()).z() - Tw.linear().row(2).cwiseAbs().dot(h));
        }
      }
      return z;
    };
    auto boxLowerBound = [&](const Eigen::Vector3d& c, double r) {
      if (!box) return kInf;
      const Eigen::Vector3d d = ((c - hdr.seat_box->centre).cwiseAbs() - 0.5 * hdr.seat_box->size).cwiseMax(0.0);
      return d.norm() - r;
    };
    auto boxGroup = detector->createCollisionGroup();
    if (box) boxGroup->addShapeFrame(box.get());
    double self_min = kRange, env_min = kRange, release_min = kRange;
    std::string where_self = "none closer than " + fmt("%.2f", kRange) + " m", where_env = where_self, where_release = where_self;
    const int C = static_cast<int>(std::floor(T * s.collision_rate + 1e-9)) + 1;
    std::vector<Eigen::Vector4d> sph(B);
    struct WorldCapsule {
      Eigen::Vector3d a, b;
      double r;
    };
    std::vector<std::vector<WorldCapsule>> world_caps(B);
    for (size_t b = 0; b < B; ++b) world_caps[b].resize(shaped[b].capsules.size());
    std::vector<std::pair<Eigen::Isometry3d, double>> pair_cache(B * B, {Eigen::Isometry3d::Identity(), -1.0});
    for (int i = 0; i < C; ++i) {
      const double t = std::min(i / s.collision_rate, T);
      const int k = std::min(static_cast<int>(std::floor(t / hdr.knot_interval + 1e-9)), tr.knots() - 1);
      const bool seated = tr.contact[static_cast<size_t>(k)][2];
      cs.evaluate(t, q, v);
      setDart(q);
      const std::string at = "t = " + fmt("%.2f", t) + " s, ";
      // World capsules of each body, and each body's bounding sphere (for the seat box).
      for (size_t b = 0; b < B; ++b) {
        Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
        for (size_t c = 0; c < shaped[b].capsules.size(); ++c) {
          const Capsule& cap = shaped[b].capsules[c];
          const Eigen::Isometry3d Tw = cap.node->getWorldTransform();
          auto& w = world_caps[b][c];
          w.a = Tw * cap.a;
          w.b = Tw * cap.b;
          w.r = cap.r;
          lo = lo.cwiseMin(w.a.cwiseMin(w.b) - Eigen::Vector3d::Constant(w.r));
          hi = hi.cwiseMax(w.a.cwiseMax(w.b) + Eigen::Vector3d::Constant(w.r));
        }
        sph[b].head<3>() = 0.5 * (lo + hi);
        sph[b][3] = 0.5 * (hi - lo).norm();
      }
      auto capsuleBound = [&](size_t ia, size_t ib) {
        double lb = kInf;
        for (const auto& x : world_caps[ia]) {
          for (const auto& y : world_caps[ib]) lb = std::min(lb, segmentDistance(x.a, x.b, y.a, y.b) - x.r - y.r);
        }
        return lb;
      };
      for (size_t ia = 0; ia < B; ++ia) {
        for (size_t ib = ia + 1; ib < B; ++ib) {
          if (excluded[ia][ib]) continue;
          if (capsuleBound(ia, ib) >= self_min) continue;
          // A pair whose relative pose has not changed keeps its distance (e.g. the head on a frozen neck).
          const Eigen::Isometry3d rel = shaped[ia].body->getWorldTransform().inverse() * shaped[ib].body->getWorldTransform();
          auto& cached = pair_cache[ia * B + ib];
          double dd = cached.second;
          if (!(cached.second >= 0.0) || !rel.isApprox(cached.first, 1e-12)) {
            dd = pairDistance(ia, ib);
            cached = {rel, dd};
          }
          if (dd < self_min) {
            self_min = dd;
            where_self = at + shaped[ia].body->getName() + " / " + shaped[ib].body->getName();
          }
        }
        // The feet may touch the ground (not the box); the seat bodies the box while seated, after seat-off they
        // must not penetrate it (their own item).
        double& target = (is_seat[ia] && !seated) ? release_min : env_min;
        std::string& where = (is_seat[ia] && !seated) ? where_release : where_env;
        if (is_seat[ia] && seated) continue;
        double de = is_foot[ia] ? kInf : lowestPoint(shaped[ia].body);
        std::string what = " / ground";
        if (boxLowerBound(sph[ia].head<3>(), sph[ia][3]) < std::min(target, de)) {
          dart::collision::DistanceOption o(false, -kInf, nullptr);
          const double db = shaped[ia].group->distance(boxGroup.get(), o, nullptr);
          if (db < de) {
            de = db;
            what = " / seat box";
          }
        }
        if (de < target) {
          target = de;
          where = at + shaped[ia].body->getName() + what;
        }
      }
    }
    add("self_collision_distance", self_min, ">=", s.self_collision, "m",
        where_self + "; excluded: bodies one or two joints apart, and pairs closer than the threshold at home: " +
            (home_pairs.empty() ? std::string("none") : home_pairs));
    add("environment_clearance", env_min, ">=", s.clearance, "m",
        where_env + " (bodies to the ground but the feet, to the seat box but the seat bodies while seated)");
    if (box && std::find(is_seat.begin(), is_seat.end(), true) != is_seat.end()) {
      add("seat_release_clearance", release_min, ">=", -s.drift, "m", where_release + " (the seat bodies after seat-off)");
    }
  }
  (void)max_res_low;
  return rep;
}

}  // namespace locoman::verify
