#pragma once
/// \file
/// \brief Floating-base state estimation from proprioception: the extended Kalman filter of Bloesch et al., "State
/// Estimation for Legged Robots: Consistent Fusion of Leg Kinematics and IMU" (RSS 2012), for a biped with flat feet.
///
/// State: the base position r and velocity v (world), its orientation C = world_R_base, the world positions p_L,
/// p_R of the two sole frames' origins, and the IMU's accelerometer and gyroscope biases b_f, b_w (IMU frame, which
/// is the base frame). Error state (21): [dr, dv, dphi, dp_L, dp_R, db_f, db_w] with C = C_hat Exp(dphi) (the
/// rotation error in the base frame).
/// - Prediction, at each IMU sample (period dt): f = f_meas - b_f, w = w_meas - b_w;
///   r += v dt + (C f + g) dt^2 / 2, v += (C f + g) dt, C = C Exp(w dt); biases and stance feet constant (random
///   walks); the Jacobian F and the noise Q of the first-order discretisation (Bloesch's eq. 31-34 to first order).
/// - Measurement, per foot in contact: s = C^T (p - r) + n, s from the encoders' forward kinematics (the sole in the
///   base frame), H = [-C^T, 0, [s_hat]x, C^T (that foot), 0, 0]; a chi-square gate on the innovation.
/// - A foot not in contact is re-anchored to the kinematics every step (p = r + C s, its covariance and
///   cross-covariances the first-order transform of (r, phi)'s plus the kinematics' noise): its last anchor becomes
///   the stance point at touch-down, correlated with the base as it should be.
/// - Contacts: from the F/T sensors' normal force in the sole frame with hysteresis (on above contact_on, off below
///   contact_off).
/// The CoM and its velocity follow from the estimate and the encoders (the model's kinematics at the estimated
/// configuration).
///
/// Online rules: step() is noexcept, allocation-free and of fixed cost (two 3-row updates at most). Fallback: a
/// non-finite or out-of-range IMU sample skips the prediction; non-finite encoders skip the kinematics; a state or
/// covariance that becomes non-finite, or a position standard deviation above max_position_sigma, restores the last
/// good state with the initial covariance (counted in resets()).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "locoman/estimation/sensors.hpp"
#include "locoman/model/robot_model.hpp"

namespace locoman::estimation {

struct EstimatorSettings {
  /// false: no kinematic update (IMU dead reckoning: the control case that drifts).
  bool use_kinematics = true;
  /// Process noise of the filter (continuous densities; larger than the IMU's own, covering the period means).
  double accel_noise = 0.05;         ///< m/s^2/sqrt(Hz)
  double gyro_noise = 1e-3;          ///< rad/s/sqrt(Hz)
  double accel_bias_walk = 1e-3;     ///< m/s^2/sqrt(s)
  double gyro_bias_walk = 1e-4;      ///< rad/s/sqrt(s)
  double foot_slip = 2e-3;           ///< m/sqrt(s): random walk of a stance foot's world position
  double kinematics_noise = 4e-3;    ///< m: measured sole position in the base frame (encoders, model)
  double contact_on = 40.0;          ///< N: normal force above which a foot is in contact
  double contact_off = 20.0;         ///< N: below which it leaves contact (<= contact_on)
  double innovation_gate = 50.0;     ///< chi-square (3 dof) above which a foot's measurement is rejected
  /// Initial standard deviations.
  double init_position = 1e-3, init_velocity = 1e-2, init_orientation = 1e-2;  ///< m, m/s, rad
  double init_accel_bias = 0.05, init_gyro_bias = 5e-3;                        ///< m/s^2, rad/s
  double max_position_sigma = 1.0;   ///< m: beyond it the filter resets (fallback)
  double max_imu_rate = 40.0;        ///< rad/s: a gyro sample beyond is rejected
  double max_imu_acceleration = 200.0;  ///< m/s^2: an accelerometer sample beyond is rejected
  double gravity = 9.81;
  std::string left_sole, right_sole;  ///< sole frames (the robot description's)
  void validate() const;              ///< throws std::invalid_argument naming the field
};

enum class EstimatorStatus : std::uint8_t {
  kOk,
  kImuRejected,       ///< the IMU sample was not finite or out of range: no prediction
  kEncodersRejected,  ///< non-finite encoders: no kinematic update
  kReset,             ///< the filter diverged and was restored (fallback)
};

class FloatingBaseEstimator {
 public:
  static constexpr int kN = 21;
  using Cov = Eigen::Matrix<double, kN, kN>;

  /// \throws std::invalid_argument (bad settings, unknown sole frames).
  FloatingBaseEstimator(const model::RobotModel& model, const EstimatorSettings& settings);

  /// \brief Starts from a known state (q: nq, v: nv; e.g. the robot placed at a known pose), zero biases, the
  /// initial covariance; both feet anchored and in contact. Allocation-free.
  void reset(const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& v) noexcept;
  /// \brief One filter step at a new IMU sample, with the newest encoder and F/T samples. Allocation-free.
  EstimatorStatus step(const ImuSample& imu, const EncoderSample& encoders, const WrenchSample& wrenches) noexcept;

  /// \brief The estimated configuration and velocity in locoman's conventions (base from the filter, joints from the
  /// encoders): q nq, v nv.
  [[nodiscard]] const Eigen::VectorXd& q() const noexcept { return q_; }
  [[nodiscard]] const Eigen::VectorXd& v() const noexcept { return v_; }
  /// \brief The contact decisions from a force-torque sample (hysteresis; a non-finite force holds the last
  /// decision). step() calls it with its sample; a loop may call it at every F/T sample (1 kHz) so that the
  /// contacts are not an IMU period late.
  void detectContacts(const WrenchSample& ft) noexcept;
  /// \brief Latency compensation: the estimate carried from the filter's time (its last IMU sample's, which the IMU
  /// delivers a latency late) to the time of a newer encoder sample `enc`: the orientation turned by the last
  /// bias-corrected angular velocity over the gap, the position from the leg kinematics of `enc` at the estimated
  /// stance soles (their mean; without a foot in contact, the estimated velocity over the gap), the linear velocity
  /// carried by the last prediction's acceleration, the joints and their velocities `enc`'s. The filter's state is unchanged. Allocation-free; a non-finite `enc` leaves q(), v() as
  /// they are. Read with qNow(), vNow(), comNow().
  void propagate(const EncoderSample& enc) noexcept;
  [[nodiscard]] const Eigen::VectorXd& qNow() const noexcept { return q_now_; }
  [[nodiscard]] const Eigen::VectorXd& vNow() const noexcept { return v_now_; }
  /// \brief The time the filter's state is of (its last IMU sample's), s.
  [[nodiscard]] double time() const noexcept { return last_t_; }
  [[nodiscard]] const Eigen::Vector3d& basePosition() const noexcept { return r_; }
  [[nodiscard]] const Eigen::Vector3d& baseVelocity() const noexcept { return vel_; }
  [[nodiscard]] const Eigen::Matrix3d& baseRotation() const noexcept { return C_; }
  [[nodiscard]] const Eigen::Vector3d& footPosition(int side) const noexcept { return p_[side]; }
  [[nodiscard]] const Eigen::Vector3d& accelBias() const noexcept { return bf_; }
  [[nodiscard]] const Eigen::Vector3d& gyroBias() const noexcept { return bw_; }
  [[nodiscard]] const Eigen::Vector3d& com() const noexcept { return com_; }                  ///< world, m
  [[nodiscard]] const Eigen::Vector3d& comVelocity() const noexcept { return com_velocity_; }  ///< world, m/s
  [[nodiscard]] bool contact(int side) const noexcept { return contact_[side]; }
  [[nodiscard]] const Cov& covariance() const noexcept { return P_; }
  [[nodiscard]] long resets() const noexcept { return resets_; }
  [[nodiscard]] long rejectedMeasurements() const noexcept { return rejected_; }
  [[nodiscard]] long steps() const noexcept { return steps_; }
  [[nodiscard]] const EstimatorSettings& settings() const noexcept { return s_; }

 private:
  void predict(const Eigen::Vector3d& f, const Eigen::Vector3d& w, double dt) noexcept;
  void anchor(int side, const Eigen::Vector3d& s) noexcept;
  bool update(int side, const Eigen::Vector3d& s) noexcept;
  void initCovariance() noexcept;
  void outputs(const EncoderSample& enc) noexcept;

  const model::RobotModel& model_;
  EstimatorSettings s_;
  model::FrameId sole_[2];
  model::KinematicsData kin_;
  Eigen::VectorXd q_kin_, v_kin_;  // base at the identity, joints from the encoders
  // State.
  Eigen::Vector3d r_ = Eigen::Vector3d::Zero(), vel_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d C_ = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d bf_ = Eigen::Vector3d::Zero(), bw_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d omega_ = Eigen::Vector3d::Zero();  // bias-corrected angular velocity, base frame
  Cov P_ = Cov::Identity();
  // The last good state (fallback).
  struct Saved {
    Eigen::Vector3d r, v, p[2], bf, bw;
    Eigen::Matrix3d C;
  } good_{};
  bool contact_[2] = {true, true};
  double last_t_ = 0.0;
  bool started_ = false;
  long resets_ = 0, rejected_ = 0, steps_ = 0;
  Eigen::VectorXd q_, v_;
  model::KinematicsData kin_now_;
  Eigen::VectorXd q_now_, v_now_, q_kin_now_;
  Eigen::Vector3d accel_ = Eigen::Vector3d::Zero();  // the last prediction's world acceleration
  Eigen::Vector3d com_ = Eigen::Vector3d::Zero(), com_velocity_ = Eigen::Vector3d::Zero();
};

}  // namespace locoman::estimation
