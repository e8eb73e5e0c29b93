#pragma once
// Private: the cross-product matrix, [v]x w = v x w.
#include <Eigen/Core>

namespace locoman::model::detail {
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return m;
}
}  // namespace locoman::model::detail
