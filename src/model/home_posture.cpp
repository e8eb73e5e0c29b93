#include "locoman/model/home_posture.hpp"

#include <nlopt.hpp>

#include <cmath>

#include "locoman/core/error.hpp"
#include "model/skew.hpp"

namespace locoman::model {

namespace {

constexpr int kNumConstraints = 15;

using detail::skew;

// Left Jacobian of SO(3): d/dt exp(r) = [J_l(r) rdot]x exp(r).
Eigen::Matrix3d leftJacobian(const Eigen::Vector3d& r) {
  const double th = r.norm();
  const Eigen::Matrix3d K = skew(r);
  if (th < 1e-8) return Eigen::Matrix3d::Identity() + 0.5 * K;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(th)) / (th * th) * K +
         (th - std::sin(th)) / (th * th * th) * K * K;
}

struct Context {
  const RobotModel* model;
  const HomePostureProblem* problem;
  KinematicsData data;
  FrameId left, right;
  Eigen::Matrix3d R0;
  Eigen::VectorXd q_ref, weights, q, v0;
  Eigen::MatrixXd J, Jc, E;
  int evaluations = 0;

  // x = [p (3), r (3), joints (nj)] -> q
  void toConfiguration(const double* x) {
    const int nj = model->nj();
    q.head<3>() = Eigen::Vector3d(x[0], x[1], x[2]);
    const Eigen::Vector3d r(x[3], x[4], x[5]);
    const double th = r.norm();
    const Eigen::Matrix3d R =
        (th > 0.0 ? Eigen::AngleAxisd(th, r / th).toRotationMatrix() : Eigen::Matrix3d::Identity()) * R0;
    q.segment<4>(3) = Eigen::Quaterniond(R).coeffs();
    for (int j = 0; j < nj; ++j) q[7 + j] = x[6 + j];
    data.update(*model, q, v0);
    E.setIdentity();
    E.block<3, 3>(3, 3) = leftJacobian(r);
  }
};

// Residuals and their gradient w.r.t. v (world-aligned velocity), then mapped to x through E.
void residuals(Context& c, double* out, double* grad, int n) {
  const HomePostureProblem& p = *c.problem;
  int row = 0;
  Eigen::MatrixXd G(kNumConstraints, c.model->nv());
  G.setZero();
  const double half = 0.5 * p.sole_distance;
  for (int side = 0; side < 2; ++side) {
    const FrameId f = side == 0 ? c.left : c.right;
    const Eigen::Isometry3d T = c.data.framePose(*c.model, f);
    c.data.frameJacobian(*c.model, f, c.J);
    const Eigen::Vector3d target(0.0, side == 0 ? half : -half, 0.0);
    for (int k = 0; k < 3; ++k) {
      out[row] = T.translation()[k] - target[k];
      G.row(row) = c.J.row(k);
      ++row;
    }
    // Orientation: sole z axis vertical (R02 = R12 = 0) and x axis along +x (R10 = 0).
    const int entries[3][2] = {{0, 2}, {1, 2}, {1, 0}};
    for (const auto& e : entries) {
      const int i = e[0];
      const int k = e[1];
      out[row] = T.linear()(i, k);
      // d R(i,k) = e_i . (w x r_k) = (r_k x e_i) . w
      const Eigen::Vector3d dw = T.linear().col(k).cross(Eigen::Vector3d::Unit(i));
      G.row(row) = dw.transpose() * c.J.bottomRows<3>();
      ++row;
    }
  }
  c.data.comJacobian(*c.model, c.Jc);
  const Eigen::Vector3d com_target(p.com_forward_offset, 0.0, p.com_height);
  for (int k = 0; k < 3; ++k) {
    out[row] = c.data.com()[k] - com_target[k];
    G.row(row) = c.Jc.row(k);
    ++row;
  }
  if (grad != nullptr) {
    const Eigen::MatrixXd Gx = G * c.E;  // kNumConstraints x n
    for (int r = 0; r < kNumConstraints; ++r) {
      for (int j = 0; j < n; ++j) grad[r * n + j] = Gx(r, j);
    }
  }
}

double objective(unsigned n, const double* x, double* grad, void* user) {
  auto& c = *static_cast<Context*>(user);
  ++c.evaluations;
  const int nj = c.model->nj();
  double f = 0.0;
  const double wb = c.problem->base_orientation_weight;
  for (int k = 0; k < 3; ++k) {
    f += wb * x[3 + k] * x[3 + k];
    if (grad) {
      grad[k] = 0.0;
      grad[3 + k] = 2.0 * wb * x[3 + k];
    }
  }
  for (int j = 0; j < nj; ++j) {
    const double d = x[6 + j] - c.q_ref[j];
    f += c.weights[j] * d * d;
    if (grad) grad[6 + j] = 2.0 * c.weights[j] * d;
  }
  (void)n;
  return f;
}

void constraints(unsigned m, double* result, unsigned n, const double* x, double* grad, void* user) {
  auto& c = *static_cast<Context*>(user);
  (void)m;
  c.toConfiguration(x);
  residuals(c, result, grad, static_cast<int>(n));
}

}  // namespace

HomePostureResult solveHomePosture(const RobotModel& model, const HomePostureProblem& problem) {
  Context c{};
  c.model = &model;
  c.problem = &problem;
  c.data = model.createData();
  c.left = model.frameId(problem.left_sole);
  c.right = model.frameId(problem.right_sole);
  c.R0 = Eigen::AngleAxisd(problem.base_yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const int nj = model.nj();
  const int n = 6 + nj;
  c.q = model.zeroConfiguration();
  c.v0 = Eigen::VectorXd::Zero(model.nv());
  c.J.resize(6, model.nv());
  c.Jc.resize(3, model.nv());
  c.E.resize(model.nv(), model.nv());
  c.weights = Eigen::VectorXd::Constant(nj, problem.joint_weight);

  const Eigen::VectorXd neutral = model.neutralConfiguration();
  c.q_ref = neutral.tail(nj);
  for (const auto& [name, value] : problem.reference) c.q_ref[model.jointIndex(name)] = value;

  std::vector<double> lb(n, -HUGE_VAL), ub(n, HUGE_VAL), x(n, 0.0);
  const auto& lim = model.limits();
  for (int j = 0; j < nj; ++j) {
    double lo = lim.lower[j] + problem.limit_margin;
    double hi = lim.upper[j] - problem.limit_margin;
    if (lo > hi) lo = hi = 0.5 * (lim.lower[j] + lim.upper[j]);
    lb[6 + j] = lo;
    ub[6 + j] = hi;
    x[6 + j] = std::clamp(c.q_ref[j], lo, hi);
  }
  // Start: base above the soles at the straight-leg height, so the first iterate is close.
  c.toConfiguration(x.data());
  const Eigen::Vector3d mid =
      0.5 * (c.data.framePose(model, c.left).translation() + c.data.framePose(model, c.right).translation());
  x[0] = -mid.x();
  x[1] = -mid.y();
  x[2] = -mid.z();

  nlopt::opt opt(nlopt::LD_SLSQP, static_cast<unsigned>(n));
  opt.set_lower_bounds(lb);
  opt.set_upper_bounds(ub);
  opt.set_min_objective(objective, &c);
  opt.add_equality_mconstraint(constraints, &c, std::vector<double>(kNumConstraints, problem.tolerance));
  opt.set_xtol_rel(1e-12);
  opt.set_ftol_rel(1e-14);
  opt.set_maxeval(problem.max_evaluations);

  HomePostureResult result;
  double f = 0.0;
  nlopt::result rc = nlopt::FAILURE;
  try {
    rc = opt.optimize(x, f);
    result.status = nlopt_result_to_string(static_cast<nlopt_result>(rc));
  } catch (const std::exception& e) {
    result.status = std::string("exception: ") + e.what();
  }
  c.toConfiguration(x.data());
  result.q = c.q;
  result.objective = objective(static_cast<unsigned>(n), x.data(), nullptr, &c);
  result.evaluations = c.evaluations;
  const Eigen::VectorXd r = homePostureResiduals(model, problem, result.q);
  result.max_constraint_violation = r.cwiseAbs().maxCoeff();
  result.success = rc > 0 && result.max_constraint_violation < 1e-7;
  return result;
}

Eigen::VectorXd homePostureResiduals(const RobotModel& model, const HomePostureProblem& problem,
                                     const Eigen::VectorXd& q) {
  Context c{};
  c.model = &model;
  c.problem = &problem;
  c.data = model.createData();
  c.left = model.frameId(problem.left_sole);
  c.right = model.frameId(problem.right_sole);
  c.v0 = Eigen::VectorXd::Zero(model.nv());
  c.J.resize(6, model.nv());
  c.Jc.resize(3, model.nv());
  c.data.update(model, q, c.v0);
  Eigen::VectorXd out(kNumConstraints);
  residuals(c, out.data(), nullptr, 0);
  return out;
}

}  // namespace locoman::model
