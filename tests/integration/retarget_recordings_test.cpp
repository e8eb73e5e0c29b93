// The low-level mode in closed loop in DART: every shipped Xsens recording replayed through retargeting, the LIP
// stabiliser and the whole-body controller (problems/icub/retarget.yaml).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "retarget_sim_support.hpp"

namespace locoman::sim {
namespace {

using namespace testing_support;  // NOLINT
namespace fs = std::filesystem;

class RecordingInClosedLoop : public ::testing::TestWithParam<const char*> {};

TEST_P(RecordingInClosedLoop, StandsWithinLimitsAndSupport) {
  const auto samples = recording(GetParam());
  ASSERT_GT(samples.size(), 100u);
  const LoopRun run = replay(samples);
  const RetargetSummary& s = run.summary;
  const auto& c = config();
  EXPECT_FALSE(s.fell) << s.fall_reason << " at " << s.fall_time << " s";
  EXPECT_NEAR(s.duration, c.settings.settle_time + samples.back().t + c.settings.hold_after, 0.011);
  EXPECT_GT(s.worst_position_margin, 0.0);  // measured joints inside the URDF limits
  EXPECT_GE(s.zmp_in_support_share, 0.95);
  // Recomputed from the log: the ticks whose every physics step had the ZMP inside the support.
  const auto inside =
      std::count_if(run.log.begin(), run.log.end(), [](const auto& r) { return r.walk.zmp_in_support; });
  EXPECT_GE(static_cast<double>(inside), 0.95 * static_cast<double>(run.log.size()));
  EXPECT_EQ(s.controller_failures, 0);
  EXPECT_EQ(s.retarget.invalid_samples, 0);
  // Every sample was used (the player gives the newest one of a tick: at most one per tick is dropped).
  EXPECT_GT(s.retarget.samples, static_cast<long>(0.6 * static_cast<double>(samples.size())));
  // The stabilised command stays in the support polygon of the feet in contact; the measured CoM follows it.
  EXPECT_LT(s.com_rms_error, 0.02);
  for (const auto& r : run.log) {
    ASSERT_TRUE(r.walk.com.allFinite());
    ASSERT_TRUE(r.walk.zmp_ref.allFinite());
  }
  std::printf("[ %s ] fell %s, ZMP share %.4f, CoM error rms %.4f m (to the retargeted xy %.4f m), "
              "joint margin %.4f rad\n",
              GetParam(), s.fell ? "yes" : "no", s.zmp_in_support_share, s.com_rms_error, s.com_retarget_rms_error,
              s.worst_position_margin);
}

// Two executables share the seven recordings (each stays under ~20 s): LOCOMAN_RECORDINGS_PART 1 or 2.
#if LOCOMAN_RECORDINGS_PART == 1
INSTANTIATE_TEST_SUITE_P(Recordings, RecordingInClosedLoop, ::testing::Values("N-squat", "N-shift", "N-oneFoot"));
#else
INSTANTIATE_TEST_SUITE_P(Recordings, RecordingInClosedLoop,
                         ::testing::Values("T-N", "Nupperbody", "Ntorso", "Tbottle"));
#endif

#if LOCOMAN_RECORDINGS_PART == 2
// The control case of the estimate (issue 16: "the estimator replaced by a biased one"): T-N replayed with the
// base's roll estimate 0.08 rad off (the measured CoM seems 4 cm to the side at iCub's CoM height). The stabiliser
// then holds the true CoM that far from the retargeted one, which the criteria above refuse (CoM error under 2 cm
// RMS, the ZMP in the support, no fall).
TEST(RetargetSim, OnABiasedEstimateTheCriteriaFail) {
  RetargetSimSettings settings = config().settings;
  ASSERT_TRUE(settings.estimation.enabled && settings.estimation.feedback);
  settings.estimation.tilt_bias = Eigen::Vector2d(0.08, 0.0);
  const LoopRun run = replay(recording("T-N"), settings);
  const RetargetSummary& s = run.summary;
  std::printf("[ T-N, biased estimate ] fell %d (%.2f s), ZMP share %.4f, CoM error rms %.4f m\n", s.fell,
              s.fall_time, s.zmp_in_support_share, s.com_rms_error);
  EXPECT_TRUE(s.fell || s.com_rms_error >= 0.02 || s.zmp_in_support_share < 0.95);
}
#endif

#if LOCOMAN_RECORDINGS_PART == 1
// N-oneFoot: the operator moves onto the left leg and lifts the right foot 20 cm. The robot moves its CoM over the
// left sole, releases the right foot once its measured CoM is 2 cm inside the left footprint and stands on the left
// leg until the end of the run (the operator never puts the foot down again): no fall, the measured CoM over the
// stance sole, the ZMP inside the support polygon of the feet in contact (the stance sole on one leg).
TEST(RetargetSim, NOneFootStandsOnOneLeg) {
  const LoopRun run = replay(recording("N-oneFoot"));
  const RetargetSummary& s = run.summary;
  EXPECT_FALSE(s.fell) << s.fall_reason;
  EXPECT_GT(s.single_support_time, 1.0);
  EXPECT_GE(s.foot_releases, 1);
  EXPECT_GE(s.zmp_in_support_share, 0.95);
  // Recomputed from the log: on one leg the measured CoM is over the stance sole (its simulated pose and the
  // robot's sole rectangle), and where the operator's right foot is down again the robot's is too.
  const auto& sole = config().settings.sole;
  int one_leg = 0, over = 0, operator_down = 0, robot_down = 0;
  for (std::size_t k = 0; k < run.log.size(); ++k) {
    const auto& r = run.log[k];
    if (r.support[0] == r.support[1]) continue;
    ++one_leg;
    const int side = r.support[0] ? 0 : 1;
    const Eigen::Vector3d c = run.world_T_sole[k][side].inverse() * r.walk.com;  // CoM in the stance sole frame
    const Eigen::Vector2d d = c.head<2>() - sole.centreFor(side == 0);
    over += std::abs(d.x()) <= 0.5 * sole.length && std::abs(d.y()) <= 0.5 * sole.width ? 1 : 0;
  }
  for (std::size_t k = run.log.size() / 2; k < run.log.size(); ++k) {
    if (run.log[k].human_lifted[1]) continue;
    ++operator_down;
    robot_down += run.log[k].support[1] ? 1 : 0;
  }
  std::printf("[ N-oneFoot ] %d ticks on one leg, CoM over the sole in %d; second half: operator's right foot down "
              "in %d ticks, the robot's in %d\n", one_leg, over, operator_down, robot_down);
  EXPECT_GT(one_leg, 100);
  EXPECT_GE(over, one_leg * 95 / 100);
  // The operator keeps the right foot up to the end of the recording (as the support rule sees it), and the robot
  // stays on its left leg from the release on (7.28 s).
  EXPECT_EQ(operator_down, 0);
  EXPECT_EQ(robot_down, 0);
  EXPECT_GT(s.single_support_time, 7.0);
}

// Issue 16: the operator stands on one leg and puts the foot down as the recording ends. N-oneFoot cut so: its
// last 0.3 s bring the operator's right foot back to its initial height above the left one (so the support rule
// sees it down at the last samples), then 3 s of hold. The robot's right foot is still coming down when the
// controller's reference foot reaches the ground: a support polygon of the controller's contacts widens to both
// feet while that foot is in the air (30 ticks measured: the control case); the polygon of the measured contacts
// does not (at most the one tick of the log's measurement lag). This cut does not make the former rule fall (the
// held-out recording did, 1.3 s after its last sample); the test asserts the rule, not the fall.
TEST(RetargetSim, OperatorPutsTheFootDownAsTheRecordingEnds) {
  std::vector<mocap::HumanSample> samples = recording("N-oneFoot");
  ASSERT_FALSE(samples.empty());
  ASSERT_TRUE(samples.front().has_segment_poses);
  const auto L = static_cast<size_t>(mocap::Segment::kLeftFoot), R = static_cast<size_t>(mocap::Segment::kRightFoot);
  const double dz0 = samples.front().segment_position[R].z() - samples.front().segment_position[L].z();
  const double t_end = samples.back().t;
  int lowered = 0;
  for (auto& h : samples) {
    if (h.t < t_end - 0.3) continue;
    const double lambda = std::min(1.0, (h.t - (t_end - 0.3)) / 0.2);  // down within 0.2 s, then held
    const double target = h.segment_position[L].z() + dz0;
    h.segment_position[R].z() += lambda * (target - h.segment_position[R].z());
    h.has_foot_contacts = false;
    ++lowered;
  }
  ASSERT_GT(lowered, 10);
  RetargetSimSettings settings = config().settings;
  settings.hold_after = 3.0;
  settings.support.polygon_from_measured_contacts = true;  // retarget.yaml keeps the former rule (its comment)
  const LoopRun fixed = replay(samples, settings);
  settings.support.polygon_from_measured_contacts = false;
  const LoopRun former = replay(samples, settings);
  // Ticks in which the stabiliser's support (its polygon's bounding box) holds a foot that is not measured in
  // contact: the sole frame of a foot in the air inside the box.
  auto widened = [](const LoopRun& run) {
    int n = 0;
    for (std::size_t k = 0; k < run.log.size(); ++k) {
      const auto& r = run.log[k];
      if (!r.support_lower.allFinite()) continue;
      for (int side = 0; side < 2; ++side) {
        if (r.walk.contact[side]) continue;
        const Eigen::Vector2d p = run.world_T_sole[k][static_cast<std::size_t>(side)].translation().head<2>();
        if ((p.array() >= r.support_lower.array()).all() && (p.array() <= r.support_upper.array()).all()) ++n;
      }
    }
    return n;
  };
  const int widened_fixed = widened(fixed), widened_former = widened(former);
  std::printf("[ foot down at the end ] measured-contact polygon: fell %d (%.2f s), %d ticks with a foot in the air "
              "in the support; controller-contact polygon: fell %d (%.2f s), %d ticks; recording ends at %.2f s\n",
              fixed.summary.fell, fixed.summary.fall_time, widened_fixed, former.summary.fell,
              former.summary.fall_time, widened_former, t_end);
  EXPECT_FALSE(fixed.summary.fell) << fixed.summary.fall_reason << " at " << fixed.summary.fall_time;
  ASSERT_FALSE(fixed.log.empty());
  EXPECT_TRUE(fixed.log.back().support[0] && fixed.log.back().support[1]);  // both feet down at the end
  // The log's contacts are measured at the end of a tick, the polygon's at its start: one tick of lag at a touchdown.
  EXPECT_LE(widened_fixed, 1);
  EXPECT_GE(widened_former, 10) << "the control case (the former rule) should widen the support to a foot in the air";
}

#endif

}  // namespace
}  // namespace locoman::sim
