// The floating-base EKF against closed forms on iCub's model: dead reckoning of a constant accelerometer offset
// (r = a t^2 / 2), of a constant rate (yaw = w t), the covariance of the double integrator, a velocity error
// corrected by the leg kinematics, the contact hysteresis, the fallbacks and the no-allocation rule.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "locoman/estimation/estimator.hpp"
#include "locoman/io/robot_config.hpp"
#include "test_paths.hpp"

namespace locoman::estimation {
namespace {

class Estimator : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { robot_ = new io::Robot(io::loadRobot(testing::icubRobotYaml())); }
  static void TearDownTestSuite() {
    delete robot_;
    robot_ = nullptr;
  }
  const model::RobotModel& model() const { return *robot_->model; }
  EstimatorSettings settings() const {
    EstimatorSettings s;
    s.left_sole = robot_->description.frames.left_sole;
    s.right_sole = robot_->description.frames.right_sole;
    return s;
  }
  // The home posture with a level base (the IMU then reads +g along its z at rest).
  static Eigen::VectorXd home() {
    Eigen::VectorXd q = robot_->description.home->q;
    q.segment<4>(3) << 0.0, 0.0, 0.0, 1.0;
    return q;
  }
  // Standing samples at time t: level base at rest, the encoders at home, both feet loaded.
  void standing(double t, ImuSample& imu, EncoderSample& enc, WrenchSample& ft) const {
    const int nj = model().nj();
    imu.t = t;
    imu.angular_velocity.setZero();
    imu.linear_acceleration = Eigen::Vector3d(0, 0, 9.81);
    enc.t = t;
    enc.q = home_joints_;
    enc.qdot = Eigen::VectorXd::Zero(nj);
    ft.t = t;
    ft.sole_wrench[0].setZero();
    ft.sole_wrench[1].setZero();
    ft.sole_wrench[0][2] = ft.sole_wrench[1][2] = 160.0;
  }
  static io::Robot* robot_;
  Eigen::VectorXd home_joints_ = home().tail(robot_->model->nj());
};
io::Robot* Estimator::robot_ = nullptr;

TEST_F(Estimator, DeadReckoningOfAConstantAccelerometerOffsetIsTheClosedForm) {
  EstimatorSettings s = settings();
  s.use_kinematics = false;
  FloatingBaseEstimator est(model(), s);
  const Eigen::VectorXd q0 = home();
  est.reset(q0, Eigen::VectorXd::Zero(model().nv()));
  ImuSample imu;
  EncoderSample enc;
  WrenchSample ft;
  const double a = 0.02, w = 0.1, dt = 0.005;  // m/s^2 along the base x, rad/s about z
  const double yaw0 = std::atan2(est.baseRotation()(1, 0), est.baseRotation()(0, 0));
  const Eigen::Vector3d r0 = est.basePosition();
  const int n = 400;  // 2 s
  for (int k = 0; k <= n; ++k) {
    standing(k * dt, imu, enc, ft);
    imu.linear_acceleration = Eigen::Vector3d(a, 0, 9.81);
    est.step(imu, enc, ft);
  }
  const double T = n * dt;
  // Base x is world x at home (level, zero yaw): r = a T^2 / 2 exactly for the constant-acceleration integration.
  EXPECT_NEAR(est.basePosition().x() - r0.x(), 0.5 * a * T * T, 1e-6);
  EXPECT_NEAR(est.baseVelocity().x(), a * T, 1e-9);
  EXPECT_NEAR(est.basePosition().z() - r0.z(), 0.0, 1e-9);
  // A constant rate: yaw = w T.
  FloatingBaseEstimator turn(model(), s);
  turn.reset(q0, Eigen::VectorXd::Zero(model().nv()));
  for (int k = 0; k <= n; ++k) {
    standing(k * dt, imu, enc, ft);
    imu.angular_velocity = Eigen::Vector3d(0, 0, w);
    turn.step(imu, enc, ft);
  }
  const double yaw = std::atan2(turn.baseRotation()(1, 0), turn.baseRotation()(0, 0));
  EXPECT_NEAR(std::remainder(yaw - yaw0 - w * T, 2 * M_PI), 0.0, 1e-9);
}

TEST_F(Estimator, PositionCovarianceOfTheVerticalDoubleIntegrator) {
  // Vertical axis, no kinematics: P_zz(T) = s_r^2 + s_v^2 T^2 + q T^3 / 3 (the accelerometer bias made negligible).
  EstimatorSettings s = settings();
  s.use_kinematics = false;
  s.init_accel_bias = 1e-9;
  s.accel_bias_walk = 1e-9;
  FloatingBaseEstimator est(model(), s);
  est.reset(home(), Eigen::VectorXd::Zero(model().nv()));
  ImuSample imu;
  EncoderSample enc;
  WrenchSample ft;
  const double dt = 0.005;
  const int n = 400;
  for (int k = 0; k <= n; ++k) {
    standing(k * dt, imu, enc, ft);
    est.step(imu, enc, ft);
  }
  const double T = n * dt, q = s.accel_noise * s.accel_noise;
  const double expected = s.init_position * s.init_position + s.init_velocity * s.init_velocity * T * T + q * T * T * T / 3;
  EXPECT_NEAR(est.covariance()(2, 2), expected, 0.01 * expected);
  EXPECT_NEAR(est.covariance()(5, 5), s.init_velocity * s.init_velocity + q * T, 1e-3 * (q * T));
}

TEST_F(Estimator, LegKinematicsCorrectAVelocityErrorThatDeadReckoningKeeps) {
  ImuSample imu;
  EncoderSample enc;
  WrenchSample ft;
  const double dt = 0.005, e0 = 0.1;  // m/s initial velocity error along x; the robot stands still
  Eigen::VectorXd v0 = Eigen::VectorXd::Zero(model().nv());
  v0[0] = e0;
  for (bool kin : {true, false}) {
    EstimatorSettings s = settings();
    s.use_kinematics = kin;
    s.init_velocity = 0.1;
    FloatingBaseEstimator est(model(), s);
    est.reset(home(), v0);
    const Eigen::Vector3d r0 = home().head<3>();
    for (int k = 0; k <= 200; ++k) {  // 1 s
      standing(k * dt, imu, enc, ft);
      est.step(imu, enc, ft);
    }
    if (kin) {
      EXPECT_LT(est.baseVelocity().norm(), 1e-3);
      EXPECT_LT((est.basePosition() - r0).norm(), 0.01);  // the feet hold it: part of the first 0.1 m/s
      EXPECT_EQ(est.rejectedMeasurements(), 0);
    } else {
      EXPECT_NEAR(est.baseVelocity().x(), e0, 1e-9);                  // dead reckoning keeps the error
      EXPECT_NEAR(est.basePosition().x() - r0.x(), e0 * 1.0, 1e-9);  // and integrates it: e0 T
    }
  }
}

TEST_F(Estimator, ContactsFollowTheNormalForceWithHysteresis) {
  EstimatorSettings s = settings();
  s.contact_on = 40.0;
  s.contact_off = 20.0;
  FloatingBaseEstimator est(model(), s);
  est.reset(home(), Eigen::VectorXd::Zero(model().nv()));
  ImuSample imu;
  EncoderSample enc;
  WrenchSample ft;
  const double forces[] = {100, 25, 15, 30, 39, 41, 21, 19};
  const bool expected[] = {true, true, false, false, false, true, true, false};
  for (int k = 0; k < 8; ++k) {
    standing(k * 0.005, imu, enc, ft);
    ft.sole_wrench[0][2] = forces[k];
    est.step(imu, enc, ft);
    EXPECT_EQ(est.contact(0), expected[k]) << forces[k];
    EXPECT_TRUE(est.contact(1));
  }
}

TEST_F(Estimator, BadSamplesFallBackAndTheStepAllocatesNothing) {
  FloatingBaseEstimator est(model(), settings());
  est.reset(home(), Eigen::VectorXd::Zero(model().nv()));
  ImuSample imu;
  EncoderSample enc;
  WrenchSample ft;
  standing(0.0, imu, enc, ft);
  EXPECT_EQ(est.step(imu, enc, ft), EstimatorStatus::kOk);
  const Eigen::Vector3d r = est.basePosition();
  standing(0.005, imu, enc, ft);
  imu.angular_velocity.x() = std::nan("");
  EXPECT_EQ(est.step(imu, enc, ft), EstimatorStatus::kImuRejected);
  standing(0.010, imu, enc, ft);
  imu.linear_acceleration.x() = 1e6;
  EXPECT_EQ(est.step(imu, enc, ft), EstimatorStatus::kImuRejected);
  standing(0.015, imu, enc, ft);
  enc.q[3] = std::nan("");
  EXPECT_EQ(est.step(imu, enc, ft), EstimatorStatus::kEncodersRejected);
  EXPECT_LT((est.basePosition() - r).norm(), 1e-6);
  EXPECT_TRUE(est.q().allFinite());
  // A kinematic jump of 0.5 m is gated, not fused.
  standing(0.020, imu, enc, ft);
  const long rejected = est.rejectedMeasurements();
  enc.q.setConstant(0.6);  // a different posture: the feet 10+ cm away from their anchors
  est.step(imu, enc, ft);
  EXPECT_GT(est.rejectedMeasurements(), rejected);
  EXPECT_LT((est.basePosition() - r).norm(), 1e-3);

  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  FloatingBaseEstimator rt(model(), settings());
  rt.reset(home(), Eigen::VectorXd::Zero(model().nv()));
  std::size_t allocations = 0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 200; ++k) {
      standing(k * 0.005, imu, enc, ft);
      if (k % 50 > 25) ft.sole_wrench[0][2] = 0.0;  // a foot lifted: anchored, not fused
      rt.step(imu, enc, ft);
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
}

// Latency compensation: carried 4 ms past the filter's last IMU sample to a newer encoder sample with the left knee
// moved, the stance (right) sole computed from qNow() is where the filter has it (the leg odometry holds the stance
// foot), the yaw advanced by the rate times the gap, the joints the sample's; a non-finite sample leaves the filter's
// own estimate; no allocation.
TEST_F(Estimator, PropagateHoldsTheStanceFootAndTurnsByTheRate) {
  FloatingBaseEstimator est(model(), settings());
  est.reset(home(), Eigen::VectorXd::Zero(model().nv()));
  ImuSample imu;
  EncoderSample enc;
  WrenchSample ft;
  const double w = 0.2;  // rad/s about z
  for (int k = 0; k <= 4; ++k) {
    standing(0.005 * k, imu, enc, ft);
    imu.angular_velocity.z() = w;
    ft.sole_wrench[0][2] = 0.0;  // the left foot in the air
    est.step(imu, enc, ft);
  }
  ASSERT_FALSE(est.contact(0));
  ASSERT_TRUE(est.contact(1));
  EncoderSample later = enc;
  later.t = est.time() + 0.004;
  const int knee = model().jointIndex("l_knee");
  later.q[knee] -= 0.05;
  est.propagate(later);
  const Eigen::VectorXd& q = est.qNow();
  EXPECT_NEAR((q.tail(model().nj()) - later.q).norm(), 0.0, 1e-12);
  model::KinematicsData kin = model().createData();
  kin.update(model(), q, Eigen::VectorXd::Zero(model().nv()));
  const Eigen::Vector3d sole = kin.framePose(model(), model().frameId(settings().right_sole)).translation();
  EXPECT_NEAR((sole - est.footPosition(1)).norm(), 0.0, 1e-9);
  const Eigen::Matrix3d C = Eigen::Quaterniond(q[6], q[3], q[4], q[5]).toRotationMatrix();
  const double yaw_filter = std::atan2(est.baseRotation()(1, 0), est.baseRotation()(0, 0));
  // (The filter's gyroscope bias, 3e-7 rad/s after 20 ms, is the difference to the true rate.)
  EXPECT_NEAR(std::atan2(C(1, 0), C(0, 0)) - yaw_filter, w * 0.004, 1e-8);
  EXPECT_NEAR(est.vNow()[5], w, 1e-5);
  EXPECT_NEAR(est.vNow()[5], est.v()[5], 1e-12);
  // The joints' change moved the base (the control: the filter's own state is 4 ms and a knee's motion behind).
  EXPECT_GT((q.head<3>() - est.basePosition()).norm(), 1e-4);
  EncoderSample bad = later;
  bad.q[0] = std::nan("");
  est.propagate(bad);
  EXPECT_EQ(est.qNow(), est.q());

  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  std::size_t allocations = 0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 100; ++k) est.propagate(later);
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
}

TEST_F(Estimator, BadSettingsAreRefused) {
  EstimatorSettings s = settings();
  s.contact_off = 50.0;
  s.contact_on = 40.0;
  EXPECT_THROW(FloatingBaseEstimator(model(), s), std::invalid_argument);
  s = settings();
  s.left_sole = "no_such_frame";
  EXPECT_ANY_THROW(FloatingBaseEstimator(model(), s));
  s = settings();
  s.kinematics_noise = 0.0;
  EXPECT_THROW(FloatingBaseEstimator(model(), s), std::invalid_argument);
}

}  // namespace
}  // namespace locoman::estimation
