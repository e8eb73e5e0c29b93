#include "locoman/estimation/estimator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace locoman::estimation {
namespace {

// Error-state block offsets.
constexpr int R = 0, V = 3, PHI = 6, PL = 9, BF = 15, BW = 18;
constexpr int footBlock(int side) { return PL + 3 * side; }

Eigen::Matrix3d skew(const Eigen::Vector3d& a) noexcept {
  Eigen::Matrix3d S;
  S << 0.0, -a.z(), a.y(), a.z(), 0.0, -a.x(), -a.y(), a.x(), 0.0;
  return S;
}

Eigen::Matrix3d expSO3(const Eigen::Vector3d& w) noexcept {
  const double a = w.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("estimator: " + what);
}

}  // namespace

void EstimatorSettings::validate() const {
  auto pos = [](double x, const char* name) {
    require(std::isfinite(x) && x > 0.0, std::string(name) + " must be positive, got " + std::to_string(x));
  };
  pos(accel_noise, "accel_noise");
  pos(gyro_noise, "gyro_noise");
  pos(accel_bias_walk, "accel_bias_walk");
  pos(gyro_bias_walk, "gyro_bias_walk");
  pos(foot_slip, "foot_slip");
  pos(kinematics_noise, "kinematics_noise");
  pos(innovation_gate, "innovation_gate");
  pos(init_position, "init_position");
  pos(init_velocity, "init_velocity");
  pos(init_orientation, "init_orientation");
  pos(init_accel_bias, "init_accel_bias");
  pos(init_gyro_bias, "init_gyro_bias");
  pos(max_position_sigma, "max_position_sigma");
  pos(max_imu_rate, "max_imu_rate");
  pos(max_imu_acceleration, "max_imu_acceleration");
  pos(gravity, "gravity");
  require(std::isfinite(contact_on) && std::isfinite(contact_off) && contact_off >= 0.0 && contact_off <= contact_on,
          "contact thresholds must satisfy 0 <= contact_off <= contact_on, got contact_off " +
              std::to_string(contact_off) + " N, contact_on " + std::to_string(contact_on) + " N");
  require(!left_sole.empty() && !right_sole.empty(), "left_sole and right_sole frames must be named");
}

FloatingBaseEstimator::FloatingBaseEstimator(const model::RobotModel& model, const EstimatorSettings& settings)
    : model_(model), s_(settings), kin_(model.createData()), kin_now_(model.createData()) {
  s_.validate();
  sole_[0] = model.frameId(s_.left_sole);
  sole_[1] = model.frameId(s_.right_sole);
  q_kin_ = Eigen::VectorXd::Zero(model.nq());
  q_kin_[6] = 1.0;
  v_kin_ = Eigen::VectorXd::Zero(model.nv());
  q_ = Eigen::VectorXd::Zero(model.nq());
  q_[6] = 1.0;
  v_ = Eigen::VectorXd::Zero(model.nv());
  q_now_ = q_;
  v_now_ = v_;
  q_kin_now_ = q_kin_;
  initCovariance();
}

void FloatingBaseEstimator::initCovariance() noexcept {
  P_.setZero();
  auto block = [&](int i, double sigma) { P_.block<3, 3>(i, i) = sigma * sigma * Eigen::Matrix3d::Identity(); };
  block(R, s_.init_position);
  block(V, s_.init_velocity);
  block(PHI, s_.init_orientation);
  block(BF, s_.init_accel_bias);
  block(BW, s_.init_gyro_bias);
  // The feet at the kinematics of the base: first-order transform of (r, phi), plus the kinematics' noise.
  for (int side = 0; side < 2; ++side) {
    const int f = footBlock(side);
    P_.block<3, 3>(f, f) = P_.block<3, 3>(R, R) +
                           s_.kinematics_noise * s_.kinematics_noise * Eigen::Matrix3d::Identity();
    P_.block<3, 3>(f, R) = P_.block<3, 3>(R, R);
    P_.block<3, 3>(R, f) = P_.block<3, 3>(R, R);
  }
}

void FloatingBaseEstimator::reset(const Eigen::Ref<const Eigen::VectorXd>& q,
                                  const Eigen::Ref<const Eigen::VectorXd>& v) noexcept {
  if (q.size() != model_.nq() || v.size() != model_.nv() || !q.allFinite() || !v.allFinite()) return;
  r_ = q.head<3>();
  C_ = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).normalized().toRotationMatrix();
  vel_ = v.head<3>();
  omega_ = C_.transpose() * v.segment<3>(3);
  bf_.setZero();
  bw_.setZero();
  q_kin_.tail(model_.nj()) = q.tail(model_.nj());
  kin_.update(model_, q_kin_, v_kin_);
  for (int side = 0; side < 2; ++side) {
    p_[side] = r_ + C_ * kin_.framePose(model_, sole_[side]).translation();
    contact_[side] = true;
  }
  initCovariance();
  good_ = Saved{r_, vel_, {p_[0], p_[1]}, bf_, bw_, C_};
  started_ = false;
  last_t_ = 0.0;
  q_ = q;
  v_ = v;
  q_now_ = q;
  v_now_ = v;
  com_.setZero();
  com_velocity_.setZero();
  q_kin_.tail(model_.nj()) = q.tail(model_.nj());
  v_kin_.tail(model_.nj()) = v.tail(model_.nj());
  kin_.update(model_, q_kin_, v_kin_);
  const Eigen::Vector3d c_b = kin_.com();
  com_ = r_ + C_ * c_b;
  com_velocity_ = vel_ + (C_ * omega_).cross(C_ * c_b) + C_ * kin_.comVelocity();
}

void FloatingBaseEstimator::predict(const Eigen::Vector3d& f, const Eigen::Vector3d& w, double dt) noexcept {
  const Eigen::Vector3d g(0.0, 0.0, -s_.gravity);
  const Eigen::Vector3d a = C_ * f + g;
  // Jacobian of the error state (first order).
  Cov F = Cov::Identity();
  const Eigen::Matrix3d Cf = C_ * skew(f);
  F.block<3, 3>(R, V) = dt * Eigen::Matrix3d::Identity();
  F.block<3, 3>(R, PHI) = -0.5 * dt * dt * Cf;
  F.block<3, 3>(R, BF) = -0.5 * dt * dt * C_;
  F.block<3, 3>(V, PHI) = -dt * Cf;
  F.block<3, 3>(V, BF) = -dt * C_;
  const Eigen::Matrix3d dR = expSO3(w * dt);
  F.block<3, 3>(PHI, PHI) = dR.transpose();
  F.block<3, 3>(PHI, BW) = -dt * Eigen::Matrix3d::Identity();
  // State.
  accel_ = a;
  r_ += vel_ * dt + 0.5 * dt * dt * a;
  vel_ += a * dt;
  C_ = C_ * dR;
  // Orthonormalise (a unit quaternion's matrix).
  C_ = Eigen::Quaterniond(C_).normalized().toRotationMatrix();
  // Covariance.
  Cov next = F * P_.selfadjointView<Eigen::Upper>() * F.transpose();
  const double qa = s_.accel_noise * s_.accel_noise * dt, qw = s_.gyro_noise * s_.gyro_noise * dt;
  for (int k = 0; k < 3; ++k) {
    next(R + k, R + k) += qa * dt * dt / 3.0;
    next(V + k, V + k) += qa;
    next(PHI + k, PHI + k) += qw;
    next(BF + k, BF + k) += s_.accel_bias_walk * s_.accel_bias_walk * dt;
    next(BW + k, BW + k) += s_.gyro_bias_walk * s_.gyro_bias_walk * dt;
    for (int side = 0; side < 2; ++side) {
      if (contact_[side]) next(footBlock(side) + k, footBlock(side) + k) += s_.foot_slip * s_.foot_slip * dt;
    }
  }
  P_ = 0.5 * (next + next.transpose());
}

void FloatingBaseEstimator::anchor(int side, const Eigen::Vector3d& s) noexcept {
  // p = r + C s: dp = dr - C [s]x dphi + C ds.
  const int f = footBlock(side);
  p_[side] = r_ + C_ * s;
  Eigen::Matrix<double, 3, kN> G = Eigen::Matrix<double, 3, kN>::Zero();
  G.block<3, 3>(0, R) = Eigen::Matrix3d::Identity();
  G.block<3, 3>(0, PHI) = -C_ * skew(s);
  // Rows of the new foot: G P (the foot's own old columns do not enter: G has zeros there).
  const Eigen::Matrix<double, 3, kN> row = G * P_;
  const Eigen::Matrix3d pp =
      row * G.transpose() + s_.kinematics_noise * s_.kinematics_noise * Eigen::Matrix3d::Identity();
  P_.block<3, kN>(f, 0) = row;
  P_.block<kN, 3>(0, f) = row.transpose();
  P_.block<3, 3>(f, f) = pp;
}

bool FloatingBaseEstimator::update(int side, const Eigen::Vector3d& s) noexcept {
  const int f = footBlock(side);
  const Eigen::Vector3d s_hat = C_.transpose() * (p_[side] - r_);
  const Eigen::Vector3d y = s - s_hat;
  Eigen::Matrix<double, 3, kN> H = Eigen::Matrix<double, 3, kN>::Zero();
  H.block<3, 3>(0, R) = -C_.transpose();
  H.block<3, 3>(0, PHI) = skew(s_hat);
  H.block<3, 3>(0, f) = C_.transpose();
  const Eigen::Matrix<double, kN, 3> PHt = P_ * H.transpose();
  Eigen::Matrix3d S = H * PHt;
  S.diagonal().array() += s_.kinematics_noise * s_.kinematics_noise;
  const Eigen::LLT<Eigen::Matrix3d> llt(S);
  if (llt.info() != Eigen::Success) {
    ++rejected_;
    return false;
  }
  const Eigen::Vector3d Sy = llt.solve(y);
  if (!(y.dot(Sy) < s_.innovation_gate)) {
    ++rejected_;
    return false;
  }
  const Eigen::Matrix<double, kN, 3> K = llt.solve(PHt.transpose()).transpose();
  const Eigen::Matrix<double, kN, 1> dx = K * y;
  r_ += dx.segment<3>(R);
  vel_ += dx.segment<3>(V);
  C_ = C_ * expSO3(dx.segment<3>(PHI));
  p_[0] += dx.segment<3>(PL);
  p_[1] += dx.segment<3>(PL + 3);
  bf_ += dx.segment<3>(BF);
  bw_ += dx.segment<3>(BW);
  Cov next = P_ - K * PHt.transpose();
  P_ = 0.5 * (next + next.transpose());
  return true;
}

void FloatingBaseEstimator::outputs(const EncoderSample& enc) noexcept {
  const int nj = model_.nj();
  q_.head<3>() = r_;
  const Eigen::Quaterniond Q(C_);
  q_[3] = Q.x();
  q_[4] = Q.y();
  q_[5] = Q.z();
  q_[6] = Q.w();
  q_.tail(nj) = enc.q;
  v_.head<3>() = vel_;
  v_.segment<3>(3) = C_ * omega_;
  v_.tail(nj) = enc.qdot;
  // kin_ holds the base-frame kinematics of the encoders (update() in step()).
  const Eigen::Vector3d c_b = kin_.com();
  com_ = r_ + C_ * c_b;
  com_velocity_ = vel_ + (C_ * omega_).cross(C_ * c_b) + C_ * kin_.comVelocity();
}

void FloatingBaseEstimator::detectContacts(const WrenchSample& ft) noexcept {
  // Contacts from the measured normal forces, with hysteresis.
  for (int side = 0; side < 2; ++side) {
    const double fz = ft.sole_wrench[side][2];
    if (!std::isfinite(fz)) continue;  // hold the last decision
    if (contact_[side] && fz < s_.contact_off) contact_[side] = false;
    else if (!contact_[side] && fz > s_.contact_on) contact_[side] = true;
  }
}

void FloatingBaseEstimator::propagate(const EncoderSample& enc) noexcept {
  const int nj = model_.nj();
  q_now_ = q_;
  v_now_ = v_;
  if (enc.q.size() != nj || enc.qdot.size() != nj || !enc.q.allFinite() || !enc.qdot.allFinite() ||
      !std::isfinite(enc.t)) {
    return;
  }
  // The gap, bounded: an encoder sample older than the filter's state (or one far newer) is not extrapolated.
  const double gap = started_ ? std::clamp(enc.t - last_t_, 0.0, 0.05) : 0.0;
  const Eigen::Matrix3d C = C_ * expSO3(omega_ * gap);
  // The velocity carried by the last prediction's acceleration (the IMU's own forward prediction).
  q_kin_now_.tail(nj) = enc.q;
  kin_now_.update(model_, q_kin_now_, v_kin_);
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  int n = 0;
  for (int side = 0; side < 2; ++side) {
    if (!contact_[side] || !s_.use_kinematics) continue;
    r += p_[side] - C * kin_now_.framePose(model_, sole_[side]).translation();
    ++n;
  }
  r = n > 0 ? Eigen::Vector3d(r / n) : Eigen::Vector3d(r_ + vel_ * gap);
  if (!r.allFinite() || !C.allFinite()) return;
  q_now_.head<3>() = r;
  const Eigen::Quaterniond Q(C);
  q_now_[3] = Q.x();
  q_now_[4] = Q.y();
  q_now_[5] = Q.z();
  q_now_[6] = Q.w();
  q_now_.tail(nj) = enc.q;
  v_now_.segment<3>(3) = C * omega_;
  v_now_.head<3>() = vel_ + accel_ * gap;
  v_now_.tail(nj) = enc.qdot;
}

EstimatorStatus FloatingBaseEstimator::step(const ImuSample& imu, const EncoderSample& enc,
                                            const WrenchSample& ft) noexcept {
  ++steps_;
  EstimatorStatus status = EstimatorStatus::kOk;
  const int nj = model_.nj();
  const bool enc_ok = enc.q.size() == nj && enc.qdot.size() == nj && enc.q.allFinite() && enc.qdot.allFinite();
  detectContacts(ft);
  // Prediction.
  const bool imu_ok = std::isfinite(imu.t) && imu.angular_velocity.allFinite() &&
                      imu.linear_acceleration.allFinite() && imu.angular_velocity.norm() < s_.max_imu_rate &&
                      imu.linear_acceleration.norm() < s_.max_imu_acceleration;
  if (imu_ok) {
    const double dt = started_ ? imu.t - last_t_ : 0.0;
    omega_ = imu.angular_velocity - bw_;
    if (dt > 0.0 && dt < 0.1) predict(imu.linear_acceleration - bf_, omega_, dt);
    last_t_ = imu.t;
    started_ = true;
  } else {
    status = EstimatorStatus::kImuRejected;
  }
  // Kinematics of the encoders in the base frame.
  if (enc_ok) {
    q_kin_.tail(nj) = enc.q;
    v_kin_.tail(nj) = enc.qdot;
    kin_.update(model_, q_kin_, v_kin_);
    for (int side = 0; side < 2; ++side) {
      const Eigen::Vector3d s = kin_.framePose(model_, sole_[side]).translation();
      if (!contact_[side] || !s_.use_kinematics) {
        anchor(side, s);
      } else {
        update(side, s);
      }
    }
  } else if (status == EstimatorStatus::kOk) {
    status = EstimatorStatus::kEncodersRejected;
  }
  // Divergence check and fallback.
  const double pos_var = P_.block<3, 3>(R, R).trace();
  const bool finite = r_.allFinite() && vel_.allFinite() && C_.allFinite() && p_[0].allFinite() &&
                      p_[1].allFinite() && bf_.allFinite() && bw_.allFinite() && P_.allFinite();
  if (!finite || !(pos_var < s_.max_position_sigma * s_.max_position_sigma)) {
    r_ = good_.r;
    vel_ = good_.v;
    C_ = good_.C;
    p_[0] = good_.p[0];
    p_[1] = good_.p[1];
    bf_ = good_.bf;
    bw_ = good_.bw;
    if (!omega_.allFinite()) omega_.setZero();
    initCovariance();
    ++resets_;
    status = EstimatorStatus::kReset;
  } else {
    good_ = Saved{r_, vel_, {p_[0], p_[1]}, bf_, bw_, C_};
  }
  if (enc_ok) outputs(enc);
  return status;
}

}  // namespace locoman::estimation
