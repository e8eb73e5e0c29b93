// The joint map and the retargeter on the authors' real Xsens recordings: known poses give the expected iCub
// arm angles (signs), the squat bends the knees the iCub way (negative), the weight shift moves the CoM
// reference towards the right sole, every recording stays within the joint limits, and the step allocates
// nothing.
#include <gtest/gtest.h>

#include <algorithm>

#include "alloc_counter.hpp"
#include "locoman/io/retarget_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/retarget/retargeter.hpp"
#include "recording_reader.hpp"

namespace locoman::retarget {
namespace {

class RecordingsTest : public ::testing::Test {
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
  Retargeter make(JointMode mode) {
    RetargetSettings s = config_->settings;
    s.mode = mode;
    Retargeter r;
    r.configure(s, *robot_->model, robot_->description.frames, robot_->description.home->q);
    return r;
  }
  std::vector<mocap::HumanSample> load(const std::string& name) {
    auto v = testing::readRecording(name);
    EXPECT_GT(v.size(), 100u) << "recording " << name << " missing or short in " << testing::recordingsDir();
    return v;
  }
  // Absolute-mode robot value of a joint for one sample (the joint map itself, before any safety layer).
  double mapped(const mocap::HumanSample& s, const std::string& robot_joint) {
    for (const auto& e : config_->settings.joint_map.entries) {
      if (e.robot_joint == robot_joint) return evaluate(e.terms, s);
    }
    ADD_FAILURE() << robot_joint << " not mapped";
    return NAN;
  }
  // Replays a recording at its own timestamps; returns the outputs (one per sample).
  std::vector<RetargetOutput> replay(Retargeter& r, const std::vector<mocap::HumanSample>& v) {
    std::vector<RetargetOutput> outs;
    auto out = r.makeOutput();
    const auto& home = robot_->description.home->q;
    auto data = robot_->model->createData();
    data.update(*robot_->model, home, Eigen::VectorXd::Zero(robot_->model->nv()));
    RetargetInput in;
    in.left_sole = data.framePose(*robot_->model, robot_->model->frameId("l_sole")).translation().head<2>();
    in.right_sole = data.framePose(*robot_->model, robot_->model->frameId("r_sole")).translation().head<2>();
    for (const auto& s : v) {
      in.t = s.t;
      in.sample = &s;
      r.step(in, out);
      outs.push_back(out);
    }
    return outs;
  }
  int joint(const char* name) const { return robot_->model->jointIndex(name); }
  static io::Robot* robot_;
  static io::RetargetConfig* config_;
};
io::Robot* RecordingsTest::robot_ = nullptr;
io::RetargetConfig* RecordingsTest::config_ = nullptr;

TEST_F(RecordingsTest, TPoseAndNPoseGiveTheExpectedShoulderRoll) {
  const auto tn = load("T-N");
  const auto squat = load("N-squat");
  ASSERT_FALSE(tn.empty());
  ASSERT_FALSE(squat.empty());
  // T-pose (arms horizontal, abducted ~ 80 deg): iCub shoulder roll (0 .. 2.81 rad, + abducts) ~ 1.4 rad.
  for (const char* j : {"l_shoulder_roll", "r_shoulder_roll"}) {
    EXPECT_GT(mapped(tn.front(), j), 1.2) << j;
    EXPECT_LT(mapped(tn.front(), j), 1.6) << j;
    // N-pose (arms down, slightly away from the body).
    EXPECT_GT(mapped(squat.front(), j), 0.1) << j;
    EXPECT_LT(mapped(squat.front(), j), 0.35) << j;
    // T-N goes from T to N.
    EXPECT_LT(mapped(tn.back(), j), 0.35) << j;
  }
  // Arms down, straight: iCub shoulder pitch near 0 (negative raises the arm forward), elbows nearly straight
  // (the human ~ 2-6 deg of flexion; iCub's elbow range starts at 0.26 rad).
  for (const char* j : {"l_shoulder_pitch", "r_shoulder_pitch"}) EXPECT_NEAR(mapped(squat.front(), j), 0.0, 0.15);
  for (const char* j : {"l_elbow", "r_elbow"}) EXPECT_NEAR(mapped(squat.front(), j), 0.0, 0.15);
  // Through the retargeter in absolute mode (after the approach): clamped into [0.26 + margin, ...] for the
  // elbows, the rolls as mapped.
  Retargeter r = make(JointMode::kAbsolute);
  std::vector<mocap::HumanSample> held(400, tn.front());
  for (size_t k = 0; k < held.size(); ++k) held[k].t = 0.01 * static_cast<double>(k);
  const auto outs = replay(r, held);
  EXPECT_EQ(outs.back().state, RetargetState::kTracking);
  EXPECT_NEAR(outs.back().q[joint("r_shoulder_roll")], mapped(tn.front(), "r_shoulder_roll"), 1e-12);
  EXPECT_NEAR(outs.back().q[joint("r_elbow")],
              robot_->model->limits().lower[joint("r_elbow")] + config_->settings.safety.limit_margin, 1e-12);
}

TEST_F(RecordingsTest, SquatBendsTheKneesNegativeAndTheHipsPositive) {
  const auto v = load("N-squat");
  ASSERT_FALSE(v.empty());
  double min_knee_r = 0.0;
  double min_knee_l = 0.0;
  double max_hip = 0.0;
  for (const auto& s : v) {
    min_knee_r = std::min(min_knee_r, mapped(s, "r_knee"));
    min_knee_l = std::min(min_knee_l, mapped(s, "l_knee"));
    max_hip = std::max(max_hip, mapped(s, "r_hip_pitch"));
  }
  // The squat reaches ~ 114 deg of knee flexion: iCub's knees bend negative ([-2.16, 0.07] rad).
  EXPECT_LT(min_knee_r, -1.5);
  EXPECT_LT(min_knee_l, -1.5);
  EXPECT_GT(max_hip, 0.8);  // hip flexion: iCub hip pitch positive
  // Delta mode from the home posture: the knee goes below the home knee by about the same amount, and the
  // retargeted base height drops.
  Retargeter r = make(JointMode::kDelta);
  const auto outs = replay(r, v);
  const double home_knee = r.homePosture()[joint("r_knee")];
  double min_out = 0.0;
  double min_base = 1e9;
  for (const auto& o : outs) {
    min_out = std::min(min_out, o.q[joint("r_knee")]);
    min_base = std::min(min_base, o.base_height);
  }
  EXPECT_LT(min_out, home_knee - 1.0);
  EXPECT_LT(min_base, outs.front().base_height - 0.1);  // the operator's pelvis drops 0.4 m; x 0.457
}

TEST_F(RecordingsTest, WeightShiftMovesTheCoMReferenceTowardsTheRightSole) {
  const auto v = load("N-shift");
  ASSERT_FALSE(v.empty());
  Retargeter r = make(JointMode::kDelta);
  const auto outs = replay(r, v);
  double min_o = 1e9;
  double max_o = -1e9;
  double min_y = 1e9;
  for (const auto& o : outs) {
    if (!o.has_com || o.state != RetargetState::kTracking) continue;
    min_o = std::min(min_o, o.com_offset.x());
    max_o = std::max(max_o, o.com_offset.x());
    min_y = std::min(min_y, o.com.y());
  }
  // The operator starts between the feet and moves onto the right foot (o -> 1).
  EXPECT_LT(min_o, 0.65);
  EXPECT_GT(max_o, 0.8);
  EXPECT_LT(min_y, -0.03);  // the robot's right sole is at y ~ -0.07
}

TEST_F(RecordingsTest, EveryRecordingStaysWithinTheJointLimitsInEveryMode) {
  const auto& lim = robot_->model->limits();
  for (const char* name : {"N-squat", "N-shift", "N-oneFoot", "T-N", "Nupperbody", "Ntorso", "Tbottle"}) {
    const auto v = load(name);
    for (const JointMode mode : {JointMode::kDelta, JointMode::kAbsolute, JointMode::kHybrid}) {
      Retargeter r = make(mode);
      const auto outs = replay(r, v);
      for (const auto& o : outs) {
        ASSERT_TRUE(o.q.allFinite()) << name;
        for (int j = 0; j < robot_->model->nj(); ++j) {
          ASSERT_GE(o.q[j], lim.lower[j]) << name << " " << robot_->model->jointNames()[static_cast<size_t>(j)];
          ASSERT_LE(o.q[j], lim.upper[j]) << name << " " << robot_->model->jointNames()[static_cast<size_t>(j)];
        }
      }
      EXPECT_EQ(r.counters().invalid_samples, 0) << name;
      EXPECT_EQ(r.counters().samples, static_cast<long>(v.size())) << name;
    }
  }
}

TEST_F(RecordingsTest, StepIsAllocationFree) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting unavailable (sanitizer)";
  auto v = load("Nupperbody");
  ASSERT_FALSE(v.empty());
  v[100].joint_angles[3].x() = NAN;  // an invalid sample
  v[200].joint_angles[15].z() += 1.0;  // a spike
  Retargeter r = make(JointMode::kHybrid);
  auto out = r.makeOutput();
  RetargetInput in;
  in.left_sole = {0.0, 0.07};
  in.right_sole = {0.0, -0.07};
  testing::ScopedAllocationCount count;
  for (const auto& s : v) {
    in.t = s.t;
    in.sample = &s;
    r.step(in, out);
  }
  // Then a timeout, the return home, and a resumption.
  const double t_end = v.back().t;
  for (int k = 1; k < 600; ++k) {
    in.t = t_end + 0.01 * k;
    in.sample = nullptr;
    r.step(in, out);
  }
  in.t = t_end + 7.0;
  in.sample = &v.front();
  r.step(in, out);
  EXPECT_EQ(count.count(), 0u);
  EXPECT_EQ(r.counters().timeouts, 1);
  EXPECT_EQ(r.counters().invalid_samples, 1);
  EXPECT_GE(r.counters().spikes, 1);
  EXPECT_EQ(out.state, RetargetState::kApproaching);
}

}  // namespace
}  // namespace locoman::retarget
