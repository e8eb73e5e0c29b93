#include "locoman/trajectory/spline.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace locoman::trajectory {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

constexpr double kMaxChartAngle = 2.5;  // rad

}  // namespace

void CubicSpline::fit(double t0, double h, const Eigen::MatrixXd& values) {
  const Eigen::Index K = values.cols();
  if (K < 2) throw std::invalid_argument("CubicSpline: needs at least 2 knots, got " + std::to_string(K));
  if (!(h > 0.0) || !std::isfinite(h) || !std::isfinite(t0)) throw std::invalid_argument("CubicSpline: bad knot times");
  if (!values.allFinite()) throw std::invalid_argument("CubicSpline: values are not finite");
  t0_ = t0;
  h_ = h;
  y_ = values;
  m_.setZero(values.rows(), K);
  // Clamped (zero end slopes) spline: tridiagonal system in the knot second derivatives M, solved by the Thomas
  // algorithm (diagonally dominant): [2 1; 1 4 1; ...; 1 2] M = rhs.
  const double s = 6.0 / (h * h);
  Eigen::MatrixXd rhs(values.rows(), K);
  rhs.col(0) = s * (values.col(1) - values.col(0));
  rhs.col(K - 1) = -s * (values.col(K - 1) - values.col(K - 2));
  for (Eigen::Index k = 1; k + 1 < K; ++k) rhs.col(k) = s * (values.col(k + 1) - 2.0 * values.col(k) + values.col(k - 1));
  std::vector<double> diag(static_cast<size_t>(K), 4.0), cprime(static_cast<size_t>(K), 0.0);
  diag.front() = 2.0;
  diag.back() = 2.0;
  // Forward sweep (sub- and super-diagonals are 1).
  cprime[0] = 1.0 / diag[0];
  Eigen::MatrixXd d = rhs;
  d.col(0) /= diag[0];
  for (Eigen::Index k = 1; k < K; ++k) {
    const double denom = diag[static_cast<size_t>(k)] - cprime[static_cast<size_t>(k - 1)];
    cprime[static_cast<size_t>(k)] = 1.0 / denom;
    d.col(k) = (rhs.col(k) - d.col(k - 1)) / denom;
  }
  m_.col(K - 1) = d.col(K - 1);
  for (Eigen::Index k = K - 2; k >= 0; --k) m_.col(k) = d.col(k) - cprime[static_cast<size_t>(k)] * m_.col(k + 1);
}

void CubicSpline::evaluate(double t, Eigen::Ref<Eigen::VectorXd> value, Eigen::VectorXd* d1,
                           Eigen::VectorXd* d2) const noexcept {
  const Eigen::Index K = y_.cols();
  const double u = std::clamp((t - t0_) / h_, 0.0, static_cast<double>(K - 1));
  const Eigen::Index k = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), K - 2);
  const double B = u - static_cast<double>(k);
  const double A = 1.0 - B;
  const double h2 = h_ * h_ / 6.0;
  value.noalias() = A * y_.col(k) + B * y_.col(k + 1) + ((A * A * A - A) * h2) * m_.col(k) +
                    ((B * B * B - B) * h2) * m_.col(k + 1);
  if (d1 != nullptr) {
    d1->noalias() = (y_.col(k + 1) - y_.col(k)) / h_ - ((3.0 * A * A - 1.0) * h_ / 6.0) * m_.col(k) +
                    ((3.0 * B * B - 1.0) * h_ / 6.0) * m_.col(k + 1);
  }
  if (d2 != nullptr) d2->noalias() = A * m_.col(k) + B * m_.col(k + 1);
}

Eigen::Matrix3d leftJacobianSO3(const Eigen::Vector3d& r) noexcept {
  const double th = r.norm();
  const Eigen::Matrix3d K = skew(r);
  if (th < 1e-6) return Eigen::Matrix3d::Identity() + 0.5 * K + K * K / 6.0;
  return Eigen::Matrix3d::Identity() + (1.0 - std::cos(th)) / (th * th) * K + (th - std::sin(th)) / (th * th * th) * K * K;
}

Eigen::Vector3d logSO3(const Eigen::Matrix3d& R) noexcept {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d expSO3(const Eigen::Vector3d& r) noexcept {
  const double th = r.norm();
  if (th < 1e-12) return Eigen::Matrix3d::Identity() + skew(r);
  return Eigen::AngleAxisd(th, r / th).toRotationMatrix();
}

void PoseSpline::fit(double t0, double h, const Eigen::MatrixXd& poses) {
  if (poses.rows() != 7) throw std::invalid_argument("PoseSpline: poses must have 7 rows");
  const Eigen::Index K = poses.cols();
  if (K < 2) throw std::invalid_argument("PoseSpline: needs at least 2 knots");
  Eigen::MatrixXd ch(6, K);
  R0_ = Eigen::Quaterniond(poses(6, 0), poses(3, 0), poses(4, 0), poses(5, 0)).normalized().toRotationMatrix();
  for (Eigen::Index k = 0; k < K; ++k) {
    const Eigen::Matrix3d R =
        Eigen::Quaterniond(poses(6, k), poses(3, k), poses(4, k), poses(5, k)).normalized().toRotationMatrix();
    ch.col(k).head<3>() = poses.col(k).head<3>();
    ch.col(k).tail<3>() = logSO3(R * R0_.transpose());
    if (ch.col(k).tail<3>().norm() > kMaxChartAngle) {
      throw std::invalid_argument("PoseSpline: the orientation at knot " + std::to_string(k) + " turns by more than " +
                                  std::to_string(kMaxChartAngle) + " rad from the first knot");
    }
  }
  spline_.fit(t0, h, ch);
  y_.resize(6);
  d1_.resize(6);
}

void PoseSpline::evaluate(double t, Eigen::Isometry3d& pose, Eigen::Vector3d& linear_velocity,
                          Eigen::Vector3d& angular_velocity) const noexcept {
  spline_.evaluate(t, y_, &d1_);
  const Eigen::Vector3d r = y_.tail<3>();
  pose.setIdentity();
  pose.linear() = expSO3(r) * R0_;
  pose.translation() = y_.head<3>();
  linear_velocity = d1_.head<3>();
  angular_velocity = leftJacobianSO3(r) * d1_.tail<3>();
}

void ConfigurationSpline::fit(double t0, double h, const Eigen::MatrixXd& q) {
  if (q.rows() < 7) throw std::invalid_argument("ConfigurationSpline: q needs at least 7 rows");
  const Eigen::Index K = q.cols();
  if (K < 2) throw std::invalid_argument("ConfigurationSpline: needs at least 2 knots");
  nj_ = static_cast<int>(q.rows()) - 7;
  Eigen::MatrixXd ch(6 + nj_, K);
  R0_ = Eigen::Quaterniond(q(6, 0), q(3, 0), q(4, 0), q(5, 0)).normalized().toRotationMatrix();
  for (Eigen::Index k = 0; k < K; ++k) {
    const Eigen::Matrix3d R = Eigen::Quaterniond(q(6, k), q(3, k), q(4, k), q(5, k)).normalized().toRotationMatrix();
    ch.col(k).head<3>() = q.col(k).head<3>();
    ch.col(k).segment<3>(3) = logSO3(R * R0_.transpose());
    if (ch.col(k).segment<3>(3).norm() > kMaxChartAngle) {
      throw std::invalid_argument("ConfigurationSpline: the base orientation at knot " + std::to_string(k) +
                                  " turns by more than " + std::to_string(kMaxChartAngle) + " rad from the first knot");
    }
    ch.col(k).tail(nj_) = q.col(k).tail(nj_);
  }
  spline_.fit(t0, h, ch);
  y_.resize(6 + nj_);
  d1_.resize(6 + nj_);
  d2_.resize(6 + nj_);
}

void ConfigurationSpline::evaluate(double t, Eigen::Ref<Eigen::VectorXd> q, Eigen::Ref<Eigen::VectorXd> v,
                                   Eigen::VectorXd* joint_acceleration) const noexcept {
  spline_.evaluate(t, y_, &d1_, joint_acceleration != nullptr ? &d2_ : nullptr);
  const Eigen::Vector3d r = y_.segment<3>(3);
  q.head<3>() = y_.head<3>();
  q.segment<4>(3) = Eigen::Quaterniond(expSO3(r) * R0_).coeffs();
  q.tail(nj_) = y_.tail(nj_);
  v.head<3>() = d1_.head<3>();
  v.segment<3>(3) = leftJacobianSO3(r) * d1_.segment<3>(3);
  v.tail(nj_) = d1_.tail(nj_);
  if (joint_acceleration != nullptr) *joint_acceleration = d2_.tail(nj_);
}

}  // namespace locoman::trajectory
