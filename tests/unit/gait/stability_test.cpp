// The stability constraint against the exact LIP: a ZMP-velocity sequence that satisfies the constraint, integrated
// with the exact discretisation, must end with x_u = x_z (truncated), x_u - x_z unchanged (periodic), or with the
// DCM equal to eta int exp(-eta t) x_z over the anticipated ZMP (anticipative). A coefficient with eta^3 in place of
// eta fails all three.
#include <gtest/gtest.h>

#include <random>

#include "locoman/gait/lip.hpp"
#include "locoman/gait/stability.hpp"

namespace locoman::gait {
namespace {

constexpr double kG = 9.81;
constexpr double kH = 0.53;
constexpr double kDt = 0.01;

// The minimum-norm u with b'u = r.
Eigen::VectorXd satisfying(const Eigen::VectorXd& b, double r) { return b * (r / b.squaredNorm()); }

LipState integrate(const Lip& lip, LipState s, const Eigen::VectorXd& u) {
  for (Eigen::Index i = 0; i < u.size(); ++i) s = lip.step(s, u[i]);
  return s;
}

TEST(Lip, ExactStepMatchesAFineRungeKuttaIntegration) {
  const Lip lip(kH, kG, kDt);
  LipState s{0.02, -0.1, 0.01};
  const double u = 0.3;
  // RK4 on xddot = eta^2 (x - z), z = z0 + u t, with 1000 substeps.
  double x = s.com, v = s.com_velocity, t = 0.0;
  const int n = 1000;
  const double h = kDt / n, e2 = lip.eta() * lip.eta();
  auto acc = [&](double xx, double tt) { return e2 * (xx - (s.zmp + u * tt)); };
  for (int k = 0; k < n; ++k) {
    const double k1x = v, k1v = acc(x, t);
    const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x, t + 0.5 * h);
    const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x, t + 0.5 * h);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x, t + h);
    x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    t += h;
  }
  const LipState e = lip.step(s, u);
  EXPECT_NEAR(e.com, x, 1e-13);
  EXPECT_NEAR(e.com_velocity, v, 1e-12);
  EXPECT_NEAR(e.zmp, s.zmp + u * kDt, 1e-15);
}

TEST(Stability, TruncatedTailEndsWithTheDcmOnTheZmp) {
  const Lip lip(kH, kG, kDt);
  const int C = 100;
  const StabilityConstraint sc(lip.eta(), kDt, C, C);
  const LipState s{0.03, 0.2, 0.0};
  const double r = sc.rhs(Tail::kTruncated, s.dcm(lip.eta()), s.zmp, Eigen::VectorXd());
  const LipState end = integrate(lip, s, satisfying(sc.coefficients(), r));
  EXPECT_NEAR(end.dcm(lip.eta()), end.zmp, 1e-12);
  // The eta^3 variant of public code does not have this property.
  const double eta = lip.eta();
  const double wrong = eta * eta * eta / (1.0 - std::exp(-eta * kDt)) * (s.dcm(eta) - s.zmp);
  const LipState bad = integrate(lip, s, satisfying(sc.coefficients(), wrong));
  EXPECT_GT(std::abs(bad.dcm(eta) - bad.zmp), 1e-3);
}

TEST(Stability, PeriodicTailKeepsTheDcmOffset) {
  const Lip lip(kH, kG, kDt);
  const int C = 80;
  const StabilityConstraint sc(lip.eta(), kDt, C, C);
  const LipState s{-0.01, 0.15, 0.02};
  const double r = sc.rhs(Tail::kPeriodic, s.dcm(lip.eta()), s.zmp, Eigen::VectorXd());
  const LipState end = integrate(lip, s, satisfying(sc.coefficients(), r));
  EXPECT_NEAR(end.dcm(lip.eta()) - end.zmp, s.dcm(lip.eta()) - s.zmp, 1e-12);
}

TEST(Stability, AnticipativeTailMatchesTheBoundednessIntegral) {
  // With u over C and the anticipated u~ over P - C, followed by a stop: integrating all P samples must end with
  // x_u = x_z (the whole sequence satisfies the truncated condition over P).
  const Lip lip(kH, kG, kDt);
  const int C = 100, P = 160;
  const StabilityConstraint sc(lip.eta(), kDt, C, P);
  std::mt19937 rng(4);
  std::normal_distribution<double> N(0.0, 0.2);
  Eigen::VectorXd tail(P - C);
  for (int i = 0; i < P - C; ++i) tail[i] = N(rng);
  const LipState s{0.0, 0.3, -0.02};
  const double r = sc.rhs(Tail::kAnticipative, s.dcm(lip.eta()), s.zmp, tail);
  Eigen::VectorXd all(P);
  all << satisfying(sc.coefficients(), r), tail;
  const LipState end = integrate(lip, s, all);
  EXPECT_NEAR(end.dcm(lip.eta()), end.zmp, 1e-11);
}

TEST(Stability, RejectsBadParameters) {
  EXPECT_THROW(StabilityConstraint(-1.0, 0.01, 10, 10), std::invalid_argument);
  EXPECT_THROW(StabilityConstraint(4.3, 0.01, 10, 5), std::invalid_argument);
  Tail t;
  EXPECT_TRUE(parseTail("anticipative", t));
  EXPECT_EQ(t, Tail::kAnticipative);
  EXPECT_FALSE(parseTail("anticipatory", t));
}

}  // namespace
}  // namespace locoman::gait
