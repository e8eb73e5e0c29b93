#include "locoman/calibration/mvn_skeleton.hpp"

#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <limits>
#include <cmath>
#include <stdexcept>

#include "locoman/calibration/segment_lengths.hpp"

namespace locoman::calibration {
namespace {

using mocap::Segment;

Eigen::Matrix3d projectToRotation(const Eigen::Matrix3d& S) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

Eigen::Matrix3d euler(const Eigen::Vector3d& sign, const Eigen::Vector3d& theta) {
  return (Eigen::AngleAxisd(sign.z() * theta.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(sign.x() * theta.x(), Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(sign.y() * theta.y(), Eigen::Vector3d::UnitY()))
      .toRotationMatrix();
}

double angleOf(const Eigen::Matrix3d& R) {
  return std::acos(std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0));
}

bool usable(const mocap::HumanSample& s) {
  if (!s.has_segment_poses || !s.has_joint_angles) return false;
  for (const auto& q : s.segment_orientation) {
    if (!q.coeffs().allFinite()) return false;
  }
  for (const auto& a : s.joint_angles) {
    if (!a.allFinite()) return false;
  }
  return true;
}

struct Fit {
  Eigen::Matrix3d Ap, Ac;
  double cost;
};

Eigen::Matrix3d skew(const Eigen::Vector3d& w) {
  Eigen::Matrix3d S;
  S << 0.0, -w.z(), w.y(), w.z(), 0.0, -w.x(), -w.y(), w.x(), 0.0;
  return S;
}

double fitCost(const std::vector<Eigen::Matrix3d>& R, const std::vector<Eigen::Matrix3d>& E, const Eigen::Matrix3d& Ap,
               const Eigen::Matrix3d& Ac) {
  double c = 0.0;
  for (size_t k = 0; k < R.size(); ++k) c += (R[k] - Ap * E[k] * Ac.transpose()).squaredNorm();
  return c;
}

// Levenberg-Marquardt on min sum |R_k - Ap E_k Ac^T|_F^2 over Ap <- Ap exp(dp), Ac <- Ac exp(dc):
// d(Ap E Ac^T)/d dp_i = Ap [e_i] E Ac^T, d/d dc_i = Ap E [e_i] Ac^T (with [e_i]^T = -[e_i]).
Fit refine(const std::vector<Eigen::Matrix3d>& R, const std::vector<Eigen::Matrix3d>& E, Eigen::Matrix3d Ap,
           Eigen::Matrix3d Ac, int iterations) {
  double cost = fitCost(R, E, Ap, Ac);
  double lambda = 1e-3;
  std::array<Eigen::Matrix3d, 3> G;
  for (int i = 0; i < 3; ++i) G[static_cast<size_t>(i)] = skew(Eigen::Vector3d::Unit(i));
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t k = 0; k < R.size(); ++k) {
      const Eigen::Matrix3d M = Ap * E[k] * Ac.transpose();
      const Eigen::Matrix3d r = R[k] - M;
      Eigen::Matrix<double, 9, 6> J;
      for (int i = 0; i < 3; ++i) {
        const Eigen::Matrix3d dp = Ap * G[static_cast<size_t>(i)] * E[k] * Ac.transpose();
        const Eigen::Matrix3d dc = Ap * E[k] * G[static_cast<size_t>(i)] * Ac.transpose();
        J.col(i) = -Eigen::Map<const Eigen::Matrix<double, 9, 1>>(dp.data());
        J.col(3 + i) = -Eigen::Map<const Eigen::Matrix<double, 9, 1>>(dc.data());
      }
      H += J.transpose() * J;
      g += J.transpose() * Eigen::Map<const Eigen::Matrix<double, 9, 1>>(r.data());
    }
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> A = H;
      A.diagonal() *= 1.0 + lambda;
      const Eigen::Matrix<double, 6, 1> d = -A.ldlt().solve(g);
      const Eigen::Vector3d dp = d.head<3>(), dc = d.tail<3>();
      const Eigen::Matrix3d Ap2 = Ap * Eigen::AngleAxisd(dp.norm(), dp.norm() > 0 ? dp.normalized() : Eigen::Vector3d::UnitX()).toRotationMatrix();
      const Eigen::Matrix3d Ac2 = Ac * Eigen::AngleAxisd(dc.norm(), dc.norm() > 0 ? dc.normalized() : Eigen::Vector3d::UnitX()).toRotationMatrix();
      const double c2 = fitCost(R, E, Ap2, Ac2);
      if (c2 < cost) {
        const double gain = cost - c2;
        Ap = Ap2;
        Ac = Ac2;
        cost = c2;
        lambda = std::max(1e-9, lambda * 0.3);
        improved = true;
        if (gain <= 1e-13 * (1.0 + cost)) return {Ap, Ac, cost};
      } else {
        lambda *= 10.0;
      }
    }
    if (!improved) break;
  }
  return {Ap, Ac, cost};
}

// The 24 rotations of the cube (the starts of the fit).
std::vector<Eigen::Matrix3d> cubeRotations() {
  std::vector<Eigen::Matrix3d> out;
  for (int a = 0; a < 3; ++a) {
    for (const double sa : {1.0, -1.0}) {
      for (int b = 0; b < 3; ++b) {
        if (b == a) continue;
        for (const double sb : {1.0, -1.0}) {
          Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
          M.col(0) = sa * Eigen::Vector3d::Unit(a);
          M.col(1) = sb * Eigen::Vector3d::Unit(b);
          M.col(2) = M.col(0).cross(M.col(1));
          out.push_back(M);
        }
      }
    }
  }
  return out;
}

}  // namespace

Eigen::Matrix3d MvnSkeleton::jointRotation(int j, const Eigen::Vector3d& theta) const {
  return euler(joints[static_cast<size_t>(j)].sign, theta);
}

void MvnSkeleton::forward(const Eigen::Vector3d& world_p_pelvis, const Eigen::Quaterniond& world_Q_pelvis,
                          const std::array<Eigen::Vector3d, mocap::kNumJoints>& theta, mocap::HumanSample& out) const {
  std::array<Eigen::Matrix3d, mocap::kNumSegments> R{};
  const size_t pelvis = static_cast<size_t>(Segment::kPelvis);
  R[pelvis] = world_Q_pelvis.normalized().toRotationMatrix();
  out.segment_position[pelvis] = world_p_pelvis;
  // kJointSegments is in topological order: every parent comes before its children.
  for (int j = 0; j < mocap::kNumJoints; ++j) {
    const auto& js = mocap::kJointSegments[static_cast<size_t>(j)];
    const auto p = static_cast<size_t>(js.parent);
    const auto c = static_cast<size_t>(js.child);
    const MvnJointModel& m = joints[static_cast<size_t>(j)];
    R[c] = R[p] * m.A_parent * euler(m.sign, theta[static_cast<size_t>(j)]) * m.A_child.transpose();
    out.segment_position[c] = out.segment_position[p] + R[p] * m.offset;
  }
  for (size_t s = 0; s < R.size(); ++s) out.segment_orientation[s] = Eigen::Quaterniond(R[s]).normalized();
  out.joint_angles = theta;
  out.has_joint_angles = true;
  out.has_segment_poses = true;
}

MvnSkeleton MvnSkeleton::scaled(double k) const {
  MvnSkeleton s = *this;
  for (auto& j : s.joints) j.offset *= k;
  s.ankle_height *= k;
  s.height *= k;
  return s;
}

MvnSkeleton fitMvnSkeleton(const std::vector<mocap::HumanSample>& samples, int max_frames) {
  std::vector<size_t> valid;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (usable(samples[i])) valid.push_back(i);
  }
  if (valid.size() < 20) {
    throw std::invalid_argument("MVN skeleton fit: " + std::to_string(valid.size()) +
                                " samples have both joint angles and segment poses; expected at least 20");
  }
  std::vector<mocap::HumanSample> picked;
  const size_t n = std::min(valid.size(), static_cast<size_t>(std::max(20, max_frames)));
  for (size_t k = 0; k < n; ++k) picked.push_back(samples[valid[(k * (valid.size() - 1)) / (n - 1)]]);

  MvnSkeleton sk;
  SegmentLengthSettings hs;
  hs.symmetry_sigma = 0.0;
  const SegmentLengths lengths = estimateSegmentLengths(picked, hs);
  for (int j = 0; j < mocap::kNumJoints; ++j) sk.joints[static_cast<size_t>(j)].offset = lengths.joints[static_cast<size_t>(j)].offset;
  sk.ankle_height = 0.5 * (lengths.ankle_height_left + lengths.ankle_height_right);
  sk.height = picked.front().segment_position[static_cast<size_t>(Segment::kHead)].z() / 0.87;

  for (int j = 0; j < mocap::kNumJoints; ++j) {
    const auto& js = mocap::kJointSegments[static_cast<size_t>(j)];
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::Vector3d> th;
    for (const auto& s : picked) {
      R.push_back(s.segment_orientation[static_cast<size_t>(js.parent)].toRotationMatrix().transpose() *
                  s.segment_orientation[static_cast<size_t>(js.child)].toRotationMatrix());
      th.push_back(s.joint_angles[static_cast<size_t>(j)]);
    }
    Fit best{Eigen::Matrix3d::Identity(), Eigen::Matrix3d::Identity(), std::numeric_limits<double>::infinity()};
    Eigen::Vector3d best_sign = Eigen::Vector3d::Ones();
    for (const double sg : {1.0, -1.0}) {
      const Eigen::Vector3d sign = Eigen::Vector3d::Constant(sg);
      std::vector<Eigen::Matrix3d> E;
      for (const auto& t : th) E.push_back(euler(sign, t));
      for (const Eigen::Matrix3d& Ac0 : cubeRotations()) {
        // The best Ap for this Ac (orthogonal Procrustes), then a few LM steps; the best start is refined on.
        Eigen::Matrix3d S = Eigen::Matrix3d::Zero();
        for (size_t k = 0; k < R.size(); ++k) S += R[k] * (E[k] * Ac0.transpose()).transpose();
        const Fit f = refine(R, E, projectToRotation(S), Ac0, 8);
        if (f.cost < best.cost) {
          best = f;
          best_sign = sign;
        }
      }
    }
    {
      std::vector<Eigen::Matrix3d> E;
      for (const auto& t : th) E.push_back(euler(best_sign, t));
      best = refine(R, E, best.Ap, best.Ac, 100);
    }
    MvnJointModel& m = sk.joints[static_cast<size_t>(j)];
    m.A_parent = best.Ap;
    m.A_child = best.Ac;
    m.sign = best_sign;
  }
  for (int j = 0; j < mocap::kNumJoints; ++j) sk.joints[static_cast<size_t>(j)].fit_rms = jointModelError(sk, j, picked);
  return sk;
}

double jointModelError(const MvnSkeleton& skeleton, int joint, const std::vector<mocap::HumanSample>& samples) {
  const auto& js = mocap::kJointSegments[static_cast<size_t>(joint)];
  const MvnJointModel& m = skeleton.joints[static_cast<size_t>(joint)];
  double sq = 0.0;
  int n = 0;
  for (const auto& s : samples) {
    if (!usable(s)) continue;
    const Eigen::Matrix3d R = s.segment_orientation[static_cast<size_t>(js.parent)].toRotationMatrix().transpose() *
                              s.segment_orientation[static_cast<size_t>(js.child)].toRotationMatrix();
    const Eigen::Matrix3d M = m.A_parent * euler(m.sign, s.joint_angles[static_cast<size_t>(joint)]) * m.A_child.transpose();
    const double a = angleOf(M.transpose() * R);
    sq += a * a;
    ++n;
  }
  return n > 0 ? std::sqrt(sq / n) : 0.0;
}

}  // namespace locoman::calibration
