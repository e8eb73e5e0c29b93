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

#endif

}  // namespace
}  // namespace locoman::sim
