#pragma once
/// \file
/// \brief The support polygon of the feet in contact: the convex hull of the (rotated) foot rectangles, as
/// unit-normal half-planes n_k' p <= d_k. Fixed capacity, allocation-free, never throws. Units: m, rad.
/// Frame: the world ground plane (x, y).

#include <Eigen/Core>
#include <array>

namespace locoman::stabilizer {

/// \brief The hull of two rectangles has at most 8 vertices.
inline constexpr int kMaxPolygonVertices = 8;

/// \brief The rectangular footprint of a foot in its sole frame (x forward, y left). Metres.
struct FootRectangle {
  double length = 0.195;                                  ///< along the sole's x
  double width = 0.095;                                   ///< along the sole's y
  Eigen::Vector2d centre = Eigen::Vector2d(0.0315, 0.004);  ///< footprint centre in the LEFT sole frame
  double margin = 0.0;  ///< each side is moved inwards by this much (safety margin; < min(length, width) / 2)
};

/// \brief A sole on the ground: position of the sole frame origin and its yaw (rad) in the world.
struct FootPose {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double yaw = 0.0;
};

/// \brief A convex polygon, counter-clockwise, with its edges' outward unit normals and offsets.
class SupportPolygon {
 public:
  /// \brief Sets the polygon to the convex hull of `count` (<= 2 kMaxPolygonVertices) points. Collinear and
  /// duplicated points are dropped. Returns false (and leaves the polygon empty) for non-finite points, more
  /// points than the capacity, or a hull with less than 3 vertices or no area.
  bool setConvexHull(const Eigen::Vector2d* points, int count) noexcept;
  /// \brief Empties the polygon.
  void clear() noexcept { size_ = 0; }

  [[nodiscard]] bool valid() const noexcept { return size_ >= 3; }
  [[nodiscard]] int size() const noexcept { return size_; }
  /// \brief Vertex i (counter-clockwise), m.
  [[nodiscard]] const Eigen::Vector2d& vertex(int i) const noexcept { return vertices_[static_cast<size_t>(i)]; }
  /// \brief Outward unit normal of edge i (from vertex i to vertex i + 1).
  [[nodiscard]] const Eigen::Vector2d& normal(int i) const noexcept { return normals_[static_cast<size_t>(i)]; }
  /// \brief Offset of edge i: the polygon is { p : normal(i)' p <= offset(i) for all i }, m.
  [[nodiscard]] double offset(int i) const noexcept { return offsets_[static_cast<size_t>(i)]; }

  /// \brief max_i (normal(i)' p - offset(i)): negative inside (minus the distance to the nearest edge line),
  /// positive outside. +infinity for an empty polygon. m.
  [[nodiscard]] double maxViolation(const Eigen::Vector2d& p) const noexcept;
  [[nodiscard]] bool contains(const Eigen::Vector2d& p, double tolerance = 0.0) const noexcept {
    return maxViolation(p) <= tolerance;
  }
  /// \brief The axis-aligned bounding box [lower, upper] of the vertices.
  void boundingBox(Eigen::Vector2d& lower, Eigen::Vector2d& upper) const noexcept;
  /// \brief The area centroid, m.
  [[nodiscard]] Eigen::Vector2d centroid() const noexcept;
  /// \brief Area, m^2.
  [[nodiscard]] double area() const noexcept;

 private:
  int size_ = 0;
  std::array<Eigen::Vector2d, kMaxPolygonVertices> vertices_{};
  std::array<Eigen::Vector2d, kMaxPolygonVertices> normals_{};
  std::array<double, kMaxPolygonVertices> offsets_{};
};

/// \brief The four corners of a foot's footprint in the world (counter-clockwise). `left` selects the
/// footprint centre's y sign (the right foot mirrors it).
void footCorners(const FootRectangle& foot, const FootPose& pose, bool left,
                 std::array<Eigen::Vector2d, 4>& corners) noexcept;

/// \brief The support polygon of the feet in contact: the hull of both rectangles in double support, one
/// rectangle in single support. Returns false (polygon cleared) with no contact or invalid data.
bool makeSupportPolygon(const FootRectangle& foot, const FootPose& left, const FootPose& right, bool left_contact,
                        bool right_contact, SupportPolygon& out) noexcept;

/// \brief The minimiser of sum_i w_i (p_i - target_i)^2 (w_i > 0) over the polygon: the target when inside,
/// else the best point of the boundary (exact: each edge is a 1-D quadratic on a segment). Allocation-free.
/// Returns the target unchanged for an empty polygon.
[[nodiscard]] Eigen::Vector2d weightedProjection(const SupportPolygon& polygon, const Eigen::Vector2d& target,
                                                 const Eigen::Vector2d& weights) noexcept;

}  // namespace locoman::stabilizer
