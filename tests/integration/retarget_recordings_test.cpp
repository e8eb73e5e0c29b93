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
// Not yet: N-oneFoot stands (above), but in double support. With the lateral offset limited to [0.15, 0.85] in
// double support the robot's CoM never gets 3 cm inside the left footprint, so the right foot is not released;
// released earlier (support.com_margin 0.005), the robot falls forward over the left toe 1.3 s later with either
// stabiliser state (README, "Low-level mode in closed loop"). Disabled until it stands on one leg.
TEST(RetargetSim, DISABLED_NOneFootStandsOnOneLeg) {
  RetargetSimSettings settings = config().settings;
  settings.support.com_margin = 0.005;
  const LoopRun run = replay(recording("N-oneFoot"), settings);
  EXPECT_FALSE(run.summary.fell) << run.summary.fall_reason;
  EXPECT_GT(run.summary.single_support_time, 1.0);
  EXPECT_GE(run.summary.zmp_in_support_share, 0.95);
}

#endif

}  // namespace
}  // namespace locoman::sim
