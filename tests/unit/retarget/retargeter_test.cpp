// Retargeter on synthetic samples: the CoM offset formula (closed form), modes, approach, timeout and return,
// clamping, spike rejection, invalid samples, Cartesian deltas and the CoM mapping.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <utility>

#include "locoman/core/error.hpp"
#include "locoman/io/retarget_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/retarget/retargeter.hpp"
#include "test_paths.hpp"

namespace locoman::retarget {
namespace {

using mocap::Joint;
using mocap::Segment;

Eigen::Vector3d& angle(mocap::HumanSample& s, Joint j) { return s.joint_angles[static_cast<size_t>(j)]; }
Eigen::Vector3d& seg(mocap::HumanSample& s, Segment g) { return s.segment_position[static_cast<size_t>(g)]; }

// A standing operator facing +x: joints at 0, segments at plausible places, CoM between the feet.
mocap::HumanSample standing() {
  mocap::HumanSample s;
  s.has_joint_angles = true;
  for (auto& a : s.joint_angles) a.setZero();
  s.has_segment_poses = true;
  for (auto& p : s.segment_position) p = Eigen::Vector3d(0.0, 0.0, 1.0);
  for (auto& q : s.segment_orientation) q.setIdentity();
  seg(s, Segment::kPelvis) = {0.0, 0.0, 1.0};
  seg(s, Segment::kL5) = {0.0, 0.0, 1.1};
  seg(s, Segment::kHead) = {0.0, 0.0, 1.7};
  seg(s, Segment::kLeftHand) = {0.0, 0.2, 0.9};
  seg(s, Segment::kRightHand) = {0.0, -0.2, 0.9};
  seg(s, Segment::kLeftFoot) = {0.0, 0.15, 0.1};
  seg(s, Segment::kRightFoot) = {0.0, -0.15, 0.1};
  seg(s, Segment::kLeftUpperArm) = {0.0, 0.2, 1.45};  // shoulder joints
  seg(s, Segment::kRightUpperArm) = {0.0, -0.2, 1.45};
  seg(s, Segment::kLeftUpperLeg) = {0.0, 0.1, 0.95};  // hip joints
  seg(s, Segment::kRightUpperLeg) = {0.0, -0.1, 0.95};
  s.has_com = true;
  s.com = {0.02, 0.0, 1.0};
  return s;
}

class RetargeterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    robot_ = new io::Robot(io::loadRobot(testing::icubRobotYaml()));
    config_ = new io::RetargetConfig(
        io::loadRetargetConfig(testing::sourcePath("problems/icub/retargeting.yaml"), *robot_->model));
  }
  static void TearDownTestSuite() {
    delete robot_;
    delete config_;
  }
  Retargeter make(RetargetSettings s) {
    Retargeter r;
    r.configure(s, *robot_->model, robot_->description.frames, robot_->description.home->q);
    return r;
  }
  int joint(const char* name) const { return robot_->model->jointIndex(name); }
  RetargetInput input(double t, const mocap::HumanSample* s) const {
    RetargetInput in;
    in.t = t;
    in.sample = s;
    in.left_sole = {0.0, 0.07};
    in.right_sole = {0.0, -0.07};
    return in;
  }
  static io::Robot* robot_;
  static io::RetargetConfig* config_;
};
io::Robot* RetargeterTest::robot_ = nullptr;
io::RetargetConfig* RetargeterTest::config_ = nullptr;

TEST(ComGroundOffset, ClosedFormOnSyntheticFeet) {
  const Eigen::Vector2d pl(0.0, 0.1);
  const Eigen::Vector2d pr(0.0, -0.1);
  Eigen::Vector2d off;
  // c - pL = (0.02, -0.05), d = (0, -0.2): o = 0.01 / 0.04 = 0.25; n = (0.2, 0) / 0.2: f = 0.02 / 0.2 = 0.1.
  ASSERT_TRUE(comGroundOffset({0.02, 0.05}, pl, pr, off));
  EXPECT_NEAR(off.x(), 0.25, 1e-15);
  EXPECT_NEAR(off.y(), 0.1, 1e-15);
  ASSERT_TRUE(comGroundOffset(pl, pl, pr, off));
  EXPECT_NEAR(off.norm(), 0.0, 1e-15);  // on the left foot
  ASSERT_TRUE(comGroundOffset(pr, pl, pr, off));
  EXPECT_NEAR(off.x(), 1.0, 1e-15);  // on the right foot
  EXPECT_NEAR(off.y(), 0.0, 1e-15);
  EXPECT_FALSE(comGroundOffset({0.0, 0.0}, pl, pl, off));
  EXPECT_FALSE(comGroundOffset({NAN, 0.0}, pl, pr, off));
  // Invariant under rigid motions of the ground plane; comFromGroundOffset inverts it.
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 100; ++k) {
    const Eigen::Vector2d c(u(rng) * 0.2, u(rng) * 0.2);
    ASSERT_TRUE(comGroundOffset(c, pl, pr, off));
    const Eigen::Rotation2Dd rot(u(rng) * M_PI);
    const Eigen::Vector2d t(u(rng), u(rng));
    Eigen::Vector2d off2;
    ASSERT_TRUE(comGroundOffset(rot * c + t, rot * pl + t, rot * pr + t, off2));
    EXPECT_NEAR((off - off2).norm(), 0.0, 1e-12);
    EXPECT_NEAR((comFromGroundOffset(off2, rot * pl + t, rot * pr + t) - (rot * c + t)).norm(), 0.0, 1e-12);
    // Mapped between other feet (scaled by their distance), the point keeps its offset.
    const Eigen::Vector2d ql(0.3, 0.07);
    const Eigen::Vector2d qr(0.32, -0.07);
    Eigen::Vector2d off3;
    ASSERT_TRUE(comGroundOffset(comFromGroundOffset(off, ql, qr), ql, qr, off3));
    EXPECT_NEAR((off - off3).norm(), 0.0, 1e-12);
    // With a fore-aft length L the lateral offset is the same and the point lies f L ahead of the feet's line
    // (closed form: the feet here are parallel to y, so "ahead" is +x): a spread stance does not stretch it.
    const Eigen::Vector2d sl(0.3, 0.13), sr(0.3, -0.07);
    const Eigen::Vector2d p = comFromGroundOffset(off, sl, sr, 0.14);
    EXPECT_NEAR(p.y(), sl.y() + off.x() * (sr.y() - sl.y()), 1e-12);
    EXPECT_NEAR(p.x(), 0.3 + off.y() * 0.14, 1e-12);
    EXPECT_NEAR((comFromGroundOffset(off, sl, sr, 0.20) - comFromGroundOffset(off, sl, sr)).norm(), 0.0, 1e-12);
  }
  EXPECT_DOUBLE_EQ(minimumJerk(0.5), 0.5);
  EXPECT_DOUBLE_EQ(minimumJerk(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(minimumJerk(2.0), 1.0);
}

TEST_F(RetargeterTest, DeltaModeAddsHumanDeltasToTheHomePosture) {
  Retargeter r = make(config_->settings);
  const Eigen::VectorXd home = r.homePosture();
  auto out = r.makeOutput();
  mocap::HumanSample s = standing();
  angle(s, Joint::kRightKnee).z() = 0.4;  // the first sample: latched
  angle(s, Joint::kL4L3).z() = 0.05;
  const double T = config_->settings.safety.approach_duration;
  ASSERT_TRUE(r.reset(home));
  r.step(input(0.0, &s), out);
  EXPECT_EQ(out.state, RetargetState::kApproaching);
  angle(s, Joint::kRightKnee).z() = 0.6;
  angle(s, Joint::kL4L3).z() = 0.07;
  angle(s, Joint::kL1T12).z() = 0.03;
  angle(s, Joint::kT9T8).z() = 0.01;
  for (double t = 0.01; t <= T + 0.05; t += 0.01) r.step(input(t, &s), out);
  EXPECT_EQ(out.state, RetargetState::kTracking);
  EXPECT_NEAR(out.q[joint("r_knee")], home[joint("r_knee")] - 0.2, 1e-12);                // -jRightKnee.z
  EXPECT_NEAR(out.q[joint("torso_pitch")], home[joint("torso_pitch")] + 0.02 + 0.03 + 0.01, 1e-12);
  EXPECT_NEAR(out.q[joint("l_knee")], home[joint("l_knee")], 1e-12);
  // Absolute mode: the human values themselves.
  RetargetSettings abs = config_->settings;
  abs.mode = JointMode::kAbsolute;
  Retargeter ra = make(abs);
  auto oa = ra.makeOutput();
  for (double t = 0.0; t <= T + 0.05; t += 0.01) ra.step(input(t, &s), oa);
  EXPECT_NEAR(oa.q[joint("r_knee")], -0.6, 1e-12);
  EXPECT_NEAR(oa.q[joint("torso_pitch")], 0.11, 1e-12);
  // Hybrid: absolute wrists, delta elsewhere.
  RetargetSettings hyb = config_->settings;
  hyb.mode = JointMode::kHybrid;
  Retargeter rh = make(hyb);
  auto oh = rh.makeOutput();
  angle(s, Joint::kRightWrist).y() = 0.3;  // r_wrist_prosup = +jRightWrist.y
  for (double t = 0.0; t <= T + 0.05; t += 0.01) rh.step(input(t, &s), oh);
  EXPECT_NEAR(oh.q[joint("r_wrist_prosup")], 0.3, 1e-12);
  EXPECT_NEAR(oh.q[joint("r_knee")], home[joint("r_knee")], 1e-12);  // no delta since the first sample
}

TEST_F(RetargeterTest, ApproachIsAMinimumJerkFromTheCurrentPosture) {
  RetargetSettings st = config_->settings;
  st.safety.approach_duration = 2.0;
  Retargeter r = make(st);
  const Eigen::VectorXd home = r.homePosture();
  Eigen::VectorXd current = home;
  current[joint("r_shoulder_roll")] += 0.5;
  current[joint("l_elbow")] += 0.4;
  current[joint("torso_yaw")] -= 0.3;
  ASSERT_TRUE(r.reset(current));
  auto out = r.makeOutput();
  const mocap::HumanSample s = standing();
  r.step(input(1.0, nullptr), out);  // no data yet: hold the current posture
  EXPECT_EQ(out.state, RetargetState::kWaiting);
  EXPECT_NEAR((out.q - current).norm(), 0.0, 1e-15);
  double previous = out.q[joint("r_shoulder_roll")];
  for (int k = 0; k <= 250; ++k) {
    const double t = 5.0 + 0.01 * k;
    r.step(input(t, &s), out);
    const double v = out.q[joint("r_shoulder_roll")];
    EXPECT_LE(v, previous + 1e-15);  // monotone towards the target
    previous = v;
    const double tau = (t - 5.0) / 2.0;
    const double sj = tau >= 1.0 ? 1.0 : tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau);
    // Delta mode, constant human: the target is the home posture.
    EXPECT_NEAR((out.q - (current + sj * (home - current))).norm(), 0.0, 1e-9) << "t " << t;
    if (k == 100) {
      EXPECT_NEAR(out.q[joint("l_elbow")], home[joint("l_elbow")] + 0.2, 1e-9);  // half way at T / 2
      EXPECT_NEAR(out.blend, 0.5, 1e-12);
    }
  }
  EXPECT_EQ(out.state, RetargetState::kTracking);
}

TEST_F(RetargeterTest, TimeoutHoldsThenReturnsHomeThenResumesWithAnApproach) {
  RetargetSettings st = config_->settings;
  st.mode = JointMode::kAbsolute;
  st.safety.approach_duration = 0.5;
  st.safety.timeout = 1.0;
  st.safety.return_duration = 2.0;
  Retargeter r = make(st);
  const Eigen::VectorXd home = r.homePosture();
  auto out = r.makeOutput();
  mocap::HumanSample s = standing();
  angle(s, Joint::kRightShoulder).x() = 1.2;  // r_shoulder_roll
  angle(s, Joint::kLeftKnee).z() = 0.8;      // l_knee = -0.8
  double t = 0.0;
  for (; t < 1.0; t += 0.01) r.step(input(t, &s), out);
  ASSERT_EQ(out.state, RetargetState::kTracking);
  const Eigen::VectorXd held = out.q;
  const double t_last = t - 0.01;
  EXPECT_NEAR(held[joint("r_shoulder_roll")], 1.2, 1e-12);
  // Silence shorter than the timeout: hold.
  r.step(input(t_last + 0.99, nullptr), out);
  EXPECT_EQ(out.state, RetargetState::kTracking);
  EXPECT_EQ(out.q, held);
  // Past the timeout: return home by min-jerk over 2 s.
  const double t_return = t_last + 1.01;
  r.step(input(t_return, nullptr), out);
  EXPECT_EQ(out.state, RetargetState::kReturning);
  EXPECT_EQ(r.counters().timeouts, 1);
  r.step(input(t_return + 1.0, nullptr), out);
  EXPECT_NEAR((out.q - 0.5 * (held + home)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(out.blend, 0.5, 1e-12);
  r.step(input(t_return + 2.0, nullptr), out);
  EXPECT_EQ(out.state, RetargetState::kHome);
  EXPECT_NEAR((out.q - home).norm(), 0.0, 1e-12);
  r.step(input(t_return + 10.0, nullptr), out);
  EXPECT_EQ(out.state, RetargetState::kHome);
  // Data again: approach from home.
  r.step(input(t_return + 11.0, &s), out);
  EXPECT_EQ(out.state, RetargetState::kApproaching);
  EXPECT_NEAR((out.q - home).norm(), 0.0, 1e-12);
  r.step(input(t_return + 11.25, &s), out);
  EXPECT_NEAR((out.q - 0.5 * (held + home)).norm(), 0.0, 1e-12);
  r.step(input(t_return + 11.5, &s), out);
  EXPECT_NEAR((out.q - held).norm(), 0.0, 1e-12);
}

TEST_F(RetargeterTest, TargetsAreClampedIntoTheLimitsWithTheMargin) {
  RetargetSettings st = config_->settings;
  st.mode = JointMode::kAbsolute;
  Retargeter r = make(st);
  const auto& lim = robot_->model->limits();
  const double margin = st.safety.limit_margin;
  ASSERT_GT(margin, 0.0);
  auto out = r.makeOutput();
  mocap::HumanSample s = standing();
  angle(s, Joint::kRightShoulder).x() = 3.5;   // r_shoulder_roll beyond 2.81
  angle(s, Joint::kLeftElbow).z() = -0.5;      // l_elbow below 0.26
  for (double t = 0.0; t < 3.5; t += 0.01) r.step(input(t, &s), out);
  ASSERT_EQ(out.state, RetargetState::kTracking);
  EXPECT_NEAR(out.q[joint("r_shoulder_roll")], lim.upper[joint("r_shoulder_roll")] - margin, 1e-12);
  EXPECT_NEAR(out.q[joint("l_elbow")], lim.lower[joint("l_elbow")] + margin, 1e-12);
  EXPECT_GT(r.counters().clamped, 0);
  for (int j = 0; j < robot_->model->nj(); ++j) {
    EXPECT_GE(out.q[j], lim.lower[j]);
    EXPECT_LE(out.q[j], lim.upper[j]);
  }
}

TEST_F(RetargeterTest, SpikesAreHeldCountedAndPersistentJumpsJoinedAtTheRecoveryRate) {
  RetargetSettings st = config_->settings;
  st.safety.approach_duration = 0.1;
  st.safety.spike_max_hold = 5;
  st.safety.recovery_rate = 2.0;
  Retargeter r = make(st);
  const Eigen::VectorXd home = r.homePosture();
  const int elbow = joint("r_elbow");
  auto out = r.makeOutput();
  mocap::HumanSample s = standing();
  double t = 0.0;
  for (int k = 0; k < 20; ++k, t += 0.01) r.step(input(t, &s), out);
  ASSERT_EQ(out.state, RetargetState::kTracking);
  // A one-sample spike of 0.8 rad: held.
  angle(s, Joint::kRightElbow).z() = 0.8;
  r.step(input(t, &s), out);
  t += 0.01;
  EXPECT_NEAR(out.q[elbow], home[elbow], 1e-12);
  EXPECT_EQ(r.counters().spikes, 1);
  EXPECT_EQ(r.spikeCounts()[static_cast<size_t>(elbow)], 1);
  // Back to normal, small motion accepted at once.
  angle(s, Joint::kRightElbow).z() = 0.1;
  r.step(input(t, &s), out);
  t += 0.01;
  EXPECT_NEAR(out.q[elbow], home[elbow] + 0.1, 1e-12);
  // A persistent jump of 0.9 rad: held for 5 samples, then joined at 2 rad/s (0.02 rad per 0.01 s sample).
  angle(s, Joint::kRightElbow).z() = 1.0;
  for (int k = 0; k < 5; ++k, t += 0.01) {
    r.step(input(t, &s), out);
    EXPECT_NEAR(out.q[elbow], home[elbow] + 0.1, 1e-12) << k;
  }
  EXPECT_EQ(r.counters().spikes, 6);
  for (int k = 1; k <= 3; ++k, t += 0.01) {
    r.step(input(t, &s), out);
    EXPECT_NEAR(out.q[elbow], home[elbow] + 0.1 + 0.02 * k, 1e-9) << k;
  }
  // Within the threshold again (0.9 - 0.06 > 0.5 still; after 20 more samples 0.44 < 0.5): accepted at once.
  for (int k = 0; k < 20; ++k, t += 0.01) r.step(input(t, &s), out);
  EXPECT_NEAR(out.q[elbow], home[elbow] + 1.0, 1e-9);
  EXPECT_EQ(r.counters().spikes, 6);
}

TEST_F(RetargeterTest, InvalidSamplesAreRejectedCountedAndTheOutputHeld) {
  Retargeter r = make(config_->settings);
  auto out = r.makeOutput();
  mocap::HumanSample s = standing();
  double t = 0.0;
  for (; t < 3.5; t += 0.01) r.step(input(t, &s), out);
  const Eigen::VectorXd held = out.q;
  mocap::HumanSample bad = s;
  angle(bad, Joint::kLeftKnee).z() = NAN;
  r.step(input(t, &bad), out);
  mocap::HumanSample none = s;
  none.has_joint_angles = false;
  r.step(input(t + 0.01, &none), out);
  EXPECT_EQ(r.counters().invalid_samples, 2);
  EXPECT_EQ(out.q, held);
  EXPECT_TRUE(out.q.allFinite());
  EXPECT_FALSE(out.fresh_sample);
  // An unused component may be NaN (jLeftBallFoot is not mapped).
  mocap::HumanSample unused = s;
  angle(unused, Joint::kLeftBallFoot).x() = NAN;
  r.step(input(t + 0.02, &unused), out);
  EXPECT_TRUE(out.fresh_sample);
  EXPECT_EQ(r.counters().invalid_samples, 2);
  // Non-finite robot posture for reset: refused.
  Eigen::VectorXd q = held;
  q[0] = NAN;
  EXPECT_FALSE(r.reset(q));
  EXPECT_FALSE(r.reset(Eigen::VectorXd::Zero(3)));
}

TEST_F(RetargeterTest, CartesianDeltasAreScaledAndExpressedInTheOperatorsHeading) {
  Retargeter r = make(config_->settings);
  auto out = r.makeOutput();
  r.step(input(0.0, nullptr), out);
  const Eigen::Vector3d head0 = out.head;
  const Eigen::Vector3d lhand0 = out.left_hand;
  const Eigen::Vector3d lfoot0 = out.left_foot;
  const double base0 = out.base_height;
  EXPECT_GT(base0, 0.3);
  // The operator faces +y: left foot at -x, right foot at +x.
  mocap::HumanSample s = standing();
  for (auto& p : s.segment_position) p = Eigen::Vector3d(-p.y(), p.x(), p.z());  // rotate the body by +90 deg
  double t = 0.0;
  r.step(input(t, &s), out);
  // Head 0.1 m forward (+y in the mocap world), left hand 0.2 m up, waist 0.2 m down (squat).
  mocap::HumanSample m = s;
  seg(m, Segment::kHead).y() += 0.1;
  seg(m, Segment::kLeftHand).z() += 0.2;
  for (Segment g : {Segment::kPelvis, Segment::kL5, Segment::kHead, Segment::kLeftHand, Segment::kLeftUpperArm,
                    Segment::kRightUpperArm, Segment::kLeftUpperLeg, Segment::kRightUpperLeg}) {
    seg(m, g).z() -= 0.2;
  }
  for (t = 0.01; t < 3.5; t += 0.01) r.step(input(t, &m), out);
  ASSERT_TRUE(out.has_cartesian);
  EXPECT_NEAR((out.head - (head0 + Eigen::Vector3d(0.545 * 0.1, 0.0, 0.0))).norm(), 0.0, 1e-12);
  EXPECT_NEAR((out.left_hand - (lhand0 + Eigen::Vector3d(0.0, 0.0, 0.509 * 0.2))).norm(), 0.0, 1e-12);
  // The feet did not move, the hips went down 0.2 with the waist: the feet rise by 0.2 relative to the hips.
  EXPECT_NEAR((out.left_foot - (lfoot0 + Eigen::Vector3d(0.0, 0.0, 0.485 * 0.2))).norm(), 0.0, 1e-12);
  EXPECT_NEAR(out.base_height, base0 - 0.457 * 0.2, 1e-12);
}

// The authors' chains (chain_origin limb_root): a hand's delta is scaled from the shoulder, and the trunk part is the
// forward kinematics of the joint targets (recomputed here from the output joints, independently of the retargeter's
// own kinematics); with chain_origin waist the same motion moves the hand target by the scaled waist->hand delta.
TEST_F(RetargeterTest, HandTargetsFollowTheShoulderWhereTheJointTargetsPutIt) {
  const model::RobotModel& model = *robot_->model;
  const auto& frames = robot_->description.frames;
  const Eigen::VectorXd& q_home = robot_->description.home->q;
  model::KinematicsData data(model);
  const Eigen::VectorXd v0 = Eigen::VectorXd::Zero(model.nv());
  auto vectors = [&](const Eigen::VectorXd& qj, const std::string& root) {
    Eigen::VectorXd q = q_home;
    q.tail(model.nj()) = qj;
    data.update(model, q, v0);
    const Eigen::Vector3d pw = data.framePose(model, model.frameId(frames.waist)).translation();
    return std::pair<Eigen::Vector3d, Eigen::Vector3d>(
        data.framePose(model, model.frameId(root)).translation() - pw,
        data.framePose(model, model.frameId(frames.left_hand)).translation() - pw);
  };
  const mocap::HumanSample s = standing();
  // The operator bends forward by 0.3 rad in the lumbar joints (torso_pitch) and leans the shoulder and hand 0.1 m
  // forward (+x): the shoulder -> hand vector stays, the waist -> hand vector moves.
  mocap::HumanSample m = s;
  angle(m, Joint::kL4L3).z() = 0.1;
  angle(m, Joint::kL1T12).z() = 0.1;
  angle(m, Joint::kT9T8).z() = 0.1;
  seg(m, Segment::kLeftUpperArm).x() += 0.1;
  seg(m, Segment::kLeftHand).x() += 0.1;
  for (const ChainOrigin origin : {ChainOrigin::kLimbRoot, ChainOrigin::kWaist}) {
    SCOPED_TRACE(toString(origin));
    RetargetSettings st = config_->settings;
    st.chain_origin = origin;
    Retargeter r = make(st);
    auto out = r.makeOutput();
    r.step(input(0.0, &s), out);
    const Eigen::Vector3d hand0 = out.left_hand;
    EXPECT_NEAR((hand0 - vectors(r.homePosture(), "l_shoulder_1").second).norm(), 0.0, 1e-12);
    for (double t = 0.01; t < 3.5; t += 0.01) r.step(input(t, &m), out);
    ASSERT_EQ(out.state, RetargetState::kTracking);
    EXPECT_NEAR(out.q[joint("torso_pitch")] - r.homePosture()[joint("torso_pitch")], 0.3, 1e-12);
    if (origin == ChainOrigin::kLimbRoot) {
      const Eigen::Vector3d trunk =
          vectors(out.q, "l_shoulder_1").first - vectors(r.homePosture(), "l_shoulder_1").first;
      EXPECT_GT(trunk.norm(), 0.02);  // the torso's pitch moves the robot's shoulder
      EXPECT_NEAR((out.left_hand - (hand0 + trunk)).norm(), 0.0, 1e-12);
      EXPECT_NEAR(r.humanDeltas()[1].norm(), 0.0, 1e-12);  // shoulder -> hand did not change
    } else {
      EXPECT_NEAR((out.left_hand - (hand0 + Eigen::Vector3d(0.509 * 0.1, 0.0, 0.0))).norm(), 0.0, 1e-12);
      EXPECT_NEAR((r.humanDeltas()[1] - Eigen::Vector3d(0.1, 0.0, 0.0)).norm(), 0.0, 1e-12);
    }
    // The head is scaled from the waist either way (it did not move), the feet's roots are fixed to the pelvis.
    EXPECT_NEAR(r.humanDeltas()[0].norm(), 0.0, 1e-12);
  }
  // An unknown root frame is an error naming it.
  RetargetSettings st = config_->settings;
  st.limb_roots.left_arm = "l_shoulderr_1";
  EXPECT_THROW(make(st), locoman::UnknownNameError);
  st.limb_roots.left_arm.clear();
  EXPECT_THROW(make(st), std::invalid_argument);
}

TEST_F(RetargeterTest, CoMReferenceIsTheHumanOffsetBetweenTheRobotFeet) {
  Retargeter r = make(config_->settings);
  auto out = r.makeOutput();
  mocap::HumanSample s = standing();
  // Human feet at y = +-0.15 (0.3 apart): CoM 0.075 m to the right of the left foot and 0.03 m forward.
  s.com = {0.03, 0.075, 1.0};
  double t = 0.0;
  for (; t < 3.5; t += 0.01) r.step(input(t, &s), out);
  ASSERT_TRUE(out.has_com);
  EXPECT_NEAR(out.com_offset.x(), 0.25, 1e-12);
  EXPECT_NEAR(out.com_offset.y(), 0.1, 1e-12);
  // Robot soles at y = +-0.07: 0.25 of the way from left to right, forward 0.1 * 0.14.
  EXPECT_NEAR(out.com.x(), 0.014, 1e-12);
  EXPECT_NEAR(out.com.y(), 0.07 - 0.25 * 0.14, 1e-12);
  // Constant since the end of the approach (3 s): the filtered velocity has decayed by exp(-0.5 / 0.05).
  EXPECT_NEAR(out.com_velocity.norm(), 0.0, 1e-6);
  // Half way through the approach the offset is half way from the home posture's.
  Retargeter r2 = make(config_->settings);
  auto o2 = r2.makeOutput();
  r2.step(input(0.0, &s), o2);
  r2.step(input(0.5 * config_->settings.safety.approach_duration, &s), o2);
  EXPECT_NEAR((o2.com_offset - 0.5 * (r2.homeComOffset() + Eigen::Vector2d(0.25, 0.1))).norm(), 0.0, 1e-12);
  // The home CoM lies between the home soles.
  EXPECT_GT(r2.homeComOffset().x(), 0.3);
  EXPECT_LT(r2.homeComOffset().x(), 0.7);
}

TEST_F(RetargeterTest, ConfigureRejectsBadSettings) {
  RetargetSettings st = config_->settings;
  st.safety.approach_duration = 0.0;
  EXPECT_THROW(make(st), std::invalid_argument);
  st = config_->settings;
  st.joint_map.entries.push_back(st.joint_map.entries.front());
  EXPECT_THROW(make(st), std::invalid_argument);
  st = config_->settings;
  st.joint_map.entries.front().robot_joint = "no_such_joint";
  EXPECT_THROW(make(st), locoman::UnknownNameError);
  st = config_->settings;
  st.safety.limit_margin = 2.0;
  EXPECT_THROW(make(st), std::invalid_argument);
  Retargeter r;
  EXPECT_THROW(r.configure(config_->settings, *robot_->model, robot_->description.frames, Eigen::VectorXd::Zero(3)),
               std::invalid_argument);
}

}  // namespace
}  // namespace locoman::retarget
