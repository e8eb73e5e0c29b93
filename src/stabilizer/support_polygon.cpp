#include "locoman/stabilizer/support_polygon.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace locoman::stabilizer {
namespace {

constexpr int kMaxHullInput = 2 * kMaxPolygonVertices;

double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) noexcept {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

}  // namespace

bool SupportPolygon::setConvexHull(const Eigen::Vector2d* points, int count) noexcept {
  size_ = 0;
  if (points == nullptr || count < 3 || count > kMaxHullInput) return false;
  std::array<Eigen::Vector2d, kMaxHullInput> p;
  double scale = 0.0;
  for (int i = 0; i < count; ++i) {
    if (!points[i].allFinite()) return false;
    p[static_cast<size_t>(i)] = points[i];
    scale = std::max(scale, points[i].cwiseAbs().maxCoeff());
  }
  // Insertion sort by (x, y): at most 16 points.
  for (int i = 1; i < count; ++i) {
    const Eigen::Vector2d key = p[static_cast<size_t>(i)];
    int j = i - 1;
    while (j >= 0 && (p[static_cast<size_t>(j)].x() > key.x() ||
                      (p[static_cast<size_t>(j)].x() == key.x() && p[static_cast<size_t>(j)].y() > key.y()))) {
      p[static_cast<size_t>(j + 1)] = p[static_cast<size_t>(j)];
      --j;
    }
    p[static_cast<size_t>(j + 1)] = key;
  }
  // Andrew's monotone chain; points within eps of a hull edge's line are dropped (collinear).
  const double eps = 1e-12 * std::max(1.0, scale * scale);
  std::array<Eigen::Vector2d, 2 * kMaxHullInput> hull;
  int k = 0;
  for (int i = 0; i < count; ++i) {
    while (k >= 2 && cross(hull[static_cast<size_t>(k - 2)], hull[static_cast<size_t>(k - 1)],
                           p[static_cast<size_t>(i)]) <= eps) {
      --k;
    }
    hull[static_cast<size_t>(k++)] = p[static_cast<size_t>(i)];
  }
  for (int i = count - 2, lower = k + 1; i >= 0; --i) {
    while (k >= lower && cross(hull[static_cast<size_t>(k - 2)], hull[static_cast<size_t>(k - 1)],
                               p[static_cast<size_t>(i)]) <= eps) {
      --k;
    }
    hull[static_cast<size_t>(k++)] = p[static_cast<size_t>(i)];
  }
  const int n = k - 1;  // the last point repeats the first
  if (n < 3 || n > kMaxPolygonVertices) return false;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = hull[static_cast<size_t>(i)];
    const Eigen::Vector2d& b = hull[static_cast<size_t>((i + 1) % n)];
    const Eigen::Vector2d e = b - a;
    const double len = e.norm();
    if (!(len > 0.0)) return false;
    vertices_[static_cast<size_t>(i)] = a;
    normals_[static_cast<size_t>(i)] = Eigen::Vector2d(e.y(), -e.x()) / len;
    offsets_[static_cast<size_t>(i)] = normals_[static_cast<size_t>(i)].dot(a);
  }
  size_ = n;
  if (!(area() > 0.0)) {
    size_ = 0;
    return false;
  }
  return true;
}

double SupportPolygon::maxViolation(const Eigen::Vector2d& p) const noexcept {
  if (size_ < 3) return std::numeric_limits<double>::infinity();
  double v = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < size_; ++i) v = std::max(v, normal(i).dot(p) - offset(i));
  return std::isnan(v) ? std::numeric_limits<double>::infinity() : v;
}

void SupportPolygon::boundingBox(Eigen::Vector2d& lower, Eigen::Vector2d& upper) const noexcept {
  if (size_ < 1) {
    lower.setZero();
    upper.setZero();
    return;
  }
  lower = vertex(0);
  upper = vertex(0);
  for (int i = 1; i < size_; ++i) {
    lower = lower.cwiseMin(vertex(i));
    upper = upper.cwiseMax(vertex(i));
  }
}

double SupportPolygon::area() const noexcept {
  double a = 0.0;
  for (int i = 0; i < size_; ++i) {
    const Eigen::Vector2d& p = vertex(i);
    const Eigen::Vector2d& q = vertex((i + 1) % size_);
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * a;
}

Eigen::Vector2d SupportPolygon::centroid() const noexcept {
  if (size_ < 3) return Eigen::Vector2d::Zero();
  // Relative to vertex 0 for accuracy far from the origin.
  const Eigen::Vector2d o = vertex(0);
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  double a2 = 0.0;
  for (int i = 1; i + 1 < size_; ++i) {
    const Eigen::Vector2d p = vertex(i) - o;
    const Eigen::Vector2d q = vertex(i + 1) - o;
    const double w = p.x() * q.y() - q.x() * p.y();
    a2 += w;
    c += w * (p + q) / 3.0;
  }
  return o + c / a2;
}

void footCorners(const FootRectangle& foot, const FootPose& pose, bool left,
                 std::array<Eigen::Vector2d, 4>& corners) noexcept {
  const double hx = 0.5 * foot.length - foot.margin;
  const double hy = 0.5 * foot.width - foot.margin;
  const Eigen::Vector2d centre(foot.centre.x(), left ? foot.centre.y() : -foot.centre.y());
  const double c = std::cos(pose.yaw);
  const double s = std::sin(pose.yaw);
  const std::array<Eigen::Vector2d, 4> local = {Eigen::Vector2d(-hx, -hy), Eigen::Vector2d(hx, -hy),
                                                Eigen::Vector2d(hx, hy), Eigen::Vector2d(-hx, hy)};
  for (size_t i = 0; i < 4; ++i) {
    const Eigen::Vector2d p = centre + local[i];
    corners[i] = pose.position + Eigen::Vector2d(c * p.x() - s * p.y(), s * p.x() + c * p.y());
  }
}

bool makeSupportPolygon(const FootRectangle& foot, const FootPose& left, const FootPose& right, bool left_contact,
                        bool right_contact, SupportPolygon& out) noexcept {
  out.clear();
  if (!(foot.length > 2.0 * foot.margin) || !(foot.width > 2.0 * foot.margin) || !(foot.margin >= 0.0)) return false;
  std::array<Eigen::Vector2d, 8> points;
  int n = 0;
  std::array<Eigen::Vector2d, 4> corners;
  if (left_contact) {
    footCorners(foot, left, true, corners);
    for (const auto& c : corners) points[static_cast<size_t>(n++)] = c;
  }
  if (right_contact) {
    footCorners(foot, right, false, corners);
    for (const auto& c : corners) points[static_cast<size_t>(n++)] = c;
  }
  if (n == 0) return false;
  return out.setConvexHull(points.data(), n);
}

Eigen::Vector2d weightedProjection(const SupportPolygon& polygon, const Eigen::Vector2d& target,
                                   const Eigen::Vector2d& weights) noexcept {
  if (!polygon.valid() || polygon.contains(target)) return target;
  Eigen::Vector2d best = polygon.vertex(0);
  double best_cost = std::numeric_limits<double>::infinity();
  for (int i = 0; i < polygon.size(); ++i) {
    const Eigen::Vector2d& a = polygon.vertex(i);
    const Eigen::Vector2d d = polygon.vertex((i + 1) % polygon.size()) - a;
    // minimise sum_j w_j (a_j + t d_j - target_j)^2 over t in [0, 1]
    const double den = weights.x() * d.x() * d.x() + weights.y() * d.y() * d.y();
    const double num = weights.x() * d.x() * (target.x() - a.x()) + weights.y() * d.y() * (target.y() - a.y());
    const double t = den > 0.0 ? std::clamp(num / den, 0.0, 1.0) : 0.0;
    const Eigen::Vector2d p = a + t * d;
    const Eigen::Vector2d r = p - target;
    const double cost = weights.x() * r.x() * r.x() + weights.y() * r.y() * r.y();
    if (cost < best_cost) {
      best_cost = cost;
      best = p;
    }
  }
  return best;
}

}  // namespace locoman::stabilizer
