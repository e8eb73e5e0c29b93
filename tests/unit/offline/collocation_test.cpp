// The collocation NLP: every constraint block and cost term against central differences, the quasi-static
// torques against DART's gravity forces, Ipopt's derivative checker on 5-knot instances, and Ipopt against NLopt
// (SLSQP) on a reduced slice of the foot spread.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "locoman/model/robot_dynamics.hpp"
#include "locoman/offline/collocation.hpp"
#include "locoman/offline/plan.hpp"
#include "offline_support.hpp"

namespace locoman::offline {
namespace {

struct Instance {
  io::MotionConfig config;
  MotionPlan plan;
  std::unique_ptr<Collocation> col;
  Eigen::VectorXd x0;
};

Instance build(const std::string& motion, const std::vector<double>& durations, const CollocationOptions& o = {}) {
  Instance in{testing::shortMotion(motion, durations), {}, nullptr, {}};
  const auto& m = *in.config.robot.model;
  const auto& d = in.config.robot.description;
  in.plan = makePlan(in.config.spec, m, d);
  const Eigen::MatrixXd guess = initialGuess(in.config.spec, in.plan, m, d);
  in.col = std::make_unique<Collocation>(m, d, in.config.spec, in.plan, o);
  const Eigen::MatrixXd g = guess.leftCols(in.col->knots());
  in.x0 = in.col->pack(g, in.col->staticForces(g));
  return in;
}

/// A generic point: the guess with every variable perturbed (so that no block sits at a special value).
Eigen::VectorXd perturbed(const Eigen::VectorXd& x, double scale, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd y = x;
  for (Eigen::Index i = 0; i < y.size(); ++i) y[i] += scale * u(rng);
  return y;
}

/// Every constraint set's Jacobian (values in its frozen pattern) against central differences of g, and every
/// cost term's residual Jacobian against central differences of its residuals: max error <= 1e-6 relative to the
/// block's largest entry (at least 1). Entries outside a pattern count as errors (the dense analytic matrix has 0).
void checkDerivatives(qp::Nlp& nlp, const Eigen::VectorXd& x) {
  const int n = nlp.numVariables(), m = nlp.numConstraints();
  const Eigen::MatrixXd J = nlp.denseJacobian(x);
  Eigen::MatrixXd Jfd(m, n);
  Eigen::VectorXd gp(m), gm(m), xp = x, xm = x;
  const auto& terms = nlp.costTerms();
  std::vector<Eigen::MatrixXd> Rfd, R;
  for (const auto& t : terms) {
    Rfd.emplace_back(t->residuals(), n);
    std::vector<qp::Entry> e;
    t->jacobianPattern(e);
    Eigen::VectorXd v(static_cast<Eigen::Index>(e.size()));
    (void)nlp.objective(x);
    t->jacobian(x, v);
    Eigen::MatrixXd Rt = Eigen::MatrixXd::Zero(t->residuals(), n);
    for (size_t k = 0; k < e.size(); ++k) Rt(e[k].first, e[k].second) += v[static_cast<Eigen::Index>(k)];
    R.push_back(Rt);
  }
  for (int j = 0; j < n; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[j]));
    xp[j] = x[j] + h;
    xm[j] = x[j] - h;
    nlp.constraints(xp, gp);
    nlp.constraints(xm, gm);
    Jfd.col(j) = (gp - gm) / (2.0 * h);
    for (size_t t = 0; t < terms.size(); ++t) {
      Eigen::VectorXd rp(terms[t]->residuals()), rm(terms[t]->residuals());
      (void)nlp.objective(xp);
      terms[t]->residuals(xp, rp);
      (void)nlp.objective(xm);
      terms[t]->residuals(xm, rm);
      Rfd[t].col(j) = (rp - rm) / (2.0 * h);
    }
    xp[j] = xm[j] = x[j];
  }
  for (size_t s = 0; s < nlp.constraintSets().size(); ++s) {
    const qp::Block b = nlp.setRows(static_cast<int>(s));
    if (b.size == 0) continue;
    const Eigen::MatrixXd A = J.middleRows(b.offset, b.size), F = Jfd.middleRows(b.offset, b.size);
    const double scale = std::max(1.0, A.cwiseAbs().maxCoeff());
    Eigen::Index r = 0, c = 0;
    const double err = (A - F).cwiseAbs().maxCoeff(&r, &c);
    EXPECT_LE(err, 1e-6 * scale) << nlp.constraintSets()[s]->name() << ": row " << r << ", "
                                 << nlp.describeVariable(static_cast<int>(c)) << ": analytic " << A(r, c) << ", FD "
                                 << F(r, c);
  }
  for (size_t t = 0; t < terms.size(); ++t) {
    const double scale = std::max(1.0, R[t].cwiseAbs().maxCoeff());
    EXPECT_LE((R[t] - Rfd[t]).cwiseAbs().maxCoeff(), 1e-6 * scale) << terms[t]->name();
  }
  // The objective's gradient (w J'r) against central differences of the objective.
  Eigen::VectorXd grad(n);
  nlp.gradient(x, grad);
  double worst = 0.0;
  for (int j = 0; j < n; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[j]));
    xp[j] = x[j] + h;
    xm[j] = x[j] - h;
    const double fd = (nlp.objective(xp) - nlp.objective(xm)) / (2.0 * h);
    worst = std::max(worst, std::abs(fd - grad[j]) / std::max(1.0, std::abs(grad[j])));
    xp[j] = xm[j] = x[j];
  }
  EXPECT_LE(worst, 1e-6);
}

TEST(Collocation, FootSpreadBlocksMatchCentralDifferences) {
  // 14 knots: shift 3, swing 4 (two free swing knots), recentre 3, hold 3 intervals.
  Instance in = build("foot_spread_left", {0.12, 0.16, 0.12, 0.12});
  std::vector<std::string> names;
  for (const auto& s : in.col->nlp().constraintSets()) names.push_back(s->name());
  for (const char* want : {"newton_euler", "contact_pose", "swing", "friction", "force_rate", "joint_velocity",
                           "boundary", "torque", "end_com"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  }
  checkDerivatives(in.col->nlp(), perturbed(in.x0, 0.02, 1));
}

TEST(Collocation, SitToStandBlocksMatchCentralDifferences) {
  // Seat rows, seat clearance after seat-off, torques with seat forces below the hips.
  Instance in = build("sit_to_stand", {0.12, 0.16, 0.12});
  std::vector<std::string> names;
  for (const auto& s : in.col->nlp().constraintSets()) names.push_back(s->name());
  for (const char* want : {"seat", "seat_clearance", "torque"}) {
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  }
  checkDerivatives(in.col->nlp(), perturbed(in.x0, 0.02, 2));
}

TEST(Collocation, StandUpBlocksMatchCentralDifferences) {
  Instance in = build("stand_up", {0.08, 0.2, 0.12});
  std::vector<std::string> names;
  for (const auto& s : in.col->nlp().constraintSets()) names.push_back(s->name());
  EXPECT_NE(std::find(names.begin(), names.end(), "start_com"), names.end());
  checkDerivatives(in.col->nlp(), perturbed(in.x0, 0.02, 3));
}

TEST(Collocation, GaussNewtonHessianIsTheCostsJtJPlusTheBilinearBlock) {
  Instance in = build("foot_spread_left", {0.08, 0.12, 0.08, 0.08});
  qp::Nlp& nlp = in.col->nlp();
  const Eigen::VectorXd x = perturbed(in.x0, 0.02, 4);
  const int n = nlp.numVariables(), m = nlp.numConstraints();
  Eigen::VectorXd lambda = perturbed(Eigen::VectorXd::Zero(m), 1.0, 5);
  Eigen::VectorXd v(static_cast<Eigen::Index>(nlp.hessianRows().size()));
  nlp.gaussNewtonHessian(x, 0.7, lambda, v);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(n, n);
  for (size_t k = 0; k < nlp.hessianRows().size(); ++k) H(nlp.hessianRows()[k], nlp.hessianCols()[k]) += v[static_cast<Eigen::Index>(k)];
  // Reference: 0.7 sum_t w_t J_t'J_t (lower triangle) + the (phi, q) block of d/dq of (lambda' J_phi), i.e. the
  // Newton-Euler rows' mixed second derivative, by central differences of the constraint Jacobian.
  Eigen::MatrixXd ref = Eigen::MatrixXd::Zero(n, n);
  (void)nlp.objective(x);
  for (const auto& t : nlp.costTerms()) {
    std::vector<qp::Entry> e;
    t->jacobianPattern(e);
    Eigen::VectorXd jv(static_cast<Eigen::Index>(e.size()));
    t->jacobian(x, jv);
    Eigen::MatrixXd Jt = Eigen::MatrixXd::Zero(t->residuals(), n);
    for (size_t k = 0; k < e.size(); ++k) Jt(e[k].first, e[k].second) += jv[static_cast<Eigen::Index>(k)];
    ref += 0.7 * t->weight() * Jt.transpose() * Jt;
  }
  // Mixed block: rows of the forces, columns of the configurations; only the Newton-Euler set provides it.
  const qp::Block ne = nlp.setRows(0);
  ASSERT_EQ(nlp.constraintSets()[0]->name(), "newton_euler");
  Eigen::VectorXd lam_ne = Eigen::VectorXd::Zero(m);
  lam_ne.segment(ne.offset, ne.size) = lambda.segment(ne.offset, ne.size);
  const int nq_vars = in.col->knots() * in.col->knotVariables();
  Eigen::MatrixXd mixed = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd xp = x, xm = x;
  for (int j = 0; j < nq_vars; ++j) {
    const double h = 1e-6;
    xp[j] = x[j] + h;
    xm[j] = x[j] - h;
    const Eigen::VectorXd gp = nlp.denseJacobian(xp).transpose() * lam_ne;
    const Eigen::VectorXd gm = nlp.denseJacobian(xm).transpose() * lam_ne;
    mixed.col(j).tail(n - nq_vars) = ((gp - gm) / (2.0 * h)).tail(n - nq_vars);
    xp[j] = xm[j] = x[j];
  }
  ref += mixed;
  const Eigen::MatrixXd lower = ref.triangularView<Eigen::Lower>();
  const Eigen::MatrixXd Hl = H.triangularView<Eigen::Lower>();
  EXPECT_LE((Hl - lower).cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, lower.cwiseAbs().maxCoeff()));
}

TEST(Collocation, QuasiStaticTorquesEqualDartsGravityForcesMinusTheContactForces) {
  // At a seated knot (feet and seat forces), the torque rows times the effort limits are the joint rows of
  // g(q) - J_c' f, with g from DART (RobotDynamics) and J_c from the model's frame Jacobians.
  Instance in = build("sit_to_stand", {0.08, 0.08, 0.08});
  const auto& m = *in.config.robot.model;
  qp::Nlp& nlp = in.col->nlp();
  const Eigen::VectorXd x = perturbed(in.x0, 0.05, 6);
  Eigen::VectorXd g(nlp.numConstraints());
  nlp.constraints(x, g);
  Eigen::MatrixXd Q, F;
  in.col->unpack(x, Q, F);
  int set = -1;
  for (size_t s = 0; s < nlp.constraintSets().size(); ++s) {
    if (nlp.constraintSets()[s]->name() == "torque") set = static_cast<int>(s);
  }
  ASSERT_GE(set, 0);
  const qp::Block rows = nlp.setRows(set);
  std::vector<int> joints;  // the torque rows' joints: segment order, finite effort
  for (size_t s = 1; s < m.tree().joint.size(); ++s) {
    const int j = m.tree().joint[s];
    if (j >= 0 && std::isfinite(m.limits().effort[j])) joints.push_back(j);
  }
  const int nt = static_cast<int>(joints.size());
  ASSERT_EQ(rows.size, in.col->knots() * nt);
  model::RobotDynamics dyn(m);
  model::KinematicsData kin = m.createData();
  Eigen::MatrixXd Jf(6, m.nv());
  for (int k : {0, 1, in.col->knots() - 1}) {
    dyn.setState(Q.col(k), Eigen::VectorXd::Zero(m.nv()));
    Eigen::VectorXd tau = dyn.gravityForces();
    kin.update(m, Q.col(k), Eigen::VectorXd::Zero(m.nv()));
    const auto& pts = in.col->points();
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3d f = F.col(k).segment<3>(3 * static_cast<Eigen::Index>(i));
      if (f.isZero()) continue;
      const model::FrameId fr = m.frameId(pts[i].frame);
      kin.frameJacobian(m, fr, Jf);
      const Eigen::Vector3d r = kin.framePose(m, fr).linear() * pts[i].point;
      Eigen::Matrix3d S;
      S << 0.0, -r.z(), r.y(), r.z(), 0.0, -r.x(), -r.y(), r.x(), 0.0;
      const Eigen::MatrixXd Jp = Jf.topRows<3>() - S * Jf.bottomRows<3>();
      tau -= Jp.transpose() * f;
    }
    for (int t = 0; t < nt; ++t) {
      const int j = joints[static_cast<size_t>(t)];
      const double model_tau = g[rows.offset + k * nt + t] * m.limits().effort[j];
      // DART counts the 1e-9 kg of the 174 massless frame links (RobotModelSettings::massless_link_mass), the
      // model's tree too but at their parents' origins: a few 1e-7 N m.
      EXPECT_NEAR(model_tau, tau[6 + j], 2e-6 + 1e-8 * std::abs(tau[6 + j]))
          << "knot " << k << ", " << m.jointNames()[static_cast<size_t>(j)];
    }
  }
}

TEST(Collocation, IpoptsDerivativeCheckerFindsNoErrorOnFiveKnotInstances) {
  CollocationOptions o;
  o.max_knots = 5;
  for (const auto& [motion, phases] : std::vector<std::pair<std::string, std::vector<double>>>{
           {"foot_spread_left", {0.04, 0.12, 0.04, 0.04}}, {"sit_to_stand", {0.08, 0.08, 0.04}}}) {
    Instance in = build(motion, phases, o);
    ASSERT_EQ(in.col->knots(), 5);
    qp::Nlp& nlp = in.col->nlp();
    nlp.setInitialPoint(perturbed(in.x0, 0.02, 7).cwiseMax(nlp.variableLower()).cwiseMin(nlp.variableUpper()));
    qp::IpoptOptions io;
    io.hessian = qp::HessianMode::kGaussNewton;
    io.derivative_test = true;
    io.derivative_test_tol = 1e-4;
    io.max_iter = 0;
    int errors = -2;
    (void)qp::solveIpopt(nlp, io, {}, &errors);
    EXPECT_EQ(errors, 0) << motion;
  }
}

TEST(Collocation, IpoptAndNloptFindTheSameOptimumOnAReducedWeightShift) {
  // The weight shift's first knots, legs + torso + base (the arms frozen): 21 DOF per knot; the CoM must end 2 cm
  // over towards the right foot. Here 7 knots (about 300 variables) to keep the suite fast; the 11-knot slice of
  // about 500 variables is compared in benchmarks/offline_bench.cpp (NLopt's SLSQP needs about a minute there).
  // The inequality blocks SLSQP handles badly (about 1000 rows of torque, velocity and force-rate limits: it stopped
  // with NLOPT_FAILURE after 160 s on the 11 knots) are left out; the dynamics, contacts, friction and boundary rows
  // and every cost stay.
  CollocationOptions o;
  o.max_knots = 7;
  o.torque_limits = false;
  o.velocity_limits = false;
  o.force_rate_limits = false;
  o.extra_frozen_joints = {"l_shoulder_pitch", "l_shoulder_roll", "l_shoulder_yaw", "l_elbow",
                           "r_shoulder_pitch", "r_shoulder_roll", "r_shoulder_yaw", "r_elbow"};
  Instance in = build("foot_spread_left", {1.2, 1.2, 1.2, 0.4}, o);
  const auto& m = *in.config.robot.model;
  model::KinematicsData kin = m.createData();
  kin.update(m, in.plan.q_start, Eigen::VectorXd::Zero(m.nv()));
  o.end_com = Eigen::Vector2d(kin.com().x(), kin.com().y() - 0.02);
  Instance a = build("foot_spread_left", {1.2, 1.2, 1.2, 0.4}, o);
  Instance b = build("foot_spread_left", {1.2, 1.2, 1.2, 0.4}, o);
  EXPECT_EQ(a.col->knotVariables(), 21);
  EXPECT_GE(a.col->nlp().numVariables(), 250);
  a.col->nlp().setInitialPoint(a.x0.cwiseMax(a.col->nlp().variableLower()).cwiseMin(a.col->nlp().variableUpper()));
  b.col->nlp().setInitialPoint(b.x0.cwiseMax(b.col->nlp().variableLower()).cwiseMin(b.col->nlp().variableUpper()));
  qp::IpoptOptions io;
  io.hessian = qp::HessianMode::kGaussNewton;
  io.tol = 1e-10;
  io.constr_viol_tol = 1e-10;
  const qp::NlpResult ri = qp::solveIpopt(a.col->nlp(), io);
  ASSERT_TRUE(ri.converged()) << ri.solver_status;
  qp::NloptOptions no;
  no.constraint_tol = 1e-9;
  no.ftol_rel = 1e-10;
  no.xtol_rel = 1e-8;
  no.max_time = 120.0;
  const qp::NlpResult rn = qp::solveNlopt(b.col->nlp(), no);
  std::printf("Ipopt: %d iterations, %.3f s, objective %.9g; NLopt %s: %d evaluations, %.3f s, objective %.9g\n",
              ri.iterations, ri.wall_time, ri.objective, rn.solver_status.c_str(), rn.iterations, rn.wall_time,
              rn.objective);
  ASSERT_TRUE(rn.converged()) << rn.solver_status << " " << rn.explanation << " violation " << rn.max_violation;
  EXPECT_LE(rn.max_violation, 1e-6);
  EXPECT_LE(std::abs(ri.objective - rn.objective), 1e-3 * std::abs(ri.objective))
      << "Ipopt " << ri.objective << ", NLopt " << rn.objective;
  const int nq = a.col->knots() * a.col->knotVariables();
  EXPECT_LE((ri.x.head(nq) - rn.x.head(nq)).cwiseAbs().maxCoeff(), 1e-3);
  // Not the trivial optimum: the CoM moved and the start is the home posture.
  EXPECT_GT(ri.objective, 1e-6);
}

}  // namespace
}  // namespace locoman::offline
