#pragma once
/// \file
/// \brief Simulated proprioceptive sensors of a humanoid, sampled from a simulator's exact state at their own rates,
/// each delayed by its own latency: joint encoders (quantised positions, windowed finite-difference velocities), an
/// IMU on the floating-base link (orientation, angular velocity and proper linear acceleration in the IMU frame,
/// with white noise, a turn-on bias and a bias random walk) and a six-axis force-torque sensor per foot (the ground's
/// wrench on the foot in the sole frame, with white noise).
///
/// Defaults are iCub's (docs/estimation.md gives the sources):
/// - encoders: iCub v2.5's leg joints have an incremental optical encoder on the motor (14400 counts per motor turn,
///   through the 100:1 harmonic drive: 4.4 urad at the joint; the default) and a 12-bit absolute magnetic encoder at
///   the joint (AEA, 4096 counts per turn: 1.53 mrad; an option), streamed by the control boards at 1 kHz;
/// - IMU: an Xsens MTi-class MEMS unit (datasheet figures of the MTi-1: gyroscope noise density 0.007 deg/s/sqrt(Hz),
///   in-run bias stability 10 deg/h; accelerometer noise density 120 ug/sqrt(Hz), bias stability 0.03 mg), sampled
///   at 200 Hz (the MTi's output reaches 400 Hz; iCub's drivers stream at 100-200 Hz);
/// - force-torque: iCub's FTSens (icub-tech-iit documentation, typical effective resolution after calibration
///   0.25 N, 0.005 N m about x, y, 0.004 N m about z; the strain2 boards sample at 1 kHz).
///
/// Timing: a sensor with period P (a whole number of physics steps) takes a sample at the physics steps whose index
/// is a multiple of P / time_step; a latency of L (a whole number of periods) delivers the sample taken L / P
/// samples earlier. Before the first sample has travelled through the latency, the first sample is delivered.
///
/// Lifecycle: the constructor allocates and throws std::invalid_argument; reset() and update() are noexcept and
/// allocation-free.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <random>
#include <vector>

namespace locoman::estimation {

using Vector6d = Eigen::Matrix<double, 6, 1>;

struct EncoderSettings {
  double period = 0.001;                        ///< s
  double latency = 0.001;                       ///< s, a whole number of periods (0: none)
  /// rad per count (0: no quantisation). Default: iCub's motor-side incremental encoder through the harmonic drive,
  /// 2 pi / (14400 x 100) (robotology/robots-configuration, iCubGenova04 left_leg-eb6-j0_3-mc_service.xml:
  /// ENCODER2 `roie` at the motor, 14400 counts per turn; left_leg-eb6-j0_3-mec.xml: Gearbox_M2J 100, 150 at the
  /// hip pitch); the joint-side absolute encoder (ENCODER1 `aea`, 4096 counts per turn) is 2 pi / 4096. See
  /// docs/estimation.md for why the motor side is the default.
  double resolution = 6.283185307179586 / (14400.0 * 100.0);
  /// s: the joint velocity is the difference of the quantised positions over this window (a whole number of
  /// periods, >= one period), as a motor board's windowed velocity estimate.
  double velocity_window = 0.01;
};

struct ImuSettings {
  double period = 0.005;                   ///< s
  double latency = 0.005;                  ///< s, a whole number of periods
  double gyro_noise_density = 1.22e-4;     ///< rad/s/sqrt(Hz) (0.007 deg/s/sqrt(Hz))
  double gyro_bias = 4.85e-5;              ///< rad/s: standard deviation of the turn-on bias per axis (10 deg/h)
  double gyro_bias_walk = 4.85e-6;         ///< rad/s/sqrt(s): the bias random walk (drift)
  double accel_noise_density = 1.18e-3;    ///< m/s^2/sqrt(Hz) (120 ug/sqrt(Hz))
  double accel_bias = 2.94e-4;             ///< m/s^2: turn-on bias standard deviation per axis (0.03 mg)
  double accel_bias_walk = 2.94e-5;        ///< m/s^2/sqrt(s)
  double orientation_noise = 3.5e-3;       ///< rad: white noise on the orientation output (0.2 deg)
  /// A fixed bias added on top of the drawn one (rad/s, m/s^2 in the IMU frame): a miscalibrated unit, for tests.
  Eigen::Vector3d gyro_offset = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_offset = Eigen::Vector3d::Zero();
};

struct ForceTorqueSettings {
  double period = 0.001;        ///< s
  double latency = 0.001;       ///< s, a whole number of periods
  double force_noise = 0.25;    ///< N, standard deviation per axis
  double torque_noise = 0.005;  ///< N m, standard deviation per axis
};

struct SensorSettings {
  EncoderSettings encoders;
  ImuSettings imu;
  ForceTorqueSettings force_torque;
  std::uint32_t seed = 1;  ///< std::mt19937_64 seed of every noise and bias
  double gravity = 9.81;   ///< m/s^2, along -z of the world
  /// Every period and latency must be a whole number of physics steps of `time_step`; throws std::invalid_argument
  /// naming the field.
  void validate(double time_step) const;
};

/// \brief The exact state a simulator gives the sensors after a physics step (locoman's conventions).
struct TruthView {
  double t = 0.0;
  const Eigen::VectorXd* q = nullptr;  ///< nq: [p, quaternion xyzw, joints]
  const Eigen::VectorXd* v = nullptr;  ///< nv: [v (world), omega (world), qdot]
  /// The ground's wrench on each foot in its sole frame: [force (N); moment about the sole frame's origin (N m)].
  Vector6d sole_wrench[2] = {Vector6d::Zero(), Vector6d::Zero()};
};

struct EncoderSample {
  double t = 0.0;         ///< s, when it was taken
  Eigen::VectorXd q;      ///< nj, rad
  Eigen::VectorXd qdot;   ///< nj, rad/s
};

struct ImuSample {
  double t = 0.0;
  Eigen::Quaterniond world_Q_imu = Eigen::Quaterniond::Identity();  ///< the unit's orientation output
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();   ///< rad/s, IMU frame, mean over the period
  Eigen::Vector3d linear_acceleration = Eigen::Vector3d::Zero();  ///< m/s^2, proper (a - g), IMU frame, period mean
};

struct WrenchSample {
  double t = 0.0;
  Vector6d sole_wrench[2] = {Vector6d::Zero(), Vector6d::Zero()};  ///< left, right; sole frame
};

/// \brief The IMU sits at the floating-base link's origin, its axes the link's.
class SensorSuite {
 public:
  /// \param nj joints, \param time_step the simulator's physics step (s).
  SensorSuite(int nj, double time_step, const SensorSettings& settings);

  /// \brief Forgets every sample and redraws the biases; the next update() is step 0.
  void reset() noexcept;
  /// \brief After each physics step. Returns a bit set of the sensors that delivered a new sample (kEncoders, kImu,
  /// kForceTorque). A non-finite truth is ignored (nothing delivered).
  int update(const TruthView& truth) noexcept;

  static constexpr int kEncoders = 1, kImu = 2, kForceTorque = 4;

  [[nodiscard]] const EncoderSample& encoders() const noexcept { return enc_ring_[enc_out_]; }
  [[nodiscard]] const ImuSample& imu() const noexcept { return imu_ring_[imu_out_]; }
  [[nodiscard]] const WrenchSample& wrenches() const noexcept { return ft_ring_[ft_out_]; }
  [[nodiscard]] bool hasSamples() const noexcept { return delivered_; }
  [[nodiscard]] const SensorSettings& settings() const noexcept { return s_; }
  /// \brief The IMU's current biases (rad/s, m/s^2; IMU frame), for tests.
  [[nodiscard]] const Eigen::Vector3d& gyroBias() const noexcept { return gyro_bias_; }
  [[nodiscard]] const Eigen::Vector3d& accelBias() const noexcept { return accel_bias_; }
  /// \brief Sensor periods and latencies in physics steps / samples.
  [[nodiscard]] int imuPeriodSteps() const noexcept { return imu_steps_; }

 private:
  double gauss() noexcept { return normal_(rng_); }
  Eigen::Vector3d gauss3() noexcept { return {gauss(), gauss(), gauss()}; }

  int nj_;
  double dt_;
  SensorSettings s_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  long step_ = 0;
  bool delivered_ = false;
  int enc_steps_ = 1, imu_steps_ = 1, ft_steps_ = 1;
  int enc_lat_ = 0, imu_lat_ = 0, ft_lat_ = 0;  // samples
  int vel_window_ = 1;                          // samples
  // Delay rings (latency + 1 entries): in_ is the newest taken, out_ the one delivered.
  std::vector<EncoderSample> enc_ring_;
  std::vector<ImuSample> imu_ring_;
  std::vector<WrenchSample> ft_ring_;
  int enc_in_ = -1, imu_in_ = -1, ft_in_ = -1, enc_out_ = 0, imu_out_ = 0, ft_out_ = 0;
  long enc_taken_ = 0, imu_taken_ = 0, ft_taken_ = 0;
  // Quantised-position history for the windowed velocity.
  std::vector<Eigen::VectorXd> q_hist_;
  // IMU integration over its period.
  Eigen::Vector3d omega_sum_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d v_base_start_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d gyro_bias_ = Eigen::Vector3d::Zero(), accel_bias_ = Eigen::Vector3d::Zero();
  int imu_accum_ = 0;
  bool have_v_start_ = false;
};

}  // namespace locoman::estimation
