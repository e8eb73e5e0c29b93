// The trajectory file format, its splines and the TrajectoryPlayer (this test links locoman::trajectory only: the
// player library needs neither DART nor Ipopt nor NLopt).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/trajectory/player.hpp"
#include "locoman/trajectory/spline.hpp"
#include "locoman/trajectory/trajectory.hpp"
#include "test_paths.hpp"

namespace locoman::trajectory {
namespace {

std::string committed(const std::string& motion) {
  return std::string(LOCOMAN_SOURCE_DIR) + "/trajectories/icub/" + motion;
}

double rotationAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a * b.conjugate()).angle();
}

Eigen::Quaterniond quatAt(const Eigen::Ref<const Eigen::VectorXd>& c, int at) {
  return Eigen::Quaterniond(c[at + 3], c[at], c[at + 1], c[at + 2]);
}

TEST(CubicSpline, ReproducesACubicWithZeroEndSlopesExactly) {
  // y(t) = a (3 (t/T)^2 - 2 (t/T)^3) + b: a cubic with y'(0) = y'(T) = 0, which the clamped spline reproduces.
  const double T = 1.2, h = 0.04;
  const int K = static_cast<int>(std::lround(T / h)) + 1;
  Eigen::MatrixXd y(2, K);
  auto f = [&](double t, double a, double b) {
    const double u = t / T;
    return a * (3 * u * u - 2 * u * u * u) + b;
  };
  for (int k = 0; k < K; ++k) y.col(k) << f(k * h, 0.7, 0.1), f(k * h, -2.0, 3.0);
  CubicSpline s;
  s.fit(0.0, h, y);
  Eigen::VectorXd v(2), d1(2), d2(2);
  for (double t : {0.0, 0.013, 0.5, 0.777, 1.19, 1.2}) {
    s.evaluate(t, v, &d1, &d2);
    const double u = t / T;
    EXPECT_NEAR(v[0], f(t, 0.7, 0.1), 1e-12);
    EXPECT_NEAR(v[1], f(t, -2.0, 3.0), 1e-12);
    EXPECT_NEAR(d1[0], 0.7 * (6 * u - 6 * u * u) / T, 1e-10);
    EXPECT_NEAR(d2[1], -2.0 * (6 - 12 * u) / (T * T), 1e-8);
  }
}

TEST(CubicSpline, InterpolatesTheKnotsAndIsTwiceContinuouslyDifferentiable) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int K = 20;
  const double h = 0.04;
  Eigen::MatrixXd y(3, K);
  for (int k = 0; k < K; ++k) y.col(k) << u(rng), u(rng), u(rng);
  CubicSpline s;
  s.fit(0.5, h, y);
  Eigen::VectorXd v(3), a1(3), a2(3), b1(3), b2(3), tmp(3);
  for (int k = 0; k < K; ++k) {
    s.evaluate(0.5 + k * h, v);
    EXPECT_LE((v - y.col(k)).cwiseAbs().maxCoeff(), 1e-12);
  }
  // Across each knot, the first and second derivatives change only by what the segments' own slopes give over
  // the 2 eps between the two evaluations (a jump would be of the order of the derivatives themselves).
  double d2max = 0.0;
  for (int k = 0; k < K; ++k) {
    s.evaluate(0.5 + k * h, tmp, &a1, &a2);
    d2max = std::max(d2max, a2.cwiseAbs().maxCoeff());
  }
  const double eps = 1e-9, d3max = 2.0 * d2max / h;
  for (int k = 1; k + 1 < K; ++k) {
    const double t = 0.5 + k * h;
    s.evaluate(t - eps, tmp, &a1, &a2);
    s.evaluate(t + eps, tmp, &b1, &b2);
    EXPECT_LE((a1 - b1).cwiseAbs().maxCoeff(), 2.0 * eps * d2max * 1.01 + 1e-12);
    EXPECT_LE((a2 - b2).cwiseAbs().maxCoeff(), 2.0 * eps * d3max * 1.01 + 1e-12);
    EXPECT_GT(d2max, 10.0);  // the data are not trivially smooth
  }
  s.evaluate(0.5, tmp, &a1);
  EXPECT_LE(a1.cwiseAbs().maxCoeff(), 1e-12);  // clamped: zero end slopes
  s.evaluate(0.5 + (K - 1) * h, tmp, &a1);
  EXPECT_LE(a1.cwiseAbs().maxCoeff(), 1e-12);
}

TEST(ConfigurationSpline, TheBaseAngularVelocityIsTheDerivativeOfTheOrientation) {
  // A base turning about a tilted axis: the spline's world angular velocity against finite differences of R(t).
  const int K = 30;
  const double h = 0.04;
  Eigen::MatrixXd q = Eigen::MatrixXd::Zero(8, K);
  for (int k = 0; k < K; ++k) {
    const double a = 0.8 * std::sin(0.1 * k);
    const Eigen::Quaterniond r(Eigen::AngleAxisd(a, Eigen::Vector3d(0.3, -0.5, 0.8).normalized()) *
                               Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
    q.col(k) << 0.01 * k, 0.0, 0.6, r.x(), r.y(), r.z(), r.w(), 0.2 * std::cos(0.2 * k);
  }
  ConfigurationSpline cs;
  cs.fit(0.0, h, q);
  Eigen::VectorXd qa(8), qb(8), qt(8), v(7), tmp(7);
  for (double t : {0.1, 0.33, 0.71}) {
    const double dt = 1e-6;
    cs.evaluate(t, qt, v);
    cs.evaluate(t - dt, qa, tmp);
    cs.evaluate(t + dt, qb, tmp);
    const Eigen::AngleAxisd d(quatAt(qb, 3) * quatAt(qa, 3).conjugate());
    const Eigen::Vector3d w_fd = d.angle() * d.axis() / (2 * dt);
    EXPECT_LE((w_fd - v.segment<3>(3)).norm(), 1e-6 * std::max(1.0, w_fd.norm()));
    EXPECT_NEAR((qb[7] - qa[7]) / (2 * dt), v[6], 1e-6);
  }
  for (int k = 0; k < K; ++k) {
    cs.evaluate(k * h, qa, tmp);
    EXPECT_LE(rotationAngle(quatAt(qa, 3), quatAt(q.col(k), 3)), 1e-12);
  }
}

TEST(TrajectoryFile, WriteThenReadGivesTheSameTrajectory) {
  const Trajectory a = readTrajectoryCsv(committed("foot_spread_left") + "/trajectory.csv");
  const std::string path = std::string(LOCOMAN_BINARY_DIR) + "/tests/roundtrip_trajectory.csv";
  writeTrajectoryCsv(path, a);
  const Trajectory b = readTrajectoryCsv(path);
  EXPECT_EQ(a.header.joints, b.header.joints);
  EXPECT_EQ(a.header.phases, b.header.phases);
  EXPECT_EQ(a.header.contact_points.size(), b.header.contact_points.size());
  EXPECT_EQ(a.contact, b.contact);
  EXPECT_EQ(a.phase, b.phase);
  EXPECT_LE((a.q - b.q).cwiseAbs().maxCoeff(), 1e-11);  // 12 significant digits in the file
  EXPECT_LE((a.forces - b.forces).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_EQ(a.knots(), 101);
  EXPECT_EQ(static_cast<int>(columnNames(a.header).size()), 6 + a.nq() + a.nv() + 8 + 14 + 3 * 8);
}

std::string readAll(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void expectParseError(const std::string& text, int line, const std::string& what) {
  const std::string path = std::string(LOCOMAN_BINARY_DIR) + "/tests/bad_trajectory.csv";
  std::ofstream(path) << text;
  try {
    (void)readTrajectoryCsv(path);
    FAIL() << "accepted: " << what;
  } catch (const ParseError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(TrajectoryFile, MalformedFilesAreParseErrorsWithTheLine) {
  const std::string good = readAll(committed("foot_spread_left") + "/trajectory.csv");
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const auto p = t.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    t.replace(p, from.size(), to);
    return t;
  };
  expectParseError(replace("# locoman_trajectory: 1", "# locoman_trajectory: 9"), 1, "schema version 9");
  expectParseError(replace("# knot_interval: 0.04", "# knot_interval: fast"), 6, "expected a finite number");
  // 21 header lines (12 keys, 8 contact points, the seat box), the column names on line 22, the knots from 23.
  expectParseError(replace("t,phase,phase_name", "time,phase,phase_name"), 22, "expected 't', found 'time'");
  const auto row = good.find("\n0,0,shift,1,1,0,") + 1;
  std::string t = good;
  const auto f7 = t.find(',', row + 16);  // the 8th field: base_y
  t.replace(f7 + 1, t.find(',', f7 + 1) - f7 - 1, "nan");
  expectParseError(t, 23, "expected a finite number");
  expectParseError(replace("\n0,0,shift,", "\n0,0,swing,"), 23, "does not match phase 0");
  expectParseError(replace("\n0,0,shift,", "\n0,7,shift,"), 23, "is not an index into the 4 phases");
  expectParseError(good.substr(0, good.find("\n0.04,") + 1), 23, "at least 2 knots");
  // A quaternion that is not of unit norm, pointed at its knot's line.
  std::string u = good;
  const auto r2 = u.find("\n0.08,") + 1;
  std::vector<size_t> commas;
  for (size_t i = r2; commas.size() < 10; ++i) {
    if (u[i] == ',') commas.push_back(i);
  }
  u.replace(commas[9] + 1, u.find(',', commas[9] + 1) - commas[9] - 1, "0.5");  // base_qw
  expectParseError(u, 25, "not of unit norm at knot 2");
}

class PlayerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    file = readTrajectoryCsv(committed("foot_spread_left") + "/trajectory.csv");
    PlayerSettings s;
    s.dt = 0.01;
    player.load(committed("foot_spread_left"), s);
    ref = player.makeReference();
  }
  Trajectory file;
  TrajectoryPlayer player;
  Reference ref;
};

TEST_F(PlayerTest, AtTheKnotsTheReferenceIsTheFile) {
  ASSERT_TRUE(player.start(RampIn{file.q.col(0), file.com.col(0), Eigen::Isometry3d::Identity(),
                                  Eigen::Isometry3d::Identity(), 0.0, false}));
  EXPECT_DOUBLE_EQ(player.trajectoryDuration(), 4.0);
  for (int k = 0; k < file.knots(); ++k) {
    player.sample(k * 0.04, ref);
    EXPECT_LE((ref.q.head<3>() - file.q.col(k).head<3>()).cwiseAbs().maxCoeff(), 1e-12) << k;
    EXPECT_LE(rotationAngle(quatAt(ref.q, 3), quatAt(file.q.col(k), 3)), 1e-9) << k;
    EXPECT_LE((ref.q.tail(32) - file.q.col(k).tail(32)).cwiseAbs().maxCoeff(), 1e-12) << k;
    EXPECT_LE((ref.v - file.v.col(k)).cwiseAbs().maxCoeff(), 1e-9) << k;
    EXPECT_LE((ref.com - file.com.col(k)).cwiseAbs().maxCoeff(), 1e-12) << k;
    EXPECT_LE((ref.com_velocity - file.com_velocity.col(k)).cwiseAbs().maxCoeff(), 1e-9) << k;
    EXPECT_LE((ref.forces - file.forces.col(k)).cwiseAbs().maxCoeff(), 1e-9) << k;
    EXPECT_LE((ref.zmp - file.zmp.col(k)).cwiseAbs().maxCoeff(), 1e-12) << k;
    EXPECT_EQ(ref.contact[0], file.contact[static_cast<size_t>(k)][0]) << k;
    EXPECT_EQ(ref.contact[1], file.contact[static_cast<size_t>(k)][1]) << k;
    EXPECT_EQ(ref.phase, file.phase[static_cast<size_t>(k)]) << k;
    EXPECT_EQ(ref.phase_name, file.header.phases[static_cast<size_t>(ref.phase)]) << k;
    for (int side = 0; side < 2; ++side) {
      const Eigen::MatrixXd& S = side == 0 ? file.left_sole : file.right_sole;
      EXPECT_LE((ref.world_T_sole[side].translation() - S.col(k).head<3>()).norm(), 1e-6) << k;  // held pose
    }
  }
}

TEST_F(PlayerTest, BetweenKnotsItFollowsTheSplineAndItsVelocityIsTheDerivative) {
  ASSERT_TRUE(player.start(RampIn{file.q.col(0), file.com.col(0), Eigen::Isometry3d::Identity(),
                                  Eigen::Isometry3d::Identity(), 0.0, false}));
  ConfigurationSpline cs;
  cs.fit(0.0, 0.04, file.q);
  Eigen::VectorXd q(file.nq()), v(file.nv());
  Reference a = player.makeReference(), b = player.makeReference();
  for (int i = 1; i < 399; i += 7) {
    const double t = i * 0.01;  // a tick: the tables are the spline exactly
    player.sample(t, ref);
    cs.evaluate(t, q, v);
    EXPECT_LE((ref.q.tail(32) - q.tail(32)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((ref.v - v).cwiseAbs().maxCoeff(), 1e-12);
    // The velocity against central differences of the played joint positions over one tick.
    player.sample(t - 0.01, a);
    player.sample(t + 0.01, b);
    const Eigen::VectorXd fd = (b.q.tail(32) - a.q.tail(32)) / 0.02;
    EXPECT_LE((fd - ref.v.tail(32)).cwiseAbs().maxCoeff(), 2e-3) << t;
    // Off the grid: linear between the neighbouring ticks, within the spline's curvature over half a tick.
    player.sample(t + 0.005, ref);
    cs.evaluate(t + 0.005, q, v);
    EXPECT_LE((ref.q.tail(32) - q.tail(32)).cwiseAbs().maxCoeff(), 1e-4);
  }
}

TEST_F(PlayerTest, StanceSolesAreHeldAndTheSwingLandsOnItsTarget) {
  ASSERT_TRUE(player.start(RampIn{file.q.col(0), file.com.col(0), Eigen::Isometry3d::Identity(),
                                  Eigen::Isometry3d::Identity(), 0.0, false}));
  // Left foot: in contact on knots 0..29, swings on 30..59, in contact from 60 (foot_spread_left's phases).
  const Eigen::Vector3d start = file.left_sole.col(0).head<3>(), land = file.left_sole.col(60).head<3>();
  EXPECT_NEAR(land.y() - start.y(), 0.06, 1e-6);
  double apex = 0.0;
  for (int i = 0; i <= 400; ++i) {
    player.sample(i * 0.01, ref);
    const double t = i * 0.01;
    if (t < 1.2 - 1e-9) {
      EXPECT_TRUE(ref.contact[0]);
      EXPECT_EQ(ref.world_T_sole[0].translation(), start);
      EXPECT_EQ(ref.sole_linear_velocity[0], Eigen::Vector3d::Zero());
    } else if (t < 2.4 - 1e-9) {
      EXPECT_FALSE(ref.contact[0]);
      apex = std::max(apex, ref.world_T_sole[0].translation().z() - start.z());
    } else {
      EXPECT_TRUE(ref.contact[0]);
      EXPECT_EQ(ref.world_T_sole[0].translation(), land);
    }
    EXPECT_TRUE(ref.contact[1]);
    EXPECT_EQ(ref.world_T_sole[1].translation(), Eigen::Vector3d(file.right_sole.col(0).head<3>()));
  }
  EXPECT_GT(apex, 0.02);  // the clearance profile: 3 cm apex, 5 mm tolerance
  player.sample(2.4 - 1e-6, ref);
  EXPECT_LE((ref.world_T_sole[0].translation() - land).norm(), 1e-5);  // arrives at rest on the target
  EXPECT_LE(ref.sole_linear_velocity[0].norm(), 1e-3);
}

TEST_F(PlayerTest, TheRampInBlendsFromTheCurrentStateByMinJerk) {
  Reference first = player.makeReference();
  ASSERT_TRUE(player.start(RampIn{file.q.col(0), file.com.col(0), Eigen::Isometry3d::Identity(),
                                  Eigen::Isometry3d::Identity(), 0.0, false}));
  player.sample(0.0, first);
  RampIn r;
  r.q = file.q.col(0);
  r.q.tail(32).array() += 0.1;
  r.q[2] -= 0.02;
  r.com = file.com.col(0) + Eigen::Vector3d(0.01, -0.02, -0.03);
  r.world_T_left = first.world_T_sole[0];
  r.world_T_right = first.world_T_sole[1];
  r.duration = 1.0;
  r.align = false;
  ASSERT_TRUE(player.start(r));
  EXPECT_DOUBLE_EQ(player.totalDuration(), 5.0);
  player.sample(0.0, ref);
  EXPECT_TRUE(ref.ramping);
  EXPECT_EQ(ref.phase, -1);
  EXPECT_EQ(ref.phase_name, "ramp_in");
  EXPECT_LE((ref.q - r.q).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE(ref.v.cwiseAbs().maxCoeff(), 1e-12);
  player.sample(0.5, ref);  // min-jerk s(1/2) = 1/2
  EXPECT_LE((ref.q.tail(32) - 0.5 * (r.q.tail(32) + first.q.tail(32))).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((ref.com - 0.5 * (r.com + first.com)).norm(), 1e-12);
  EXPECT_NEAR(ref.v[7 + 3], -0.1 * 1.875, 1e-9);  // ds/dt at 1/2 = 15/8 per s
  player.sample(1.0, ref);
  EXPECT_FALSE(ref.ramping);
  EXPECT_EQ(ref.phase, 0);
  EXPECT_LE((ref.q.tail(32) - first.q.tail(32)).cwiseAbs().maxCoeff(), 1e-12);
  // step() walks the same timeline tick by tick.
  ASSERT_TRUE(player.start(r));
  for (int i = 0; i < 50; ++i) (void)player.step();
  const Reference& s50 = player.step();  // t = 0.5 s
  EXPECT_NEAR(s50.t, 0.5, 1e-12);
  EXPECT_LE((s50.q.tail(32) - 0.5 * (r.q.tail(32) + first.q.tail(32))).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_F(PlayerTest, AlignmentMovesTheTrajectoryOntoTheCurrentFeet) {
  Reference first = player.makeReference();
  ASSERT_TRUE(player.start(RampIn{file.q.col(0), file.com.col(0), Eigen::Isometry3d::Identity(),
                                  Eigen::Isometry3d::Identity(), 0.0, false}));
  player.sample(0.0, first);
  Eigen::Isometry3d W = Eigen::Isometry3d::Identity();
  W.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  W.translation() << 1.0, 2.0, 0.0;
  RampIn r;
  r.q = file.q.col(0);
  r.com = W * first.com;
  r.world_T_left = W * first.world_T_sole[0];
  r.world_T_right = W * first.world_T_sole[1];
  r.duration = 0.5;
  r.align = true;
  ASSERT_TRUE(player.start(r));
  EXPECT_LE((player.alignment().matrix() - W.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  player.sample(0.5 + 4.0, ref);  // the end: the left foot spread 6 cm along the turned lateral axis
  const Eigen::Vector3d d = ref.world_T_sole[0].translation() - r.world_T_left.translation();
  EXPECT_NEAR(d.dot(W.linear() * Eigen::Vector3d::UnitY()), 0.06, 1e-6);
  EXPECT_NEAR(d.dot(W.linear() * Eigen::Vector3d::UnitX()), 0.0, 1e-6);
  EXPECT_LE((ref.world_T_sole[1].translation() - r.world_T_right.translation()).norm(), 1e-9);
  EXPECT_TRUE(ref.finished == false);
  player.sample(10.0, ref);
  EXPECT_TRUE(ref.finished);
  EXPECT_LE((ref.com - W * Eigen::Vector3d(file.com.col(file.knots() - 1))).norm(), 1e-9);  // the last sample held
}

TEST_F(PlayerTest, BadRampInputIsRefused) {
  RampIn r;
  r.q = Eigen::VectorXd::Zero(5);
  EXPECT_FALSE(player.start(r));
  r.q = file.q.col(0);
  r.duration = -1.0;
  EXPECT_FALSE(player.start(r));
  r.duration = 1.0;
  r.com[0] = std::nan("");
  EXPECT_FALSE(player.start(r));
  EXPECT_THROW(player.requireJoints({"torso_pitch"}), std::invalid_argument);
  player.requireJoints(file.header.joints);
  TrajectoryPlayer p2;
  EXPECT_THROW(p2.load(committed("no_such_motion"), PlayerSettings{}), ParseError);
  PlayerSettings bad;
  bad.dt = 0.0;
  EXPECT_THROW(p2.load(committed("foot_spread_left"), bad), std::invalid_argument);
}

TEST(Player, StepIsNoexcept) {
  TrajectoryPlayer p;
  static_assert(noexcept(p.step()), "TrajectoryPlayer::step must be noexcept");
  const RampIn ramp;
  static_assert(noexcept(p.start(ramp)), "TrajectoryPlayer::start must be noexcept");
  Reference r;
  static_assert(noexcept(p.sample(0.0, r)), "TrajectoryPlayer::sample must be noexcept");
}

}  // namespace
}  // namespace locoman::trajectory
