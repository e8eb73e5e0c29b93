// CoM stabiliser: QP solutions against the per-axis clamp formula (written out here, independently of the
// module), against a second QP solver and a brute-force boundary search; ZMP bounds for adversarial
// references; allocation-free steps; invalid input held and counted; solver failure answered by the closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "locoman/stabilizer/com_stabilizer.hpp"

namespace locoman::stabilizer {
namespace {

constexpr double kG = 9.81;
constexpr double kH = 0.53;
constexpr double kDt = 0.01;

SupportPolygon doubleSupport(double yaw_left = 0.0, double yaw_right = 0.0, double stagger = 0.0) {
  SupportPolygon p;
  FootRectangle foot;  // iCub sole
  EXPECT_TRUE(makeSupportPolygon(foot, {{stagger, 0.07}, yaw_left}, {{0.0, -0.07}, yaw_right}, true, true, p));
  return p;
}

StabilizerInput randomInput(std::mt19937& rng, double velocity_scale) {
  std::uniform_real_distribution<double> pos(-0.1, 0.15);
  std::uniform_real_distribution<double> vel(-velocity_scale, velocity_scale);
  StabilizerInput in;
  in.measured_com = {pos(rng), pos(rng)};
  in.measured_com_velocity = {vel(rng) * 0.2, vel(rng) * 0.2};
  in.reference_com = {pos(rng), pos(rng)};
  in.reference_com_velocity = {vel(rng), vel(rng)};
  in.reference_com_acceleration = {vel(rng), vel(rng)};
  return in;
}

// The velocity reference with the position feedback: xdot_ref + gain (x_ref - x).
double vref(const StabilizerSettings& s, const StabilizerInput& in, int i) {
  return in.reference_com_velocity[i] + s.position_gain * (in.reference_com[i] - in.measured_com[i]);
}

// The paper's per-axis closed form, written out: z_i = clamp(argmin (xdot_ref - xdot - T k (x - z))^2 +
// lambda (z - c)^2, lo, hi) = clamp((b^2 zreq + lambda c) / (b^2 + lambda), lo, hi), b = T g / h.
Eigen::Vector2d perAxisClamp(const StabilizerSettings& s, const StabilizerInput& in, const SupportPolygon& p) {
  const double b = s.dt * s.gravity / s.com_height;
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  p.boundingBox(lo, hi);
  const Eigen::Vector2d c = p.centroid();
  Eigen::Vector2d z;
  for (int i = 0; i < 2; ++i) {
    const double zreq = in.measured_com[i] - (vref(s, in, i) - in.measured_com_velocity[i]) / b;
    const double lambda = s.regularisation[i];
    z[i] = std::clamp((b * b * zreq + lambda * c[i]) / (b * b + lambda), lo[i], hi[i]);
  }
  return z;
}

double tickCost(const StabilizerSettings& s, const StabilizerInput& in, const SupportPolygon& p,
                const Eigen::Vector2d& z) {
  const double b = s.dt * s.gravity / s.com_height;
  const Eigen::Vector2d c = p.centroid();
  double cost = 0.0;
  for (int i = 0; i < 2; ++i) {
    const double next = in.measured_com_velocity[i] + b * (in.measured_com[i] - z[i]);
    const double e = vref(s, in, i) - next;
    cost += e * e + s.regularisation[i] * (z[i] - c[i]) * (z[i] - c[i]);
  }
  return cost;
}

TEST(ComStabilizer, BoundingBoxFormAgreesWithThePerAxisClamp) {
  StabilizerSettings s;
  s.dt = kDt;
  s.constraint = SupportConstraint::kBoundingBox;
  s.regularisation = {1e-2, 2e-2};  // large enough to matter in the comparison
  s.position_gain = 0.1;  // small: the random reference positions are up to 0.25 m away
  ComStabilizer st;
  st.configure(s);
  const SupportPolygon p = doubleSupport();
  std::mt19937 rng(1);
  int saturated = 0;
  for (int k = 0; k < 500; ++k) {
    // The one-tick ZMP shift is (xdot_ref - xdot) / (T g / h) = 5.4 s (xdot_ref - xdot): references of a few
    // cm/s give both saturated and free ticks.
    const StabilizerInput in = randomInput(rng, 0.02);
    StabilizerOutput out;
    st.step(in, p, out);
    ASSERT_EQ(out.status, StabilizerStatus::kSolved) << qp::toString(out.qp_status);
    const Eigen::Vector2d ref = perAxisClamp(s, in, p);
    EXPECT_NEAR(out.zmp.x(), ref.x(), 1e-8);
    EXPECT_NEAR(out.zmp.y(), ref.y(), 1e-8);
    // The outputs recomputed from z: the Euler LIP step from the MEASURED CoM on both axes.
    for (int i = 0; i < 2; ++i) {
      const double v = in.measured_com_velocity[i] + kDt * kG / kH * (in.measured_com[i] - out.zmp[i]);
      EXPECT_NEAR(out.com_velocity[i], v, 1e-12);
      EXPECT_NEAR(out.com[i], in.measured_com[i] + kDt * v, 1e-12);
      EXPECT_NEAR(out.zmp_reference[i], in.reference_com[i] - in.reference_com_acceleration[i] * kH / kG, 1e-12);
    }
    saturated += out.saturated ? 1 : 0;
  }
  EXPECT_GT(saturated, 50);   // the sample exercises both regimes
  EXPECT_LT(saturated, 450);
  EXPECT_EQ(st.counters().solved, 500);
  EXPECT_EQ(st.counters().fallbacks, 0);
}

TEST(ComStabilizer, UnconstrainedWithoutRegularisationTracksTheReferenceExactly) {
  StabilizerSettings s;
  s.regularisation.setZero();
  s.position_gain = 0.0;
  ComStabilizer st;
  st.configure(s);
  const SupportPolygon p = doubleSupport();
  StabilizerInput in;
  in.measured_com = {0.01, -0.005};
  in.measured_com_velocity = {0.02, -0.01};
  in.reference_com_velocity = {0.025, -0.008};  // a one-tick change that needs a ZMP inside the support
  StabilizerOutput out;
  st.step(in, p, out);
  EXPECT_FALSE(out.saturated);
  EXPECT_NEAR(out.com_velocity.x(), 0.025, 1e-9);
  EXPECT_NEAR(out.com_velocity.y(), -0.008, 1e-9);
  EXPECT_NEAR((out.zmp - out.zmp_required).norm(), 0.0, 1e-9);
}

TEST(ComStabilizer, PolygonFormAgreesWithClosedFormSecondSolverAndBruteForce) {
  for (const char* solver : {"active_set", "ipm"}) {
    StabilizerSettings s;
    s.solver = solver;
    s.regularisation = {1e-2, 2e-2};
    s.position_gain = 0.1;
    ComStabilizer st;
    st.configure(s);
    std::mt19937 rng(3);
    int saturated = 0;
    for (int k = 0; k < 300; ++k) {
      // Rotated, staggered feet: the polygon couples x and y.
      const SupportPolygon p = doubleSupport(0.3 * std::sin(k), -0.25 * std::cos(k), 0.08 * std::sin(0.3 * k));
      const StabilizerInput in = randomInput(rng, 0.02);
      StabilizerOutput out;
      st.step(in, p, out);
      ASSERT_EQ(out.status, StabilizerStatus::kSolved) << solver << " " << qp::toString(out.qp_status);
      EXPECT_TRUE(p.contains(out.zmp, 1e-7));
      const Eigen::Vector2d cf = closedFormZmp(s, in, p, Eigen::Vector2d::Zero());
      EXPECT_NEAR((out.zmp - cf).norm(), 0.0, 1e-6) << solver << " tick " << k;
      // Brute force over the boundary and the interior grid: nothing feasible is cheaper than z.
      const double cz = tickCost(s, in, p, out.zmp);
      saturated += out.saturated ? 1 : 0;
      if (out.saturated && k % 10 == 0) {
        for (int i = 0; i < p.size(); ++i) {
          const Eigen::Vector2d a = p.vertex(i);
          const Eigen::Vector2d d = p.vertex((i + 1) % p.size()) - a;
          for (int j = 0; j <= 2000; ++j) EXPECT_GE(tickCost(s, in, p, a + (j / 2000.0) * d), cz - 1e-9);
        }
      }
    }
    EXPECT_GT(saturated, 30);
    EXPECT_LT(saturated, 270);
  }
}

TEST(ComStabilizer, ZmpVelocityVariantAgreesWithItsClosedForm) {
  for (const auto constraint : {SupportConstraint::kBoundingBox, SupportConstraint::kPolygon}) {
    StabilizerSettings s;
    s.variable = Variable::kZmpVelocity;
    s.constraint = constraint;
    s.velocity_regularisation = {1e-6, 2e-6};
    ComStabilizer st;
    st.configure(s);
    const SupportPolygon p = doubleSupport(0.2, -0.1, 0.03);
    std::mt19937 rng(5);
    Eigen::Vector2d previous = p.centroid();  // the first tick starts from the centroid
    const double k = kG / kH;
    for (int t = 0; t < 300; ++t) {
      const StabilizerInput in = randomInput(rng, 0.02);
      StabilizerOutput out;
      st.step(in, p, out);
      ASSERT_EQ(out.status, StabilizerStatus::kSolved);
      if (constraint == SupportConstraint::kBoundingBox) {
        // Written out: zdot* = -(a b) / (b^2 + lambda_v), b = T^2 k, a = xdot_ref - xdot - T k (x - z_prev);
        // z = clamp(z_prev + T zdot*, lo, hi).
        Eigen::Vector2d lo;
        Eigen::Vector2d hi;
        p.boundingBox(lo, hi);
        const double b = kDt * kDt * k;
        for (int i = 0; i < 2; ++i) {
          const double a = vref(s, in, i) - in.measured_com_velocity[i] -
                           kDt * k * (in.measured_com[i] - previous[i]);
          const double zdot = -(a * b) / (b * b + s.velocity_regularisation[i]);
          EXPECT_NEAR(out.zmp[i], std::clamp(previous[i] + kDt * zdot, lo[i], hi[i]), 1e-8);
        }
      } else {
        EXPECT_NEAR((out.zmp - closedFormZmp(s, in, p, previous)).norm(), 0.0, 1e-6);
      }
      EXPECT_NEAR((out.zmp_velocity - (out.zmp - previous) / kDt).norm(), 0.0, 1e-9);
      if (constraint == SupportConstraint::kPolygon) {
        EXPECT_TRUE(p.contains(out.zmp, 1e-7));
      }
      previous = out.zmp;
    }
  }
}

TEST(ComStabilizer, AdversarialReferencesKeepTheZmpInsideTheSupport) {
  for (const auto variable : {Variable::kZmp, Variable::kZmpVelocity}) {
    StabilizerSettings s;
    s.variable = variable;
    ComStabilizer st;
    st.configure(s);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> huge(-1e4, 1e4);
    for (int t = 0; t < 400; ++t) {
      // Single support alternating with double support, and references from absurd to astronomic.
      SupportPolygon p;
      const bool left = t % 3 != 1;
      const bool right = t % 3 != 2;
      ASSERT_TRUE(makeSupportPolygon(FootRectangle{}, {{0.02, 0.07}, 0.2}, {{0.0, -0.07}, -0.1}, left, right, p));
      StabilizerInput in;
      in.measured_com = {huge(rng) * 1e-4, huge(rng) * 1e-4};
      in.measured_com_velocity = {huge(rng) * 1e-3, huge(rng) * 1e-3};
      in.reference_com = {huge(rng), huge(rng)};
      in.reference_com_velocity = {huge(rng) * (t % 2 == 0 ? 1.0 : 1e4), huge(rng)};
      in.reference_com_acceleration = {huge(rng), huge(rng)};
      StabilizerOutput out;
      st.step(in, p, out);
      EXPECT_NE(out.status, StabilizerStatus::kHeld);
      EXPECT_TRUE(p.contains(out.zmp, 1e-7)) << "tick " << t << " violation " << p.maxViolation(out.zmp);
      EXPECT_TRUE(out.com.allFinite());
    }
    EXPECT_EQ(st.counters().fallbacks, 0) << toString(variable);
  }
}

TEST(ComStabilizer, StepIsAllocationFree) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting unavailable (sanitizer)";
  for (const char* solver : {"active_set", "ipm"}) {
    for (const auto variable : {Variable::kZmp, Variable::kZmpVelocity}) {
      StabilizerSettings s;
      s.solver = solver;
      s.variable = variable;
      ComStabilizer st;
      st.configure(s);
      const SupportPolygon p2 = doubleSupport(0.2, -0.2, 0.05);
      SupportPolygon p1;
      ASSERT_TRUE(makeSupportPolygon(FootRectangle{}, {{0.0, 0.07}, 0.0}, {{0.0, -0.07}, 0.0}, true, false, p1));
      std::mt19937 rng(2);
      std::vector<StabilizerInput> inputs;
      for (int k = 0; k < 200; ++k) inputs.push_back(randomInput(rng, 5.0));
      inputs[50].measured_com.x() = NAN;
      StabilizerOutput out;
      st.step(inputs[0], p2, out);  // the first solve may size internal caches
      testing::ScopedAllocationCount count;
      for (int k = 0; k < 200; ++k) st.step(inputs[static_cast<size_t>(k)], k % 7 < 4 ? p2 : p1, out);
      EXPECT_EQ(count.count(), 0u) << solver << " " << toString(variable);
    }
  }
}

TEST(ComStabilizer, NonFiniteInputOrNoSupportHoldsTheLastOutputAndIsCounted) {
  ComStabilizer st;
  st.configure(StabilizerSettings{});
  const SupportPolygon p = doubleSupport();
  StabilizerInput in;
  in.measured_com = {0.01, 0.02};
  in.reference_com_velocity = {0.1, 0.0};
  StabilizerOutput good;
  st.step(in, p, good);
  ASSERT_EQ(good.status, StabilizerStatus::kSolved);
  for (int variant = 0; variant < 4; ++variant) {
    StabilizerInput bad = in;
    SupportPolygon support = p;
    if (variant == 0) bad.measured_com.y() = NAN;
    if (variant == 1) bad.reference_com_velocity.x() = INFINITY;
    if (variant == 2) bad.reference_com_acceleration.y() = -NAN;
    if (variant == 3) support.clear();
    StabilizerOutput out;
    st.step(bad, support, out);
    EXPECT_EQ(out.status, StabilizerStatus::kHeld);
    EXPECT_EQ(out.com, good.com);
    EXPECT_EQ(out.zmp, good.zmp);
    EXPECT_EQ(out.com_velocity, Eigen::Vector2d::Zero());
    EXPECT_TRUE(out.zmp_reference.allFinite() && out.zmp_required.allFinite());
  }
  EXPECT_EQ(st.counters().held, 4);
  EXPECT_EQ(st.counters().ticks, 5);
  // Recovers on the next valid tick.
  StabilizerOutput again;
  st.step(in, p, again);
  EXPECT_EQ(again.status, StabilizerStatus::kSolved);
  EXPECT_NEAR((again.zmp - good.zmp).norm(), 0.0, 1e-12);
  // Held before any valid tick: the measured CoM if finite, else the support centroid; never NaN.
  ComStabilizer fresh;
  fresh.configure(StabilizerSettings{});
  StabilizerInput nan_all;
  nan_all.measured_com.setConstant(NAN);
  StabilizerOutput out;
  fresh.step(nan_all, p, out);
  EXPECT_EQ(out.status, StabilizerStatus::kHeld);
  EXPECT_NEAR((out.com - p.centroid()).norm(), 0.0, 1e-15);
  EXPECT_TRUE(out.zmp.allFinite());
}

TEST(ComStabilizer, SolverFailureFallsBackToTheClosedFormAndIsCounted) {
  StabilizerSettings s;
  s.solver = "ipm";
  s.max_iterations = 1;  // cannot converge in one iteration
  ComStabilizer st;
  st.configure(s);
  const SupportPolygon p = doubleSupport(0.3, -0.2, 0.05);
  std::mt19937 rng(9);
  for (int k = 0; k < 20; ++k) {
    const StabilizerInput in = randomInput(rng, 3.0);
    StabilizerOutput out;
    st.step(in, p, out);
    EXPECT_EQ(out.status, StabilizerStatus::kFallback) << qp::toString(out.qp_status);
    EXPECT_NEAR((out.zmp - closedFormZmp(s, in, p, Eigen::Vector2d::Zero())).norm(), 0.0, 1e-15);
    EXPECT_TRUE(p.contains(out.zmp, 1e-12));
  }
  EXPECT_EQ(st.counters().fallbacks, 20);
}

TEST(ComStabilizer, PositionFeedbackRemovesTheDriftOfTheVelocityOnlyLaw) {
  // Closed loop with a perfect robot (measured = stabilised): 600 s of a slow sway inside the support.
  auto maxError = [](double gain) {
    StabilizerSettings s;
    s.position_gain = gain;
    ComStabilizer st;
    st.configure(s);
    const SupportPolygon p = doubleSupport();
    StabilizerInput in;
    StabilizerOutput out;
    double err = 0.0;
    for (int k = 0; k < 60000; ++k) {
      const double t = 0.01 * k;
      in.reference_com = {0.01 + 0.02 * std::sin(0.5 * t), 0.05 * std::sin(0.4 * t)};
      in.reference_com_velocity = {0.01 * std::cos(0.5 * t), 0.02 * std::cos(0.4 * t)};
      in.reference_com_acceleration = {-0.005 * std::sin(0.5 * t), -0.008 * std::sin(0.4 * t)};
      st.step(in, p, out);
      EXPECT_TRUE(p.contains(out.zmp, 1e-7));
      in.measured_com = out.com;
      in.measured_com_velocity = out.com_velocity;
      if (k > 100) err = std::max(err, (out.com - in.reference_com).norm());
    }
    EXPECT_EQ(st.counters().fallbacks, 0);
    return err;
  };
  EXPECT_GT(maxError(0.0), 0.01);   // the paper's law: the regularisation's bias integrates
  EXPECT_LT(maxError(1.0), 0.005);  // the default
}

TEST(ComStabilizer, UsesTheMeasuredCoMOnBothAxes) {
  // Regression for the authors' y-axis bug (the desired CoM in the LIP update): with no position feedback the
  // reference position must not change the chosen ZMP or the stabilised velocity, on either axis.
  ComStabilizer st;
  StabilizerSettings paper;
  paper.position_gain = 0.0;
  st.configure(paper);
  const SupportPolygon p = doubleSupport();
  StabilizerInput in;
  in.measured_com = {0.01, 0.03};
  in.measured_com_velocity = {0.0, 0.05};
  in.reference_com_velocity = {0.002, 0.045};  // unsaturated on both axes
  StabilizerOutput a;
  st.step(in, p, a);
  st.reset();
  in.reference_com = {0.05, -0.06};
  StabilizerOutput b;
  st.step(in, p, b);
  EXPECT_NEAR((a.zmp - b.zmp).norm(), 0.0, 1e-12);
  EXPECT_NEAR((a.com_velocity - b.com_velocity).norm(), 0.0, 1e-12);
  // ... whereas the measured CoM does, on y as on x.
  st.reset();
  in.measured_com.y() += 0.01;
  StabilizerOutput c;
  st.step(in, p, c);
  EXPECT_GT(std::abs(c.zmp.y() - a.zmp.y()), 1e-3);
}

TEST(ComStabilizer, SettingsAreValidated) {
  ComStabilizer st;
  StabilizerSettings s;
  s.dt = 0.0;
  EXPECT_THROW(st.configure(s), std::invalid_argument);
  s = {};
  s.regularisation.x() = -1.0;
  EXPECT_THROW(st.configure(s), std::invalid_argument);
  s = {};
  s.solver = "no_such_solver";
  EXPECT_THROW(st.configure(s), std::invalid_argument);
  s = {};
  s.com_height = NAN;
  EXPECT_THROW(st.configure(s), std::invalid_argument);
  Variable v;
  EXPECT_TRUE(parseVariable("zmp_velocity", v));
  EXPECT_EQ(v, Variable::kZmpVelocity);
  EXPECT_FALSE(parseVariable("zmpvel", v));
}

}  // namespace
}  // namespace locoman::stabilizer
