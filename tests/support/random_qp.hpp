#pragma once
// Seeded random convex QPs of several shapes, feasible by construction (bounds are placed around A x0), for
// solver tests. Header-only; uses the qp::Problem form.
#include <random>

#include "locoman/qp/problem.hpp"

namespace locoman::testing {

enum class QpShape {
  kGeneral,        // PD P, mixed equality / one-sided / two-sided rows, box
  kEqualityOnly,   // l = u on every row, no box
  kBoxOnly,        // m = 0, box on every variable
  kDegenerate,     // duplicated and parallel rows, several active at the solution
  kRankDeficientP, // P = B'B with rank n/2, box keeps it bounded
  kLinear,         // P = 0, box keeps it bounded
};

inline qp::Problem randomQp(QpShape shape, int n, int m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  qp::Problem p;
  p.name = "random";
  p.n = n;
  if (shape == QpShape::kBoxOnly) m = 0;
  p.m = m;
  Eigen::MatrixXd Pd = Eigen::MatrixXd::Zero(n, n);
  if (shape == QpShape::kRankDeficientP) {
    Eigen::MatrixXd B(n / 2, n);
    for (int i = 0; i < B.size(); ++i) B.data()[i] = N(rng);
    Pd = B.transpose() * B;
  } else if (shape != QpShape::kLinear) {
    Eigen::MatrixXd B(n, n);
    for (int i = 0; i < B.size(); ++i) B.data()[i] = U(rng) < 0.3 ? N(rng) : 0.0;
    Pd = B.transpose() * B + 0.1 * Eigen::MatrixXd::Identity(n, n);
  }
  p.P = Pd.triangularView<Eigen::Upper>().toDenseMatrix().sparseView(0.0, 0.0);
  p.P.makeCompressed();
  p.q.resize(n);
  for (int i = 0; i < n; ++i) p.q[i] = N(rng);
  Eigen::MatrixXd Ad = Eigen::MatrixXd::Zero(m, n);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < n; ++j) Ad(i, j) = U(rng) < 0.5 ? N(rng) : 0.0;
    Ad(i, i % n) += 1.0;
  }
  if (shape == QpShape::kDegenerate && m >= 4) {
    Ad.row(1) = Ad.row(0);
    Ad.row(3) = 2.0 * Ad.row(2);
  }
  p.A = Ad.sparseView(0.0, 0.0);
  p.A.makeCompressed();
  Eigen::VectorXd x0(n);
  for (int i = 0; i < n; ++i) x0[i] = N(rng);
  const Eigen::VectorXd z0 = Ad * x0;
  p.l.resize(m);
  p.u.resize(m);
  for (int i = 0; i < m; ++i) {
    const double r = U(rng);
    if (shape == QpShape::kEqualityOnly) {
      p.l[i] = p.u[i] = z0[i];
    } else if (shape == QpShape::kDegenerate) {
      p.l[i] = -qp::kInf;
      p.u[i] = z0[i];  // x0 makes every row active: degenerate vertex
    } else if (r < 0.2) {
      p.l[i] = p.u[i] = z0[i];
    } else if (r < 0.5) {
      p.l[i] = -qp::kInf;
      p.u[i] = z0[i] + U(rng);
    } else if (r < 0.7) {
      p.l[i] = z0[i] - U(rng);
      p.u[i] = qp::kInf;
    } else {
      p.l[i] = z0[i] - U(rng);
      p.u[i] = z0[i] + U(rng);
    }
  }
  if (shape == QpShape::kDegenerate && m >= 4) {
    p.u[1] = p.u[0];
    p.u[3] = 2.0 * p.u[2];
  }
  if (shape != QpShape::kEqualityOnly) {
    p.xl.resize(n);
    p.xu.resize(n);
    for (int j = 0; j < n; ++j) {
      p.xl[j] = x0[j] - 1.0 - U(rng);
      p.xu[j] = x0[j] + 1.0 + U(rng);
    }
  }
  return p;
}

}  // namespace locoman::testing
