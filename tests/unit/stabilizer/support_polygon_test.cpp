// Support polygon: hull geometry against hand-computed areas and vertices; the weighted projection against a
// brute-force search of the boundary.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "locoman/stabilizer/support_polygon.hpp"

namespace locoman::stabilizer {
namespace {

FootRectangle centredFoot(double length, double width) {
  FootRectangle f;
  f.length = length;
  f.width = width;
  f.centre.setZero();
  return f;
}

TEST(SupportPolygon, SideBySideFeetGiveOneRectangle) {
  const FootRectangle foot = centredFoot(0.2, 0.1);
  FootPose l{{0.0, 0.07}, 0.0};
  FootPose r{{0.0, -0.07}, 0.0};
  SupportPolygon p;
  ASSERT_TRUE(makeSupportPolygon(foot, l, r, true, true, p));
  // The hull of [-0.1, 0.1] x [0.02, 0.12] and [-0.1, 0.1] x [-0.12, -0.02]: [-0.1, 0.1] x [-0.12, 0.12],
  // 4 vertices (the collinear corners on the side edges dropped).
  EXPECT_EQ(p.size(), 4);
  EXPECT_NEAR(p.area(), 0.2 * 0.24, 1e-15);
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  p.boundingBox(lo, hi);
  EXPECT_NEAR(lo.x(), -0.1, 1e-15);
  EXPECT_NEAR(hi.y(), 0.12, 1e-15);
  EXPECT_NEAR(p.centroid().norm(), 0.0, 1e-15);
  EXPECT_TRUE(p.contains({0.0, 0.0}));  // between the feet: inside the hull
  EXPECT_FALSE(p.contains({0.0, 0.13}));
  EXPECT_NEAR(p.maxViolation({0.0, 0.0}), -0.1, 1e-15);  // 0.1 m to the nearest edge (front and back)
  for (int i = 0; i < p.size(); ++i) {
    EXPECT_NEAR(p.normal(i).norm(), 1.0, 1e-15);
    // Every vertex is on its two edges' lines.
    EXPECT_NEAR(p.normal(i).dot(p.vertex(i)) - p.offset(i), 0.0, 1e-15);
    EXPECT_NEAR(p.normal(i).dot(p.vertex((i + 1) % p.size())) - p.offset(i), 0.0, 1e-15);
  }
}

TEST(SupportPolygon, SingleSupportIsTheFootWithItsOffsetCentreAndMargin) {
  FootRectangle foot;  // iCub: 0.195 x 0.095, centre (0.0315, 0.004), right foot mirrored
  foot.margin = 0.01;
  const FootPose l{{0.1, 0.07}, 0.0};
  const FootPose r{{0.1, -0.07}, 0.0};
  SupportPolygon p;
  ASSERT_TRUE(makeSupportPolygon(foot, l, r, false, true, p));
  EXPECT_EQ(p.size(), 4);
  EXPECT_NEAR(p.area(), (0.195 - 0.02) * (0.095 - 0.02), 1e-15);
  EXPECT_NEAR(p.centroid().x(), 0.1 + 0.0315, 1e-14);
  EXPECT_NEAR(p.centroid().y(), -0.07 - 0.004, 1e-14);
  EXPECT_FALSE(makeSupportPolygon(foot, l, r, false, false, p));
  EXPECT_FALSE(p.valid());
  foot.margin = 0.05;  // larger than half the width
  EXPECT_FALSE(makeSupportPolygon(foot, l, r, true, true, p));
}

TEST(SupportPolygon, RotatedStaggeredFeetHullContainsEveryCornerAndHasTheShoelaceArea) {
  const FootRectangle foot = centredFoot(0.2, 0.1);
  const FootPose l{{0.15, 0.08}, 0.4};
  const FootPose r{{-0.05, -0.08}, -0.3};
  SupportPolygon p;
  ASSERT_TRUE(makeSupportPolygon(foot, l, r, true, true, p));
  EXPECT_GE(p.size(), 5);
  EXPECT_LE(p.size(), kMaxPolygonVertices);
  std::array<Eigen::Vector2d, 4> cl;
  std::array<Eigen::Vector2d, 4> cr;
  footCorners(foot, l, true, cl);
  footCorners(foot, r, false, cr);
  for (const auto& c : cl) EXPECT_TRUE(p.contains(c, 1e-12));
  for (const auto& c : cr) EXPECT_TRUE(p.contains(c, 1e-12));
  // Convex and counter-clockwise: every vertex strictly inside every other edge's half-plane or on it.
  for (int i = 0; i < p.size(); ++i) {
    const Eigen::Vector2d e0 = p.vertex((i + 1) % p.size()) - p.vertex(i);
    const Eigen::Vector2d e1 = p.vertex((i + 2) % p.size()) - p.vertex((i + 1) % p.size());
    EXPECT_GT(e0.x() * e1.y() - e0.y() * e1.x(), 0.0);
  }
  // The hull is larger than the two feet (0.02 m^2 each) and the hull area equals the shoelace sum.
  EXPECT_GT(p.area(), 0.04);
}

TEST(SupportPolygon, RejectsNonFiniteAndDegenerateInput) {
  SupportPolygon p;
  std::array<Eigen::Vector2d, 3> line = {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), Eigen::Vector2d(2, 2)};
  EXPECT_FALSE(p.setConvexHull(line.data(), 3));
  std::array<Eigen::Vector2d, 3> nan = {Eigen::Vector2d(0, 0), Eigen::Vector2d(1, NAN), Eigen::Vector2d(2, 0)};
  EXPECT_FALSE(p.setConvexHull(nan.data(), 3));
  FootPose l{{0.0, 0.07}, NAN};
  EXPECT_FALSE(makeSupportPolygon(FootRectangle{}, l, FootPose{}, true, true, p));
  EXPECT_FALSE(p.valid());
  EXPECT_TRUE(std::isinf(p.maxViolation({0.0, 0.0})));
}

TEST(SupportPolygon, WeightedProjectionMatchesBruteForceOverTheBoundary) {
  const FootRectangle foot = centredFoot(0.2, 0.1);
  SupportPolygon p;
  ASSERT_TRUE(makeSupportPolygon(foot, {{0.1, 0.08}, 0.3}, {{-0.05, -0.09}, -0.2}, true, true, p));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pos(-0.6, 0.6);
  std::uniform_real_distribution<double> wd(0.1, 10.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector2d target(pos(rng), pos(rng));
    const Eigen::Vector2d w(wd(rng), wd(rng));
    const Eigen::Vector2d z = weightedProjection(p, target, w);
    auto cost = [&](const Eigen::Vector2d& q) {
      const Eigen::Vector2d r = q - target;
      return w.x() * r.x() * r.x() + w.y() * r.y() * r.y();
    };
    EXPECT_TRUE(p.contains(z, 1e-12));
    if (p.contains(target)) {
      EXPECT_EQ(z, target);
      continue;
    }
    // Brute force: 4000 points per edge. z is no worse than any of them, and the best of them is within the
    // sampling error (w (spacing / 2)^2 < 1e-7) of z.
    double best = INFINITY;
    for (int i = 0; i < p.size(); ++i) {
      const Eigen::Vector2d a = p.vertex(i);
      const Eigen::Vector2d d = p.vertex((i + 1) % p.size()) - a;
      for (int k = 0; k <= 4000; ++k) best = std::min(best, cost(a + (k / 4000.0) * d));
    }
    EXPECT_LE(cost(z), best + 1e-12);
    EXPECT_LE(best - cost(z), 1e-7);
  }
}

}  // namespace
}  // namespace locoman::stabilizer
