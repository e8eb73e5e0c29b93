// The whole-body direct-collocation NLP (include/locoman/offline/collocation.hpp).
//
// Every nonlinear block reads the per-knot kinematics computed once per x by the prepare hook (KnotCache):
// configuration, CoM and its Jacobian, the soles', chest's and seat frames' poses and Jacobians, every contact
// point's position and Jacobian, and per tree segment its world axis, origin and subtree mass and first moment
// (for the quasi-static torques). Jacobians w.r.t. the knot variables x_k = [p, r, joints] are the model's
// world-aligned Jacobians with the angular base columns multiplied by the left Jacobian J_l(r) (world_R_base =
// exp(r) R_ref: omega = J_l(r) rdot) and the frozen joints' columns left out. Patterns hold the structural
// nonzeros only: a frame's rows touch the base and the joints of its chain.
#include "locoman/offline/collocation.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <stdexcept>

#include "locoman/core/error.hpp"
#include "locoman/trajectory/spline.hpp"

namespace locoman::offline {

using qp::Entry;
using trajectory::ContactGroup;

namespace {

constexpr double kGravity = 9.81;
constexpr double kMomentLength = 0.1;  // m, scale of the angular Newton-Euler rows
constexpr double kInf = qp::kInf;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

}  // namespace

std::vector<PointDefinition> contactPoints(const model::RobotDescription& d, double margin,
                                           const std::optional<SeatSpec>& seat) {
  std::vector<PointDefinition> out;
  const double hl = 0.5 * d.sole.length - margin, hw = 0.5 * d.sole.width - margin;
  if (!(hl > 0.0) || !(hw > 0.0)) {
    throw std::invalid_argument("contact_margin " + std::to_string(margin) + " m leaves no sole area");
  }
  for (int side = 0; side < 2; ++side) {
    const Eigen::Vector2d c = d.sole.centreFor(side == 0);
    int i = 0;
    for (double sx : {1.0, -1.0}) {
      for (double sy : {1.0, -1.0}) {
        PointDefinition p;
        p.name = std::string(side == 0 ? "l" : "r") + std::to_string(i++);
        p.group = side == 0 ? ContactGroup::kLeftFoot : ContactGroup::kRightFoot;
        p.frame = side == 0 ? d.frames.left_sole : d.frames.right_sole;
        p.point = Eigen::Vector3d(c.x() + sx * hl, c.y() + sy * hw, -d.sole.face_below_frame);
        out.push_back(p);
      }
    }
  }
  if (seat) {
    int i = 0;
    for (const auto& s : seat->points) {
      PointDefinition p;
      p.name = "s" + std::to_string(i++);
      p.group = ContactGroup::kSeat;
      p.frame = s.frame;
      p.point = s.point;
      out.push_back(p);
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------------------
// Shared data: the layout of x, the per-knot kinematics.

struct Collocation::Impl {
  const model::RobotModel& model;
  const model::RobotDescription& desc;
  const MotionSpec& spec;
  MotionPlan plan;
  CollocationOptions options;
  int K = 0, nx = 0, nq = 0, nv = 0, nj = 0;
  double mass = 0.0, mg = 0.0;
  std::vector<int> opt_joints;   // configuration indices of the optimised joints
  std::vector<int> joint_col;    // per configuration joint: column in x_k or -1
  Eigen::Matrix3d R_ref = Eigen::Matrix3d::Identity();
  Eigen::VectorXd q_template;    // frozen joints at home
  std::vector<PointDefinition> points;
  std::vector<model::FrameId> point_frame;
  std::vector<int> point_seg;
  int force_offset = 0, n = 0;
  std::vector<std::vector<int>> force_index;  // [k][i]: offset of phi_ki or -1
  // Tree.
  int nseg = 0;
  std::vector<int> seg_col;                    // column of a segment's joint in x_k (-1: base or frozen)
  std::vector<std::vector<int>> ancestors;     // joint segments strictly between the base and s
  std::vector<std::vector<int>> subtree;       // s and everything below
  std::vector<std::vector<bool>> in_subtree;   // [s][t]
  model::FrameId sole_frame[2] = {-1, -1}, chest_frame = -1;
  std::vector<int> torque_joints;              // configuration indices with a finite effort, optimised
  std::vector<int> torque_seg;
  Eigen::Vector3d chest_up = Eigen::Vector3d::UnitZ();  // chest's home up axis in the chest frame
  // Column masks (within x_k) of the structural nonzeros of frame Jacobians.
  std::vector<int> cols_of_frame(model::FrameId f) const {
    std::vector<int> c = {0, 1, 2, 3, 4, 5};
    for (int s = model.tree().frame_segment[static_cast<size_t>(f)]; s > 0; s = model.tree().parent[static_cast<size_t>(s)]) {
      if (seg_col[static_cast<size_t>(s)] >= 0) c.push_back(seg_col[static_cast<size_t>(s)]);
    }
    std::sort(c.begin(), c.end());
    return c;
  }
  std::vector<int> all_cols() const {
    std::vector<int> c(static_cast<size_t>(nx));
    for (int i = 0; i < nx; ++i) c[static_cast<size_t>(i)] = i;
    return c;
  }

  struct KnotCache {
    Eigen::VectorXd q;
    model::KinematicsData data;
    Eigen::Matrix3d Jl = Eigen::Matrix3d::Identity();
    Eigen::Vector3d com = Eigen::Vector3d::Zero();
    Eigen::MatrixXd Jcom;                 // 3 x nx
    Eigen::Isometry3d sole[2];
    Eigen::MatrixXd Jsole[2];             // 6 x nx
    Eigen::Matrix3d R_chest = Eigen::Matrix3d::Identity();
    Eigen::MatrixXd Jchest;               // 3 x nx (angular)
    std::vector<Eigen::Vector3d> p;       // per point, world
    std::vector<Eigen::MatrixXd> Jp;      // per point, 3 x nx
    std::vector<Eigen::Vector3d> axis, origin, first_moment;  // per segment, world
    std::vector<double> sub_mass;
  };
  std::vector<KnotCache> cache;
  qp::Nlp nlp;
  Eigen::VectorXd zero_v;
  Eigen::MatrixXd Jr6;
  Eigen::MatrixXd J6, J3;  // scratch (nv columns)
  std::map<model::FrameId, int> point_frames;  // distinct frames of the points -> slot
  std::vector<Eigen::Isometry3d> scratch_pose;
  std::vector<Eigen::MatrixXd> scratch_J;

  Impl(const model::RobotModel& m, const model::RobotDescription& d, const MotionSpec& s, const MotionPlan& p,
       const CollocationOptions& o)
      : model(m), desc(d), spec(s), plan(p), options(o) {}

  [[nodiscard]] int qOffset(int k) const { return k * nx; }

  void reduce(const Eigen::MatrixXd& J, const Eigen::Matrix3d& Jl, Eigen::Ref<Eigen::MatrixXd> out) const {
    out.leftCols<3>() = J.leftCols<3>();
    out.middleCols<3>(3).noalias() = J.middleCols<3>(3) * Jl;
    for (size_t i = 0; i < opt_joints.size(); ++i) out.col(6 + static_cast<Eigen::Index>(i)) = J.col(6 + opt_joints[i]);
  }

  void toConfiguration(const Eigen::Ref<const Eigen::VectorXd>& xk, Eigen::Ref<Eigen::VectorXd> q) const {
    q = q_template;
    q.head<3>() = xk.head<3>();
    const Eigen::Vector3d r = xk.segment<3>(3);
    q.segment<4>(3) = Eigen::Quaterniond(trajectory::expSO3(r) * R_ref).normalized().coeffs();
    for (size_t i = 0; i < opt_joints.size(); ++i) q[7 + opt_joints[i]] = xk[6 + static_cast<Eigen::Index>(i)];
  }

  void fromConfiguration(const Eigen::Ref<const Eigen::VectorXd>& q, Eigen::Ref<Eigen::VectorXd> xk) const {
    xk.head<3>() = q.head<3>();
    const Eigen::Matrix3d R = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix();
    xk.segment<3>(3) = trajectory::logSO3(R * R_ref.transpose());
    for (size_t i = 0; i < opt_joints.size(); ++i) xk[6 + static_cast<Eigen::Index>(i)] = q[7 + opt_joints[i]];
  }

  void prepareKnot(const Eigen::Ref<const Eigen::VectorXd>& x, int k) {
    KnotCache& c = cache[static_cast<size_t>(k)];
    const auto xk = x.segment(qOffset(k), nx);
    toConfiguration(xk, c.q);
    c.Jl = trajectory::leftJacobianSO3(xk.segment<3>(3));
    c.data.update(model, c.q, zero_v);
    c.com = c.data.com();
    c.data.comJacobian(model, J3);
    reduce(J3, c.Jl, c.Jcom);
    for (int side = 0; side < 2; ++side) {
      c.sole[side] = c.data.framePose(model, sole_frame[side]);
      c.data.frameJacobian(model, sole_frame[side], J6);
      reduce(J6, c.Jl, c.Jsole[side]);
    }
    c.R_chest = c.data.framePose(model, chest_frame).linear();
    c.data.frameJacobian(model, chest_frame, J6);
    reduce(J6, c.Jl, Jr6);
    c.Jchest = Jr6.bottomRows<3>();
    for (const auto& [frame, slot] : point_frames) {
      scratch_pose[static_cast<size_t>(slot)] = c.data.framePose(model, frame);
      c.data.frameJacobian(model, frame, J6);
      reduce(J6, c.Jl, scratch_J[static_cast<size_t>(slot)]);
    }
    for (size_t i = 0; i < points.size(); ++i) {
      const int slot = point_frames.at(point_frame[i]);
      const Eigen::Isometry3d& T = scratch_pose[static_cast<size_t>(slot)];
      const Eigen::MatrixXd& Jf = scratch_J[static_cast<size_t>(slot)];
      const Eigen::Vector3d d = T.linear() * points[i].point;
      c.p[i] = T.translation() + d;
      c.Jp[i] = Jf.topRows<3>() - skew(d) * Jf.bottomRows<3>();
    }
    // Tree quantities for the quasi-static torques: world axes, origins, subtree mass and first moment.
    const auto& tree = model.tree();
    for (int s = 0; s < nseg; ++s) {
      const Eigen::Isometry3d& T = c.data.segmentPose(s);
      c.axis[static_cast<size_t>(s)] = T.linear() * tree.axis[static_cast<size_t>(s)];
      c.origin[static_cast<size_t>(s)] = T.translation();
      c.first_moment[static_cast<size_t>(s)] = tree.mass[static_cast<size_t>(s)] * (T * tree.com[static_cast<size_t>(s)]);
      c.sub_mass[static_cast<size_t>(s)] = tree.mass[static_cast<size_t>(s)];
    }
    for (int s = nseg - 1; s > 0; --s) {
      const int p = tree.parent[static_cast<size_t>(s)];
      c.first_moment[static_cast<size_t>(p)] += c.first_moment[static_cast<size_t>(s)];
      c.sub_mass[static_cast<size_t>(p)] += c.sub_mass[static_cast<size_t>(s)];
    }
  }

  void prepare(const Eigen::VectorXd& x) {
    for (int k = 0; k < K; ++k) prepareKnot(x, k);
  }

  [[nodiscard]] bool active(int k, int i) const { return force_index[static_cast<size_t>(k)][static_cast<size_t>(i)] >= 0; }
  [[nodiscard]] Eigen::Vector3d phi(const Eigen::Ref<const Eigen::VectorXd>& x, int k, int i) const {
    return x.segment<3>(force_index[static_cast<size_t>(k)][static_cast<size_t>(i)]);
  }
};

// ---------------------------------------------------------------------------------------------------------------
// Constraint and cost blocks.

namespace {

using Impl = Collocation::Impl;

/// Rows g = A x with constant A (triplets) and bounds.
class LinearSet final : public qp::ConstraintSet {
 public:
  struct Triplet {
    int row, col;
    double value;
  };
  LinearSet(std::string name, int rows, std::vector<Triplet> t, Eigen::VectorXd lo, Eigen::VectorXd hi)
      : ConstraintSet(std::move(name), rows), t_(std::move(t)), lo_(std::move(lo)), hi_(std::move(hi)) {}
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (const auto& t : t_) e.emplace_back(t.row, t.col);
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    lo = lo_;
    hi = hi_;
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) override {
    g.setZero();
    for (const auto& t : t_) g[t.row] += t.value * x[t.col];
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    for (size_t k = 0; k < t_.size(); ++k) v[static_cast<Eigen::Index>(k)] = t_[k].value;
  }

 private:
  std::vector<Triplet> t_;
  Eigen::VectorXd lo_, hi_;
};

/// Residuals r = A x - b with constant A.
class LinearCost final : public qp::CostTerm {
 public:
  LinearCost(std::string name, int rows, double weight, std::vector<LinearSet::Triplet> t, Eigen::VectorXd b)
      : CostTerm(std::move(name), rows, weight), t_(std::move(t)), b_(std::move(b)) {}
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (const auto& t : t_) e.emplace_back(t.row, t.col);
  }
  void residuals(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> r) override {
    r = -b_;
    for (const auto& t : t_) r[t.row] += t.value * x[t.col];
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    for (size_t k = 0; k < t_.size(); ++k) v[static_cast<Eigen::Index>(k)] = t_[k].value;
  }

 private:
  std::vector<LinearSet::Triplet> t_;
  Eigen::VectorXd b_;
};

/// Newton-Euler balance, 6 rows per knot.
class NewtonEuler final : public qp::ConstraintSet {
 public:
  explicit NewtonEuler(Impl& d) : ConstraintSet("newton_euler", 6 * d.K), d_(d) {}
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (int k = 0; k < d_.K; ++k) {
      const int r0 = 6 * k;
      if (interior(k)) {
        for (int kk : {k - 1, k, k + 1}) {
          for (int row = 0; row < 3; ++row) {
            for (int c = 0; c < d_.nx; ++c) e.emplace_back(r0 + row, d_.qOffset(kk) + c);
          }
        }
      }
      for (int row = 3; row < 6; ++row) {
        for (int c = 0; c < d_.nx; ++c) e.emplace_back(r0 + row, d_.qOffset(k) + c);
      }
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (!d_.active(k, static_cast<int>(i))) continue;
        const int f = d_.force_index[static_cast<size_t>(k)][i];
        for (int a = 0; a < 3; ++a) e.emplace_back(r0 + a, f + a);
        for (int row = 0; row < 3; ++row) {
          for (int a = 0; a < 3; ++a) {
            if (row != a) e.emplace_back(r0 + 3 + row, f + a);  // [p - c]x has a zero diagonal
          }
        }
      }
    }
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    lo.setZero();
    hi.setZero();
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) override {
    const double s = 1.0 / (kGravity * d_.plan.h * d_.plan.h);
    for (int k = 0; k < d_.K; ++k) {
      const auto& c = d_.cache[static_cast<size_t>(k)];
      Eigen::Vector3d lin = Eigen::Vector3d::UnitZ(), ang = Eigen::Vector3d::Zero();
      if (interior(k)) {
        lin += s * (d_.cache[static_cast<size_t>(k + 1)].com - 2.0 * c.com + d_.cache[static_cast<size_t>(k - 1)].com);
      }
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (!d_.active(k, static_cast<int>(i))) continue;
        const Eigen::Vector3d f = d_.phi(x, k, static_cast<int>(i));
        lin -= f;
        ang += (c.p[i] - c.com).cross(f);
      }
      g.segment<3>(6 * k) = lin;
      g.segment<3>(6 * k + 3) = ang / kMomentLength;
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> v) override {
    const double s = 1.0 / (kGravity * d_.plan.h * d_.plan.h);
    Eigen::Index n = 0;
    Eigen::MatrixXd A(3, d_.nx);
    for (int k = 0; k < d_.K; ++k) {
      const auto& c = d_.cache[static_cast<size_t>(k)];
      if (interior(k)) {
        for (int kk : {k - 1, k, k + 1}) {
          const double w = kk == k ? -2.0 * s : s;
          const auto& J = d_.cache[static_cast<size_t>(kk)].Jcom;
          for (int row = 0; row < 3; ++row) {
            for (int col = 0; col < d_.nx; ++col) v[n++] = w * J(row, col);
          }
        }
      }
      A.setZero();
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (!d_.active(k, static_cast<int>(i))) continue;
        const Eigen::Vector3d f = d_.phi(x, k, static_cast<int>(i));
        A.noalias() -= skew(f) * (c.Jp[i] - c.Jcom);
      }
      A /= kMomentLength;
      for (int row = 0; row < 3; ++row) {
        for (int col = 0; col < d_.nx; ++col) v[n++] = A(row, col);
      }
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (!d_.active(k, static_cast<int>(i))) continue;
        for (int a = 0; a < 3; ++a) v[n++] = -1.0;
        const Eigen::Matrix3d S = skew(c.p[i] - c.com) / kMomentLength;
        for (int row = 0; row < 3; ++row) {
          for (int a = 0; a < 3; ++a) {
            if (row != a) v[n++] = S(row, a);
          }
        }
      }
    }
  }
  // Second-order part: the bilinear (q, phi) block of lambda_ang . ((p - c) x phi) / L.
  void hessianPattern(std::vector<Entry>& e) const override {
    for (int k = 0; k < d_.K; ++k) {
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (!d_.active(k, static_cast<int>(i))) continue;
        const int f = d_.force_index[static_cast<size_t>(k)][i];
        for (int a = 0; a < 3; ++a) {
          for (int col = 0; col < d_.nx; ++col) e.emplace_back(f + a, d_.qOffset(k) + col);
        }
      }
    }
  }
  void hessian(const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>& lambda,
               Eigen::Ref<Eigen::VectorXd> v) override {
    Eigen::Index n = 0;
    for (int k = 0; k < d_.K; ++k) {
      const auto& c = d_.cache[static_cast<size_t>(k)];
      const Eigen::Matrix3d L = skew(lambda.segment<3>(6 * k + 3)) / kMomentLength;
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (!d_.active(k, static_cast<int>(i))) continue;
        const Eigen::MatrixXd B = L * (c.Jp[i] - c.Jcom);
        for (int a = 0; a < 3; ++a) {
          for (int col = 0; col < d_.nx; ++col) v[n++] = B(a, col);
        }
      }
    }
  }

 private:
  [[nodiscard]] bool interior(int k) const { return k > 0 && k + 1 < d_.K; }
  Impl& d_;
};

/// Sole orientation rows: R02, R12 (z axis vertical), heading R10 cos(psi) - R00 sin(psi).
void orientationRows(const Eigen::Matrix3d& R, const Eigen::MatrixXd& J, double psi, Eigen::Ref<Eigen::Vector3d> g,
                     Eigen::Ref<Eigen::MatrixXd> rows) {
  const Eigen::Vector3d r0 = R.col(0), r2 = R.col(2);
  g << R(0, 2), R(1, 2), R(1, 0) * std::cos(psi) - R(0, 0) * std::sin(psi);
  const auto Ja = J.bottomRows<3>();
  rows.row(0) = r2.cross(Eigen::Vector3d::UnitX()).transpose() * Ja;
  rows.row(1) = r2.cross(Eigen::Vector3d::UnitY()).transpose() * Ja;
  rows.row(2) = (std::cos(psi) * r0.cross(Eigen::Vector3d::UnitY()) - std::sin(psi) * r0.cross(Eigen::Vector3d::UnitX()))
                    .transpose() *
                Ja;
}

double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

/// Stance soles: 6 rows per foot in contact and knot.
class ContactPose final : public qp::ConstraintSet {
 public:
  struct Row {
    int k, side;
  };
  ContactPose(Impl& d, std::vector<Row> rows)
      : ConstraintSet("contact_pose", 6 * static_cast<int>(rows.size())), d_(d), rows_(std::move(rows)) {
    for (int side = 0; side < 2; ++side) cols_[side] = d_.cols_of_frame(d_.sole_frame[side]);
  }
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      for (int row = 0; row < 6; ++row) {
        for (int c : cols_[rows_[r].side]) e.emplace_back(6 * static_cast<int>(r) + row, d_.qOffset(rows_[r].k) + c);
      }
    }
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    lo.setZero();
    hi.setZero();
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> g) override {
    Eigen::MatrixXd rows(3, d_.nx);
    for (size_t r = 0; r < rows_.size(); ++r) {
      const auto& c = d_.cache[static_cast<size_t>(rows_[r].k)];
      const Eigen::Isometry3d& T = c.sole[rows_[r].side];
      const Eigen::Isometry3d& target = d_.plan.sole_target[static_cast<size_t>(rows_[r].k)][static_cast<size_t>(rows_[r].side)];
      g.segment<3>(6 * static_cast<Eigen::Index>(r)) = T.translation() - target.translation();
      Eigen::Vector3d o;
      orientationRows(T.linear(), c.Jsole[rows_[r].side], yawOf(target.linear()), o, rows);
      g.segment<3>(6 * static_cast<Eigen::Index>(r) + 3) = o;
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    Eigen::Index n = 0;
    Eigen::MatrixXd rows(3, d_.nx);
    Eigen::Vector3d o;
    for (const auto& rr : rows_) {
      const auto& c = d_.cache[static_cast<size_t>(rr.k)];
      const Eigen::MatrixXd& J = c.Jsole[rr.side];
      const Eigen::Isometry3d& target = d_.plan.sole_target[static_cast<size_t>(rr.k)][static_cast<size_t>(rr.side)];
      orientationRows(c.sole[rr.side].linear(), J, yawOf(target.linear()), o, rows);
      for (int row = 0; row < 6; ++row) {
        for (int col : cols_[rr.side]) v[n++] = row < 3 ? J(row, col) : rows(row - 3, col);
      }
    }
  }

 private:
  Impl& d_;
  std::vector<Row> rows_;
  std::vector<int> cols_[2];
};

/// Swing soles: flat, heading, clearance (4 rows per swing knot).
class Swing final : public qp::ConstraintSet {
 public:
  struct Row {
    int k, side;
    double psi, z_min;
  };
  Swing(Impl& d, std::vector<Row> rows) : ConstraintSet("swing", 4 * static_cast<int>(rows.size())), d_(d), rows_(std::move(rows)) {
    for (int side = 0; side < 2; ++side) cols_[side] = d_.cols_of_frame(d_.sole_frame[side]);
  }
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      for (int row = 0; row < 4; ++row) {
        for (int c : cols_[rows_[r].side]) e.emplace_back(4 * static_cast<int>(r) + row, d_.qOffset(rows_[r].k) + c);
      }
    }
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      const Eigen::Index b = 4 * static_cast<Eigen::Index>(r);
      lo.segment<3>(b).setZero();
      hi.segment<3>(b).setZero();
      lo[b + 3] = rows_[r].z_min;
      hi[b + 3] = kInf;
    }
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> g) override {
    Eigen::MatrixXd rows(3, d_.nx);
    Eigen::Vector3d o;
    for (size_t r = 0; r < rows_.size(); ++r) {
      const auto& c = d_.cache[static_cast<size_t>(rows_[r].k)];
      orientationRows(c.sole[rows_[r].side].linear(), c.Jsole[rows_[r].side], rows_[r].psi, o, rows);
      g.segment<3>(4 * static_cast<Eigen::Index>(r)) = o;
      g[4 * static_cast<Eigen::Index>(r) + 3] = c.sole[rows_[r].side].translation().z();
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    Eigen::Index n = 0;
    Eigen::MatrixXd rows(3, d_.nx);
    Eigen::Vector3d o;
    for (const auto& rr : rows_) {
      const auto& c = d_.cache[static_cast<size_t>(rr.k)];
      const Eigen::MatrixXd& J = c.Jsole[rr.side];
      orientationRows(c.sole[rr.side].linear(), J, rr.psi, o, rows);
      for (int row = 0; row < 4; ++row) {
        for (int col : cols_[rr.side]) v[n++] = row < 3 ? rows(row, col) : J(2, col);
      }
    }
  }

 private:
  Impl& d_;
  std::vector<Row> rows_;
  std::vector<int> cols_[2];
};

/// Point position rows: the component of a point's world position along a direction, within bounds.
class PointRows final : public qp::ConstraintSet {
 public:
  struct Row {
    int k, point;
    Eigen::Vector3d direction;
    double lo, hi;
  };
  PointRows(Impl& d, std::string name, std::vector<Row> rows)
      : ConstraintSet(std::move(name), static_cast<int>(rows.size())), d_(d), rows_(std::move(rows)) {
    for (const auto& r : rows_) {
      if (cols_.count(r.point) == 0) cols_[r.point] = d_.cols_of_frame(d_.point_frame[static_cast<size_t>(r.point)]);
    }
  }
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      for (int c : cols_.at(rows_[r].point)) e.emplace_back(static_cast<int>(r), d_.qOffset(rows_[r].k) + c);
    }
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      lo[static_cast<Eigen::Index>(r)] = rows_[r].lo;
      hi[static_cast<Eigen::Index>(r)] = rows_[r].hi;
    }
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> g) override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      g[static_cast<Eigen::Index>(r)] =
          rows_[r].direction.dot(d_.cache[static_cast<size_t>(rows_[r].k)].p[static_cast<size_t>(rows_[r].point)]);
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    Eigen::Index n = 0;
    for (const auto& r : rows_) {
      const Eigen::RowVectorXd jr =
          r.direction.transpose() * d_.cache[static_cast<size_t>(r.k)].Jp[static_cast<size_t>(r.point)];
      for (int c : cols_.at(r.point)) v[n++] = jr[c];
    }
  }

 private:
  Impl& d_;
  std::vector<Row> rows_;
  std::map<int, std::vector<int>> cols_;
};

/// CoM rows at chosen knots (coordinates a), within bounds.
class ComRows final : public qp::ConstraintSet {
 public:
  struct Row {
    int k, axis;
    double lo, hi;
  };
  ComRows(Impl& d, std::string name, std::vector<Row> rows)
      : ConstraintSet(std::move(name), static_cast<int>(rows.size())), d_(d), rows_(std::move(rows)) {}
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      for (int c = 0; c < d_.nx; ++c) e.emplace_back(static_cast<int>(r), d_.qOffset(rows_[r].k) + c);
    }
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      lo[static_cast<Eigen::Index>(r)] = rows_[r].lo;
      hi[static_cast<Eigen::Index>(r)] = rows_[r].hi;
    }
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> g) override {
    for (size_t r = 0; r < rows_.size(); ++r) g[static_cast<Eigen::Index>(r)] = d_.cache[static_cast<size_t>(rows_[r].k)].com[rows_[r].axis];
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    Eigen::Index n = 0;
    for (const auto& r : rows_) {
      for (int c = 0; c < d_.nx; ++c) v[n++] = d_.cache[static_cast<size_t>(r.k)].Jcom(r.axis, c);
    }
  }

 private:
  Impl& d_;
  std::vector<Row> rows_;
};

/// Quasi-static joint torques (one row per knot and limited joint), scaled by the limit.
class Torque final : public qp::ConstraintSet {
 public:
  explicit Torque(Impl& d) : ConstraintSet("torque", d.K * static_cast<int>(d.torque_joints.size())), d_(d) {
    const int nt = static_cast<int>(d_.torque_joints.size());
    for (int t = 0; t < nt; ++t) {
      const int s = d_.torque_seg[static_cast<size_t>(t)];
      JointCols jc;
      for (int a : d_.ancestors[static_cast<size_t>(s)]) {
        if (d_.seg_col[static_cast<size_t>(a)] >= 0) jc.ancestors.push_back(a);
      }
      for (int b : d_.subtree[static_cast<size_t>(s)]) {
        if (d_.seg_col[static_cast<size_t>(b)] >= 0) jc.descendants.push_back(b);
      }
      cols_.push_back(jc);
    }
  }
  void jacobianPattern(std::vector<Entry>& e) const override {
    const int nt = static_cast<int>(d_.torque_joints.size());
    for (int k = 0; k < d_.K; ++k) {
      for (int t = 0; t < nt; ++t) {
        const int row = k * nt + t;
        const int q0 = d_.qOffset(k);
        for (int a = 3; a < 6; ++a) e.emplace_back(row, q0 + a);
        for (int a : cols_[static_cast<size_t>(t)].ancestors) e.emplace_back(row, q0 + d_.seg_col[static_cast<size_t>(a)]);
        for (int b : cols_[static_cast<size_t>(t)].descendants) e.emplace_back(row, q0 + d_.seg_col[static_cast<size_t>(b)]);
        for (int i : pointsBelow(k, t)) {
          const int f = d_.force_index[static_cast<size_t>(k)][static_cast<size_t>(i)];
          for (int a = 0; a < 3; ++a) e.emplace_back(row, f + a);
        }
      }
    }
  }
  void bounds(Eigen::Ref<Eigen::VectorXd> lo, Eigen::Ref<Eigen::VectorXd> hi) const override {
    lo.setConstant(-d_.spec.torque_fraction);
    hi.setConstant(d_.spec.torque_fraction);
  }
  void evaluate(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> g) override {
    const int nt = static_cast<int>(d_.torque_joints.size());
    const Eigen::Vector3d grav(0.0, 0.0, -kGravity);
    for (int k = 0; k < d_.K; ++k) {
      const auto& c = d_.cache[static_cast<size_t>(k)];
      for (int t = 0; t < nt; ++t) {
        const int s = d_.torque_seg[static_cast<size_t>(t)];
        const Eigen::Vector3d& a = c.axis[static_cast<size_t>(s)];
        const Eigen::Vector3d& o = c.origin[static_cast<size_t>(s)];
        const Eigen::Vector3d u = c.first_moment[static_cast<size_t>(s)] - c.sub_mass[static_cast<size_t>(s)] * o;
        Eigen::Vector3d w = u.cross(grav);
        for (int i : pointsBelow(k, t)) w += (c.p[static_cast<size_t>(i)] - o).cross(d_.mg * d_.phi(x, k, i));
        g[k * nt + t] = -a.dot(w) / limit(t);
      }
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> v) override {
    const int nt = static_cast<int>(d_.torque_joints.size());
    const Eigen::Vector3d grav(0.0, 0.0, -kGravity);
    Eigen::Index n = 0;
    std::vector<Eigen::Vector3d> f(d_.points.size());
    for (int k = 0; k < d_.K; ++k) {
      const auto& c = d_.cache[static_cast<size_t>(k)];
      for (size_t i = 0; i < d_.points.size(); ++i) {
        if (d_.active(k, static_cast<int>(i))) f[i] = d_.mg * d_.phi(x, k, static_cast<int>(i));
      }
      for (int t = 0; t < nt; ++t) {
        const double sc = 1.0 / limit(t);
        const int s = d_.torque_seg[static_cast<size_t>(t)];
        const Eigen::Vector3d& a = c.axis[static_cast<size_t>(s)];
        const Eigen::Vector3d& o = c.origin[static_cast<size_t>(s)];
        const Eigen::Vector3d u = c.first_moment[static_cast<size_t>(s)] - c.sub_mass[static_cast<size_t>(s)] * o;
        const std::vector<int> below = pointsBelow(k, t);
        // d tau / d omega for a rotation of the whole subtree with its axis (ancestors, the base).
        Eigen::Vector3d wG = u.dot(grav) * a - a.dot(grav) * u;
        for (int i : below) {
          const Eigen::Vector3d r = c.p[static_cast<size_t>(i)] - o;
          wG += r.dot(f[static_cast<size_t>(i)]) * a - a.dot(f[static_cast<size_t>(i)]) * r;
        }
        const Eigen::Vector3d wr = c.Jl.transpose() * wG;
        for (int j = 0; j < 3; ++j) v[n++] = sc * wr[j];
        for (int anc : cols_[static_cast<size_t>(t)].ancestors) v[n++] = sc * wG.dot(c.axis[static_cast<size_t>(anc)]);
        for (int b : cols_[static_cast<size_t>(t)].descendants) {
          const Eigen::Vector3d& ab = c.axis[static_cast<size_t>(b)];
          const Eigen::Vector3d& ob = c.origin[static_cast<size_t>(b)];
          const Eigen::Vector3d ub = c.first_moment[static_cast<size_t>(b)] - c.sub_mass[static_cast<size_t>(b)] * ob;
          Eigen::Vector3d w = ab.cross(ub).cross(grav);
          for (int i : below) {
            if (!d_.in_subtree[static_cast<size_t>(b)][static_cast<size_t>(d_.point_seg[static_cast<size_t>(i)])]) continue;
            w += ab.cross(c.p[static_cast<size_t>(i)] - ob).cross(f[static_cast<size_t>(i)]);
          }
          v[n++] = -sc * a.dot(w);
        }
        for (int i : below) {
          const Eigen::Vector3d dphi = -d_.mg * a.cross(c.p[static_cast<size_t>(i)] - o);
          for (int j = 0; j < 3; ++j) v[n++] = sc * dphi[j];
        }
      }
    }
  }

 private:
  struct JointCols {
    std::vector<int> ancestors, descendants;
  };
  [[nodiscard]] double limit(int t) const { return d_.model.limits().effort[d_.torque_joints[static_cast<size_t>(t)]]; }
  [[nodiscard]] std::vector<int> pointsBelow(int k, int t) const {
    std::vector<int> out;
    const int s = d_.torque_seg[static_cast<size_t>(t)];
    for (size_t i = 0; i < d_.points.size(); ++i) {
      if (d_.active(k, static_cast<int>(i)) && d_.in_subtree[static_cast<size_t>(s)][static_cast<size_t>(d_.point_seg[i])]) {
        out.push_back(static_cast<int>(i));
      }
    }
    return out;
  }
  Impl& d_;
  std::vector<JointCols> cols_;
};

/// Torso tilt: the horizontal part of the chest's home up axis, 2 residuals per knot.
class TorsoTilt final : public qp::CostTerm {
 public:
  TorsoTilt(Impl& d, double weight) : CostTerm("torso_tilt", 2 * d.K, weight), d_(d), cols_(d.cols_of_frame(d.chest_frame)) {}
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (int k = 0; k < d_.K; ++k) {
      for (int row = 0; row < 2; ++row) {
        for (int c : cols_) e.emplace_back(2 * k + row, d_.qOffset(k) + c);
      }
    }
  }
  void residuals(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> r) override {
    const double s = std::sqrt(d_.plan.h);
    for (int k = 0; k < d_.K; ++k) {
      const Eigen::Vector3d w = d_.cache[static_cast<size_t>(k)].R_chest * d_.chest_up;
      r[2 * k] = s * w.x();
      r[2 * k + 1] = s * w.y();
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    const double s = std::sqrt(d_.plan.h);
    Eigen::Index n = 0;
    for (int k = 0; k < d_.K; ++k) {
      const auto& c = d_.cache[static_cast<size_t>(k)];
      const Eigen::Vector3d w = c.R_chest * d_.chest_up;
      for (int row = 0; row < 2; ++row) {
        const Eigen::RowVectorXd jr = s * w.cross(Eigen::Vector3d::Unit(row)).transpose() * c.Jchest;
        for (int col : cols_) v[n++] = jr[col];
      }
    }
  }

 private:
  Impl& d_;
  std::vector<int> cols_;
};

/// Tracking of a frame position (soles) or the CoM height: residual sqrt(h) (value - reference).
class Tracking final : public qp::CostTerm {
 public:
  struct Row {
    int k;
    int side;      // 0, 1: sole; -1: CoM
    int axis;
    double reference;
  };
  Tracking(Impl& d, std::string name, double weight, std::vector<Row> rows)
      : CostTerm(std::move(name), static_cast<int>(rows.size()), weight), d_(d), rows_(std::move(rows)) {
    for (int side = 0; side < 2; ++side) cols_[side] = d_.cols_of_frame(d_.sole_frame[side]);
    cols_com_ = d_.all_cols();
  }
  void jacobianPattern(std::vector<Entry>& e) const override {
    for (size_t r = 0; r < rows_.size(); ++r) {
      for (int c : cols(rows_[r])) e.emplace_back(static_cast<int>(r), d_.qOffset(rows_[r].k) + c);
    }
  }
  void residuals(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> r) override {
    const double s = std::sqrt(d_.plan.h);
    for (size_t i = 0; i < rows_.size(); ++i) {
      const auto& c = d_.cache[static_cast<size_t>(rows_[i].k)];
      const double value = rows_[i].side < 0 ? c.com[rows_[i].axis] : c.sole[rows_[i].side].translation()[rows_[i].axis];
      r[static_cast<Eigen::Index>(i)] = s * (value - rows_[i].reference);
    }
  }
  void jacobian(const Eigen::Ref<const Eigen::VectorXd>&, Eigen::Ref<Eigen::VectorXd> v) override {
    const double s = std::sqrt(d_.plan.h);
    Eigen::Index n = 0;
    for (const auto& row : rows_) {
      const auto& c = d_.cache[static_cast<size_t>(row.k)];
      for (int col : cols(row)) v[n++] = s * (row.side < 0 ? c.Jcom(row.axis, col) : c.Jsole[row.side](row.axis, col));
    }
  }

 private:
  [[nodiscard]] const std::vector<int>& cols(const Row& r) const { return r.side < 0 ? cols_com_ : cols_[r.side]; }
  Impl& d_;
  std::vector<Row> rows_;
  std::vector<int> cols_[2];
  std::vector<int> cols_com_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------------------------

Collocation::Collocation(const model::RobotModel& model, const model::RobotDescription& description,
                         const MotionSpec& spec, const MotionPlan& plan, const CollocationOptions& options)
    : impl_(std::make_unique<Impl>(model, description, spec, plan, options)) {
  Impl& d = *impl_;
  MotionPlan& p = d.plan;
  if (options.max_knots > 0 && options.max_knots < p.knots) {
    const int Kc = options.max_knots;
    p.knots = Kc;
    p.phase_of_knot.resize(static_cast<size_t>(Kc));
    p.contact.resize(static_cast<size_t>(Kc));
    p.sole_target.resize(static_cast<size_t>(Kc));
    p.transition.resize(static_cast<size_t>(Kc));
    std::vector<SwingPlan> kept;
    for (const auto& s : p.swings) {
      if (s.last + 1 < Kc) {
        kept.push_back(s);
      } else if (s.first - 1 < Kc) {
        throw std::invalid_argument("Collocation: max_knots cuts through a swing");
      }
    }
    p.swings = kept;
    p.end_fixed = false;
    p.end_com_centred = false;
    p.rise_last = std::min(p.rise_last, Kc - 1);
  }
  d.K = p.knots;
  d.nq = model.nq();
  d.nv = model.nv();
  d.nj = model.nj();
  d.mass = model.totalMass();
  d.mg = d.mass * kGravity;
  if (d.K < 3) throw std::invalid_argument("Collocation: needs at least 3 knots");
  if (p.q_start.size() != d.nq || p.q_home.size() != d.nq) throw std::invalid_argument("Collocation: plan has no start/home");

  // Optimised joints: all but the frozen ones.
  std::set<int> frozen;
  for (const auto& name : spec.frozen_joints) frozen.insert(model.jointIndex(name));
  for (const auto& name : options.extra_frozen_joints) frozen.insert(model.jointIndex(name));
  d.joint_col.assign(static_cast<size_t>(d.nj), -1);
  for (int j = 0; j < d.nj; ++j) {
    if (frozen.count(j) != 0) continue;
    d.joint_col[static_cast<size_t>(j)] = 6 + static_cast<int>(d.opt_joints.size());
    d.opt_joints.push_back(j);
  }
  d.nx = 6 + static_cast<int>(d.opt_joints.size());
  d.q_template = p.q_home;
  d.R_ref = Eigen::Quaterniond(p.q_start[6], p.q_start[3], p.q_start[4], p.q_start[5]).normalized().toRotationMatrix();

  // Points and frames.
  d.points = contactPoints(description, spec.contact_margin, p.seat);
  const auto& tree = model.tree();
  d.nseg = static_cast<int>(tree.parent.size());
  for (const auto& pt : d.points) {
    const model::FrameId f = model.frameId(pt.frame);
    d.point_frame.push_back(f);
    d.point_seg.push_back(tree.frame_segment[static_cast<size_t>(f)]);
    if (d.point_frames.count(f) == 0) {
      const int slot = static_cast<int>(d.point_frames.size());
      d.point_frames[f] = slot;
    }
  }
  d.scratch_pose.resize(d.point_frames.size());
  d.scratch_J.assign(d.point_frames.size(), Eigen::MatrixXd::Zero(6, d.nx));
  d.sole_frame[0] = model.frameId(description.frames.left_sole);
  d.sole_frame[1] = model.frameId(description.frames.right_sole);
  d.chest_frame = model.frameId(description.frames.torso);
  {
    model::KinematicsData kd = model.createData();
    kd.update(model, p.q_home, Eigen::VectorXd::Zero(d.nv));
    d.chest_up = kd.framePose(model, d.chest_frame).linear().transpose() * Eigen::Vector3d::UnitZ();
  }

  // Tree relations.
  d.seg_col.assign(static_cast<size_t>(d.nseg), -1);
  d.ancestors.assign(static_cast<size_t>(d.nseg), {});
  d.subtree.assign(static_cast<size_t>(d.nseg), {});
  d.in_subtree.assign(static_cast<size_t>(d.nseg), std::vector<bool>(static_cast<size_t>(d.nseg), false));
  for (int s = 0; s < d.nseg; ++s) {
    if (tree.joint[static_cast<size_t>(s)] >= 0) d.seg_col[static_cast<size_t>(s)] = d.joint_col[static_cast<size_t>(tree.joint[static_cast<size_t>(s)])];
    for (int a = tree.parent[static_cast<size_t>(s)]; a > 0; a = tree.parent[static_cast<size_t>(a)]) d.ancestors[static_cast<size_t>(s)].push_back(a);
    for (int a = s; a >= 0; a = tree.parent[static_cast<size_t>(a)]) {
      d.subtree[static_cast<size_t>(a)].push_back(s);
      d.in_subtree[static_cast<size_t>(a)][static_cast<size_t>(s)] = true;
    }
  }
  const auto& lim = model.limits();
  if (options.torque_limits) {
    for (int s = 1; s < d.nseg; ++s) {
      const int j = tree.joint[static_cast<size_t>(s)];
      if (j >= 0 && std::isfinite(lim.effort[j]) && d.joint_col[static_cast<size_t>(j)] >= 0) {
        d.torque_joints.push_back(j);
        d.torque_seg.push_back(s);
      }
    }
  }

  // Layout: all knot configurations, then the forces of the active points knot by knot.
  d.force_offset = d.K * d.nx;
  int off = d.force_offset;
  d.force_index.assign(static_cast<size_t>(d.K), std::vector<int>(d.points.size(), -1));
  for (int k = 0; k < d.K; ++k) {
    for (size_t i = 0; i < d.points.size(); ++i) {
      const int g = static_cast<int>(d.points[i].group);
      if (p.contact[static_cast<size_t>(k)][static_cast<size_t>(g)]) {
        d.force_index[static_cast<size_t>(k)][i] = off;
        off += 3;
      }
    }
  }
  d.n = off;

  // Caches.
  d.J6 = Eigen::MatrixXd::Zero(6, d.nv);
  d.J3 = Eigen::MatrixXd::Zero(3, d.nv);
  d.zero_v = Eigen::VectorXd::Zero(d.nv);
  d.Jr6 = Eigen::MatrixXd::Zero(6, d.nx);
  d.cache.resize(static_cast<size_t>(d.K));
  for (auto& c : d.cache) {
    c.q = p.q_home;
    c.data = model.createData();
    c.Jcom = Eigen::MatrixXd::Zero(3, d.nx);
    for (auto& J : c.Jsole) J = Eigen::MatrixXd::Zero(6, d.nx);
    c.Jchest = Eigen::MatrixXd::Zero(3, d.nx);
    c.p.assign(d.points.size(), Eigen::Vector3d::Zero());
    c.Jp.assign(d.points.size(), Eigen::MatrixXd::Zero(3, d.nx));
    c.axis.assign(static_cast<size_t>(d.nseg), Eigen::Vector3d::Zero());
    c.origin = c.axis;
    c.first_moment = c.axis;
    c.sub_mass.assign(static_cast<size_t>(d.nseg), 0.0);
  }

  // ---- variables and their bounds.
  qp::Nlp& nlp = d.nlp;
  Eigen::VectorXd xl = Eigen::VectorXd::Constant(d.K * d.nx, -kInf), xu = Eigen::VectorXd::Constant(d.K * d.nx, kInf);
  Eigen::VectorXd x_start(d.nx), x_end(d.nx), x_home(d.nx);
  d.fromConfiguration(p.q_start, x_start);
  d.fromConfiguration(p.q_home, x_home);
  if (p.end_fixed) d.fromConfiguration(p.q_end, x_end);
  for (int k = 0; k < d.K; ++k) {
    for (size_t i = 0; i < d.opt_joints.size(); ++i) {
      const int j = d.opt_joints[i];
      double lo = lim.lower[j] + spec.position_margin, hi = lim.upper[j] - spec.position_margin;
      // Never tighter than the configurations the motion must start or end at.
      lo = std::min({lo, x_start[6 + static_cast<Eigen::Index>(i)], x_home[6 + static_cast<Eigen::Index>(i)]});
      hi = std::max({hi, x_start[6 + static_cast<Eigen::Index>(i)], x_home[6 + static_cast<Eigen::Index>(i)]});
      xl[d.qOffset(k) + 6 + static_cast<int>(i)] = lo;
      xu[d.qOffset(k) + 6 + static_cast<int>(i)] = hi;
    }
  }
  // A fixed start (end) fixes the first (last) three knots: they are at rest (see `boundary`), and rows x_1 = x_0
  // on top of fixed variables would make the constraint Jacobian rank deficient (the stance rows at those knots
  // then have no free variable left).
  if (!p.start_free) {
    for (int k = 0; k < 3; ++k) {
      xl.segment(d.qOffset(k), d.nx) = x_start;
      xu.segment(d.qOffset(k), d.nx) = x_start;
    }
  }
  if (p.end_fixed) {
    for (int k = d.K - 3; k < d.K; ++k) {
      xl.segment(d.qOffset(k), d.nx) = x_end;
      xu.segment(d.qOffset(k), d.nx) = x_end;
    }
  }
  const Eigen::VectorXd x0q = Eigen::VectorXd::Zero(d.K * d.nx);
  nlp.addVariables("q", d.K * d.nx, xl, xu, x0q.cwiseMax(xl).cwiseMin(xu));
  const int nf = d.n - d.force_offset;
  Eigen::VectorXd fl = Eigen::VectorXd::Constant(nf, -kInf), fu = Eigen::VectorXd::Constant(nf, kInf);
  const double rate = spec.force_rate_limit / d.mg;
  for (int k = 0; k < d.K; ++k) {
    for (size_t i = 0; i < d.points.size(); ++i) {
      const int f = d.force_index[static_cast<size_t>(k)][i];
      if (f < 0) continue;
      const int o = f - d.force_offset;
      const int g = static_cast<int>(d.points[i].group);
      const bool foot = g < 2;
      fl[o + 2] = (foot && !p.transition[static_cast<size_t>(k)][static_cast<size_t>(g)] &&
                   p.contact[static_cast<size_t>(k)][0] && p.contact[static_cast<size_t>(k)][1])
                      ? spec.min_normal_force / d.mg
                      : 0.0;
      // First and last contact knots of a point (touch-down, lift-off).
      const bool edge = (k > 0 && d.force_index[static_cast<size_t>(k - 1)][i] < 0) ||
                        (k + 1 < d.K && d.force_index[static_cast<size_t>(k + 1)][i] < 0);
      if (edge) {
        // Unloaded at its first and last contact knots: the continuous trajectory between such a knot and the
        // neighbouring one without the contact is supported by the other contacts alone.
        for (int a = 0; a < 3; ++a) fl[o + a] = fu[o + a] = 0.0;
      }
    }
  }
  nlp.addVariables("phi", nf, fl, fu, Eigen::VectorXd::Zero(nf).cwiseMax(fl).cwiseMin(fu));

  // ---- constraint sets.
  nlp.addConstraintSet(std::make_shared<NewtonEuler>(d));
  {
    // Stance soles, and a swing's first and last knots (the sole still and already on its contact pose without
    // force: the foot leaves and lands between knots where it carries no load, so the continuous trajectory
    // between a loaded knot and a swing knot has the foot at rest).
    std::vector<ContactPose::Row> rows;
    for (int k = 0; k < d.K; ++k) {
      for (int side = 0; side < 2; ++side) {
        bool fixed = p.contact[static_cast<size_t>(k)][static_cast<size_t>(side)];
        for (const auto& sw : p.swings) fixed = fixed || (sw.side == side && (k == sw.first || k == sw.last));
        if (fixed) rows.push_back({k, side});
      }
    }
    for (const auto& sw : p.swings) {
      p.sole_target[static_cast<size_t>(sw.first)][static_cast<size_t>(sw.side)] = sw.lift_pose;
      p.sole_target[static_cast<size_t>(sw.last)][static_cast<size_t>(sw.side)] = sw.land_pose;
    }
    nlp.addConstraintSet(std::make_shared<ContactPose>(d, rows));
  }
  {
    std::vector<Swing::Row> rows;
    std::vector<Tracking::Row> track;
    for (const auto& s : p.swings) {
      const int n_swing = s.last - s.first + 2;  // intervals from lift (first - 1) to land (last + 1)
      const double psi0 = yawOf(s.lift_pose.linear()), psi1 = yawOf(s.land_pose.linear());
      for (int k = s.first + 1; k < s.last; ++k) {
        const double u = static_cast<double>(k - s.first + 1) / n_swing;
        const double m = minJerk(u);
        const double z0 = s.lift_pose.translation().z() + m * (s.land_pose.translation().z() - s.lift_pose.translation().z());
        const double zmin = std::max(z0 + swingProfile(s.height, u) - spec.swing_clearance_tolerance, z0);
        rows.push_back({k, s.side, psi0 + m * (psi1 - psi0), zmin});
        const Eigen::Vector3d ref = s.lift_pose.translation() + m * (s.land_pose.translation() - s.lift_pose.translation()) +
                                    Eigen::Vector3d(0.0, 0.0, swingProfile(s.height, u));
        for (int a = 0; a < 3; ++a) track.push_back({k, s.side, a, ref[a]});
      }
    }
    if (!rows.empty()) nlp.addConstraintSet(std::make_shared<Swing>(d, rows));
    if (!track.empty()) nlp.addCostTerm(std::make_shared<Tracking>(d, "swing_tracking", spec.weights.swing, track));
  }
  if (p.seat) {
    // While seated each seat point stays where it sits. Points on one frame are one rigid body: the first is held
    // in x, y, z, a second in z and across the line between them (along it the body's rigidity holds it already,
    // and a redundant row would make the constraint Jacobian rank deficient), further ones in z.
    std::vector<PointRows::Row> rows, clear;
    const double top = p.seat->box.top();
    std::map<std::string, std::vector<int>> by_frame;
    for (size_t i = 0; i < d.points.size(); ++i) {
      if (d.points[i].group == ContactGroup::kSeat) by_frame[d.points[i].frame].push_back(static_cast<int>(i));
    }
    for (const auto& [frame, ids] : by_frame) {
      for (size_t n = 0; n < ids.size(); ++n) {
        const int i = ids[n];
        const Eigen::Vector3d t = p.seat_targets[static_cast<size_t>(i - 8)];
        std::vector<Eigen::Vector3d> dirs;
        if (n == 0) {
          dirs = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
        } else {
          dirs = {Eigen::Vector3d::UnitZ()};
          if (n == 1) {
            const Eigen::Vector3d along = t - p.seat_targets[static_cast<size_t>(ids[0] - 8)];
            Eigen::Vector3d across(-along.y(), along.x(), 0.0);
            if (across.norm() > 1e-6) dirs.push_back(across.normalized());
          }
        }
        for (int k = 0; k < d.K; ++k) {
          if (p.contact[static_cast<size_t>(k)][2]) {
            for (const auto& dir : dirs) rows.push_back({k, i, dir, dir.dot(t), dir.dot(t)});
          } else {
            clear.push_back({k, i, Eigen::Vector3d::UnitZ(), top, kInf});
          }
        }
      }
    }
    if (!rows.empty()) nlp.addConstraintSet(std::make_shared<PointRows>(d, "seat", rows));
    if (!clear.empty()) nlp.addConstraintSet(std::make_shared<PointRows>(d, "seat_clearance", clear));
  }
  {
    // Friction pyramids (inscribed in the cone of mu).
    const double mu = spec.friction / std::sqrt(2.0);
    std::vector<LinearSet::Triplet> t;
    int row = 0;
    for (int k = 0; k < d.K; ++k) {
      for (size_t i = 0; i < d.points.size(); ++i) {
        const int f = d.force_index[static_cast<size_t>(k)][i];
        if (f < 0) continue;
        for (int a = 0; a < 2; ++a) {
          for (double sign : {1.0, -1.0}) {
            t.push_back({row, f + a, sign});
            t.push_back({row, f + 2, -mu});
            ++row;
          }
        }
      }
    }
    nlp.addConstraintSet(std::make_shared<LinearSet>("friction", row, t, Eigen::VectorXd::Constant(row, -kInf),
                                                     Eigen::VectorXd::Zero(row)));
  }
  if (options.force_rate_limits) {
    std::vector<LinearSet::Triplet> t;
    int row = 0;
    for (int k = 0; k + 1 < d.K; ++k) {
      for (size_t i = 0; i < d.points.size(); ++i) {
        const int f0 = d.force_index[static_cast<size_t>(k)][i], f1 = d.force_index[static_cast<size_t>(k + 1)][i];
        if (f0 < 0 || f1 < 0) continue;
        for (int a = 0; a < 3; ++a) {
          t.push_back({row, f1 + a, 1.0});
          t.push_back({row, f0 + a, -1.0});
          ++row;
        }
      }
    }
    nlp.addConstraintSet(std::make_shared<LinearSet>("force_rate", row, t, Eigen::VectorXd::Constant(row, -rate),
                                                     Eigen::VectorXd::Constant(row, rate)));
  }
  if (options.velocity_limits) {
    std::vector<LinearSet::Triplet> t;
    std::vector<double> bound;
    int row = 0;
    for (int k = 0; k + 1 < d.K; ++k) {
      for (size_t i = 0; i < d.opt_joints.size(); ++i) {
        const double vmax = lim.velocity[d.opt_joints[i]];
        if (!std::isfinite(vmax)) continue;
        const int c = 6 + static_cast<int>(i);
        t.push_back({row, d.qOffset(k + 1) + c, 1.0});
        t.push_back({row, d.qOffset(k) + c, -1.0});
        bound.push_back(p.h * spec.velocity_fraction * vmax);
        ++row;
      }
    }
    const Eigen::VectorXd b = Eigen::Map<const Eigen::VectorXd>(bound.data(), row);
    nlp.addConstraintSet(std::make_shared<LinearSet>("joint_velocity", row, t, -b, b));
  }
  {
    // At rest at both ends: x_0 = x_1 = x_2 and x_{N-2} = x_{N-1} = x_N (zero velocity and acceleration: the
    // clamped spline through the knots then starts and ends without a jerk).
    std::vector<LinearSet::Triplet> t;
    int row = 0;
    const bool end_boundary = options.max_knots == 0 || options.max_knots >= plan.knots;
    std::vector<std::pair<int, int>> pairs;
    if (p.start_free) pairs = {{0, 1}, {1, 2}};
    if (end_boundary && !p.end_fixed) {
      pairs.emplace_back(d.K - 3, d.K - 2);
      pairs.emplace_back(d.K - 2, d.K - 1);
    }
    for (const auto& [a, b] : pairs) {
      for (int c = 0; c < d.nx; ++c) {
        t.push_back({row, d.qOffset(b) + c, 1.0});
        t.push_back({row, d.qOffset(a) + c, -1.0});
        ++row;
      }
    }
    nlp.addConstraintSet(std::make_shared<LinearSet>("boundary", row, t, Eigen::VectorXd::Zero(row), Eigen::VectorXd::Zero(row)));
  }
  if (!d.torque_joints.empty()) nlp.addConstraintSet(std::make_shared<Torque>(d));
  if (p.start_free) {
    nlp.addConstraintSet(std::make_shared<ComRows>(d, "start_com", std::vector<ComRows::Row>{{0, 2, -kInf, p.start_com_max_height}}));
  }
  if (p.end_com_centred) {
    const auto& tgt = p.sole_target.back();
    const Eigen::Vector3d mid =
        0.5 * (tgt[0] * Eigen::Vector3d(description.sole.centreFor(true).x(), description.sole.centreFor(true).y(), 0.0) +
               tgt[1] * Eigen::Vector3d(description.sole.centreFor(false).x(), description.sole.centreFor(false).y(), 0.0));
    const double tol = spec.com_tolerance;
    nlp.addConstraintSet(std::make_shared<ComRows>(
        d, "end_com", std::vector<ComRows::Row>{{d.K - 1, 0, mid.x() - tol, mid.x() + tol}, {d.K - 1, 1, mid.y() - tol, mid.y() + tol}}));
  }

  if (options.end_com) {
    const Eigen::Vector2d c = *options.end_com;
    const double tol = options.end_com_tolerance;
    nlp.addConstraintSet(std::make_shared<ComRows>(
        d, "cut_com", std::vector<ComRows::Row>{{d.K - 1, 0, c.x() - tol, c.x() + tol}, {d.K - 1, 1, c.y() - tol, c.y() + tol}}));
  }

  // ---- costs.
  const double sh = std::sqrt(p.h);
  {
    std::vector<LinearSet::Triplet> t;
    int row = 0;
    const double s = sh / (p.h * p.h);
    for (int k = 1; k + 1 < d.K; ++k) {
      for (int c = 0; c < d.nx; ++c) {
        t.push_back({row, d.qOffset(k - 1) + c, s});
        t.push_back({row, d.qOffset(k) + c, -2.0 * s});
        t.push_back({row, d.qOffset(k + 1) + c, s});
        ++row;
      }
    }
    nlp.addCostTerm(std::make_shared<LinearCost>("acceleration", row, spec.weights.acceleration, t, Eigen::VectorXd::Zero(row)));
  }
  {
    std::vector<LinearSet::Triplet> t;
    std::vector<double> b;
    int row = 0;
    std::set<int> legs;
    for (const char* g : {"left_leg", "right_leg"}) {
      const auto it = description.joint_groups.find(g);
      if (it == description.joint_groups.end()) continue;
      for (const auto& name : it->second) legs.insert(model.jointIndex(name));
    }
    // The reference: home; for the stand-up motions the start posture during the first phase, a min-jerk blend
    // to home during the rise.
    const bool stand = p.kind == MotionKind::kStandUp || p.kind == MotionKind::kSitToStand;
    for (int k = 0; k < d.K; ++k) {
      double blend = 1.0;
      if (stand) {
        const double u = static_cast<double>(k - p.rise_first) / std::max(1, p.rise_last - p.rise_first);
        blend = minJerk(u);
      }
      for (size_t i = 0; i < d.opt_joints.size(); ++i) {
        const double w = std::sqrt(legs.count(d.opt_joints[i]) != 0 ? spec.weights.posture_legs : 1.0);
        const Eigen::Index c = 6 + static_cast<Eigen::Index>(i);
        const double ref = x_start[c] + blend * (x_home[c] - x_start[c]);
        t.push_back({row, d.qOffset(k) + 6 + static_cast<int>(i), sh * w});
        b.push_back(sh * w * ref);
        ++row;
      }
    }
    nlp.addCostTerm(std::make_shared<LinearCost>("posture", row, spec.weights.posture, t,
                                                 Eigen::Map<const Eigen::VectorXd>(b.data(), row)));
  }
  {
    std::vector<LinearSet::Triplet> rate_t, force_t;
    int rate_rows = 0, force_rows = 0;
    for (int k = 0; k < d.K; ++k) {
      for (size_t i = 0; i < d.points.size(); ++i) {
        const int f0 = d.force_index[static_cast<size_t>(k)][i];
        if (f0 < 0) continue;
        for (int a = 0; a < 3; ++a) force_t.push_back({force_rows++, f0 + a, sh});
        if (k + 1 >= d.K) continue;
        const int f1 = d.force_index[static_cast<size_t>(k + 1)][i];
        for (int a = 0; a < 3; ++a) {
          // A point leaving contact ramps to zero: its rate counts too.
          rate_t.push_back({rate_rows, f0 + a, -sh / p.h});
          if (f1 >= 0) rate_t.push_back({rate_rows, f1 + a, sh / p.h});
          ++rate_rows;
        }
      }
    }
    nlp.addCostTerm(std::make_shared<LinearCost>("force_rate", rate_rows, spec.weights.force_rate, rate_t,
                                                 Eigen::VectorXd::Zero(rate_rows)));
    nlp.addCostTerm(std::make_shared<LinearCost>("force", force_rows, spec.weights.force, force_t,
                                                 Eigen::VectorXd::Zero(force_rows)));
  }
  nlp.addCostTerm(std::make_shared<TorsoTilt>(d, spec.weights.torso_tilt));
  if (p.kind == MotionKind::kStandUp || p.kind == MotionKind::kSitToStand) {
    std::vector<Tracking::Row> rows;
    for (int k = p.rise_first; k <= p.rise_last && k < d.K; ++k) {
      const double u = static_cast<double>(k - p.rise_first) / std::max(1, p.rise_last - p.rise_first);
      rows.push_back({k, -1, 2, p.com_rise_start + minJerk(u) * (p.com_rise_end - p.com_rise_start)});
    }
    if (!rows.empty()) nlp.addCostTerm(std::make_shared<Tracking>(d, "com_height", spec.weights.com_height, rows));
  }
  nlp.setPrepare([&d](const Eigen::VectorXd& x) { d.prepare(x); });
  nlp.freeze();
}

Collocation::~Collocation() = default;

qp::Nlp& Collocation::nlp() noexcept { return impl_->nlp; }
int Collocation::knots() const noexcept { return impl_->K; }
int Collocation::knotVariables() const noexcept { return impl_->nx; }
const std::vector<PointDefinition>& Collocation::points() const noexcept { return impl_->points; }
const std::vector<int>& Collocation::optimisedJoints() const noexcept { return impl_->opt_joints; }

Eigen::VectorXd Collocation::pack(const Eigen::MatrixXd& q, const Eigen::MatrixXd& forces) const {
  const Impl& d = *impl_;
  if (q.rows() != d.nq || q.cols() < d.K || forces.rows() != 3 * static_cast<int>(d.points.size()) || forces.cols() < d.K) {
    throw std::invalid_argument("Collocation::pack: sizes");
  }
  Eigen::VectorXd x = Eigen::VectorXd::Zero(d.n);
  for (int k = 0; k < d.K; ++k) {
    d.fromConfiguration(q.col(k), x.segment(d.qOffset(k), d.nx));
    for (size_t i = 0; i < d.points.size(); ++i) {
      const int f = d.force_index[static_cast<size_t>(k)][i];
      if (f >= 0) x.segment<3>(f) = forces.col(k).segment<3>(3 * static_cast<Eigen::Index>(i)) / d.mg;
    }
  }
  return x;
}

void Collocation::unpack(const Eigen::VectorXd& x, Eigen::MatrixXd& q, Eigen::MatrixXd& forces) const {
  const Impl& d = *impl_;
  q.resize(d.nq, d.K);
  forces = Eigen::MatrixXd::Zero(3 * static_cast<int>(d.points.size()), d.K);
  for (int k = 0; k < d.K; ++k) {
    d.toConfiguration(x.segment(d.qOffset(k), d.nx), q.col(k));
    for (size_t i = 0; i < d.points.size(); ++i) {
      const int f = d.force_index[static_cast<size_t>(k)][i];
      if (f >= 0) forces.col(k).segment<3>(3 * static_cast<Eigen::Index>(i)) = d.mg * x.segment<3>(f);
    }
  }
}

Eigen::MatrixXd Collocation::staticForces(const Eigen::MatrixXd& q) const {
  // Per knot the minimum-norm forces of the active points that balance the weight statically: W f = (0, 0, m g,
  // 0, 0, 0) with W = [I ...; [p_i - c]x ...] (moments about the CoM).
  const Impl& d = *impl_;
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(3 * static_cast<int>(d.points.size()), d.K);
  model::KinematicsData kd = d.model.createData();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(d.nv);
  for (int k = 0; k < d.K; ++k) {
    kd.update(d.model, q.col(k), zero);
    std::vector<int> act;
    for (size_t i = 0; i < d.points.size(); ++i) {
      if (d.force_index[static_cast<size_t>(k)][i] >= 0) act.push_back(static_cast<int>(i));
    }
    if (act.empty()) continue;
    const int n = static_cast<int>(act.size());
    Eigen::MatrixXd W = Eigen::MatrixXd::Zero(6, 3 * n);
    for (int a = 0; a < n; ++a) {
      const auto& pt = d.points[static_cast<size_t>(act[static_cast<size_t>(a)])];
      const Eigen::Vector3d p = kd.framePose(d.model, d.model.frameId(pt.frame)) * pt.point;
      W.block<3, 3>(0, 3 * a).setIdentity();
      W.block<3, 3>(3, 3 * a) = skew(p - kd.com());
    }
    Eigen::Matrix<double, 6, 1> w = Eigen::Matrix<double, 6, 1>::Zero();
    w[2] = d.mg;
    const Eigen::VectorXd f = W.transpose() * (W * W.transpose()).ldlt().solve(w);
    for (int a = 0; a < n; ++a) F.col(k).segment<3>(3 * act[static_cast<size_t>(a)]) = f.segment<3>(3 * a);
  }
  return F;
}

}  // namespace locoman::offline
