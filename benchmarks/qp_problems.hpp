#pragma once
// Generators of the online QPs whose solve times the README reports, built through the problem-description
// layer exactly as the online code builds them.
//
// IS-MPC (Scianca et al., T-RO 2020) at iCub parameters, x and y axes, axis-aligned feet:
//   variables  C ZMP velocities per axis (u_x, u_y), F footstep positions per axis (f_x, f_y)
//   cost       sum u^2 + beta sum (f - f_candidate)^2                                  (beta = 1e4)
//   ZMP        |x_z + delta sum_{j<=i} u_j - foot(i)| <= d_z / 2 at every sample i     (2C rows)
//   kinematic  f_k - f_{k-1} within the kinematic box                                  (2F rows)
//   stability  sum_i exp(-i eta delta) u_i = eta / (1 - exp(-eta delta)) (x_u - x_z)   (2 rows, truncated tail)
// h = 0.53 m, delta = 0.01 s, steps every 0.6 s with the first switch after 0.2 s: C = 100 has 2 footsteps per
// axis, C = 200 has 3.
#include <cmath>
#include <random>

#include "locoman/qp/builder.hpp"

namespace locoman::bench {

// A walking state: forward velocity and the lateral velocity towards the next support (the right foot, -y);
// with zero lateral velocity the first lateral step would be infeasible (the capture point must lie in the span
// of the future ZMP: x_u = eta int exp(-eta t) x_z(t) dt).
inline constexpr double kNominalCom[2] = {0.0, 0.0};
inline constexpr double kNominalComVelocity[2] = {0.05, -0.25};
inline constexpr double kNominalZmp[2] = {0.0, 0.0};

struct IsmpcQp {
  qp::StructuredProblem problem;
  qp::ConstraintTermId zmp[2], kinematic[2], stability[2];
  qp::CostTermId cost;
  int C = 0, F = 0;
  double delta = 0.01, eta = std::sqrt(9.81 / 0.53), dz = 0.05, beta = 1e4;
  // Sets the data of one tick for the LIP state (x_c, xdot_c, x_z) per axis.
  void setState(const double com[2], const double com_vel[2], const double zmp0[2]) {
    const int first_switch = 20;
    const double step_length[2] = {0.12, 0.0}, lateral = 0.16;
    const double current_foot[2] = {zmp0[0], zmp0[1]};
    problem.beginCost();
    Eigen::VectorXd h(2 * C + 2 * F), g(2 * F);
    h.head(2 * C).setConstant(2.0);
    h.tail(2 * F).setConstant(2.0 * beta);
    for (int axis = 0; axis < 2; ++axis) {
      for (int k = 0; k < F; ++k) {
        const double candidate = current_foot[axis] + (k + 1) * step_length[axis] +
                                 (axis == 1 ? ((k % 2 == 0) ? -lateral : 0.0) : 0.0);
        g[axis * F + k] = -2.0 * beta * candidate;
      }
    }
    problem.addCost(cost, h, g);
    for (int axis = 0; axis < 2; ++axis) {
      Eigen::VectorXd lo(C), hi(C);
      for (int i = 0; i < C; ++i) {
        const bool on_current = i < first_switch;
        const double centre = on_current ? current_foot[axis] : 0.0;  // variable footsteps enter the row
        lo[i] = centre - dz / 2 - zmp0[axis];
        hi[i] = centre + dz / 2 - zmp0[axis];
      }
      problem.setBounds(zmp[axis], lo, hi);
      Eigen::VectorXd klo(F), khi(F);
      for (int k = 0; k < F; ++k) {
        const double nominal = step_length[axis] + (axis == 1 ? (k % 2 == 0 ? -lateral : lateral) : 0.0);
        const double half = axis == 0 ? 0.15 : 0.035;
        const double offset = k == 0 ? current_foot[axis] : 0.0;
        klo[k] = offset + nominal - half;
        khi[k] = offset + nominal + half;
      }
      problem.setBounds(kinematic[axis], klo, khi);
      const double xu = com[axis] + com_vel[axis] / eta;
      const double b = eta / (1.0 - std::exp(-eta * delta)) * (xu - zmp0[axis]);
      Eigen::VectorXd bb(1);
      bb[0] = b;
      problem.setBounds(stability[axis], bb, bb);
    }
  }
};

inline IsmpcQp makeIsmpcQp(int C) {
  IsmpcQp out;
  out.C = C;
  const int first_switch = 20, step = 60;
  out.F = 0;
  for (int s = first_switch; s < C; s += step) ++out.F;
  qp::ProblemBuilder b;
  const qp::Block u[2] = {b.addVariables("zmp_velocity_x", C), b.addVariables("zmp_velocity_y", C)};
  const qp::Block f[2] = {b.addVariables("footstep_x", out.F), b.addVariables("footstep_y", out.F)};
  std::vector<qp::Entry> hess;
  for (int a = 0; a < 2; ++a) {
    for (const auto& e : qp::diagonalEntries(u[a])) hess.push_back(e);
  }
  for (int a = 0; a < 2; ++a) {
    for (const auto& e : qp::diagonalEntries(f[a])) hess.push_back(e);
  }
  std::vector<int> grad;
  for (int a = 0; a < 2; ++a) {
    for (int k = 0; k < out.F; ++k) grad.push_back(f[a].offset + k);
  }
  out.cost = b.addCostTerm("effort_and_footsteps", hess, grad);
  for (int a = 0; a < 2; ++a) {
    std::vector<qp::Entry> zmp;
    for (int i = 0; i < C; ++i) {
      for (int j = 0; j <= i; ++j) zmp.emplace_back(i, u[a].offset + j);
      if (i >= first_switch) zmp.emplace_back(i, f[a].offset + (i - first_switch) / step);
    }
    out.zmp[a] = b.addConstraintTerm(a == 0 ? "zmp_x" : "zmp_y", C, zmp);
    std::vector<qp::Entry> kin;
    for (int k = 0; k < out.F; ++k) {
      kin.emplace_back(k, f[a].offset + k);
      if (k > 0) kin.emplace_back(k, f[a].offset + k - 1);
    }
    out.kinematic[a] = b.addConstraintTerm(a == 0 ? "kinematic_x" : "kinematic_y", out.F, kin);
    std::vector<qp::Entry> stab;
    for (int i = 0; i < C; ++i) stab.emplace_back(0, u[a].offset + i);
    out.stability[a] = b.addConstraintTerm(a == 0 ? "stability_x" : "stability_y", 1, stab);
  }
  out.problem = b.build();
  // Constant matrix values.
  for (int a = 0; a < 2; ++a) {
    std::vector<double> v;
    for (int i = 0; i < C; ++i) {
      for (int j = 0; j <= i; ++j) v.push_back(out.delta);
      if (i >= first_switch) v.push_back(-1.0);
    }
    const Eigen::VectorXd lo = Eigen::VectorXd::Constant(C, -qp::kInf), hi = Eigen::VectorXd::Constant(C, qp::kInf);
    out.problem.setConstraint(out.zmp[a], Eigen::Map<Eigen::VectorXd>(v.data(), v.size()), lo, hi);
    std::vector<double> kv;
    for (int k = 0; k < out.F; ++k) {
      kv.push_back(1.0);
      if (k > 0) kv.push_back(-1.0);
    }
    out.problem.setConstraint(out.kinematic[a], Eigen::Map<Eigen::VectorXd>(kv.data(), kv.size()),
                              Eigen::VectorXd::Constant(out.F, -qp::kInf), Eigen::VectorXd::Constant(out.F, qp::kInf));
    Eigen::VectorXd sv(C);
    for (int i = 0; i < C; ++i) sv[i] = std::exp(-i * out.eta * out.delta);
    out.problem.setConstraint(out.stability[a], sv, Eigen::VectorXd::Zero(1), Eigen::VectorXd::Zero(1));
  }
  out.setState(kNominalCom, kNominalComVelocity, kNominalZmp);
  return out;
}

// A whole-body-controller-shaped QP: 38 variables (floating base + 32 joints), P = J'J + 1e-3 I from 30 task rows,
// box bounds on every variable (velocity limits), 20 general rows (contact constraints) with bounds around a
// feasible point.
struct WbcQp {
  qp::Problem problem;
  Eigen::MatrixXd J;
  Eigen::VectorXd e;
};

inline WbcQp makeWbcQp(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  const int n = 38, m = 20, t = 30;
  WbcQp w;
  w.J.resize(t, n);
  for (int i = 0; i < w.J.size(); ++i) w.J.data()[i] = N(rng);
  w.e.resize(t);
  for (int i = 0; i < t; ++i) w.e[i] = N(rng);
  const Eigen::MatrixXd P = w.J.transpose() * w.J + 1e-3 * Eigen::MatrixXd::Identity(n, n);
  auto& p = w.problem;
  p.n = n;
  p.m = m;
  p.P = Eigen::MatrixXd(P.triangularView<Eigen::Upper>()).sparseView(0.0, 0.0);
  p.q = -w.J.transpose() * w.e;
  Eigen::MatrixXd A(m, n);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = N(rng);
  p.A = A.sparseView(0.0, 0.0);
  Eigen::VectorXd x0(n);
  for (int i = 0; i < n; ++i) x0[i] = 0.2 * N(rng);
  const Eigen::VectorXd z0 = A * x0;
  p.l = z0.array() - 0.1;
  p.u = z0.array() + 0.1;
  p.xl = Eigen::VectorXd::Constant(n, -1.0);
  p.xu = Eigen::VectorXd::Constant(n, 1.0);
  p.P.makeCompressed();
  p.A.makeCompressed();
  return w;
}

}  // namespace locoman::bench
