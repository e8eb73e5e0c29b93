// The low-level mode in closed loop in DART: the operator's weight shift followed laterally (both stabiliser
// variants), the allocation-free control tick, the live pipeline on loopback, the command line's files and exit
// codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "locoman/core/error.hpp"
#include "locoman/io/retarget_sim_config.hpp"
#include "locoman/mocap/mxtp_network.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/retargeting.hpp"
#include "retarget_sim_support.hpp"
#include "test_paths.hpp"

namespace locoman::sim {
namespace {

using namespace testing_support;  // NOLINT
namespace fs = std::filesystem;

// The operator moves onto the right foot (o from 0.45 to ~0.85): the robot's measured CoM y follows the
// retargeted reference, with the stabiliser on the command state (the default) and on the measured state (the
// paper's corrector).
class WeightShift : public ::testing::TestWithParam<StabilizerState> {};

TEST_P(WeightShift, IsFollowedLaterally) {
  RetargetSimSettings settings = config().settings;
  settings.stabilizer_state = GetParam();
  const LoopRun run = replay(recording("N-shift"), settings);
  ASSERT_FALSE(run.summary.fell) << run.summary.fall_reason;
  std::vector<double> measured, retargeted;
  double min_y = 1e9, max_error = 0.0;
  for (const auto& r : run.log) {
    if (r.state != retarget::RetargetState::kTracking) continue;
    measured.push_back(r.walk.com.y());
    retargeted.push_back(r.com_retarget.y());
    min_y = std::min(min_y, r.walk.com.y());
    max_error = std::max(max_error, std::abs(r.walk.com.y() - r.com_retarget.y()));
  }
  ASSERT_GT(measured.size(), 300u);
  const double rho = correlation(measured, retargeted);
  EXPECT_GT(rho, 0.8);
  // The robot's CoM goes most of the way to its right sole (y = -0.07), not just a few millimetres, and stays
  // within a centimetre of the reference.
  EXPECT_LT(min_y, -0.035);
  EXPECT_LT(max_error, 0.01);
  EXPECT_GE(run.summary.zmp_in_support_share, 0.95);
  EXPECT_GT(run.summary.worst_position_margin, 0.0);
  std::printf("[ N-shift, stabiliser on the %s state ] lateral correlation %.4f, CoM y down to %.4f m, max |y error| "
              "%.4f m, ZMP share %.4f, stabiliser saturated %ld ticks\n",
              toString(GetParam()), rho, min_y, max_error, run.summary.zmp_in_support_share,
              run.summary.stabilizer_saturated);
}

INSTANTIATE_TEST_SUITE_P(StabilizerStates, WeightShift,
                         ::testing::Values(StabilizerState::kCommand, StabilizerState::kMeasured),
                         [](const auto& param_info) { return std::string(toString(param_info.param)); });

TEST(RetargetSim, TickIsAllocationFree) {
  if (!locoman::testing::allocationCountingAvailable()) GTEST_SKIP() << "allocation counting unavailable";
  const auto samples = recording("T-N");
  const auto& c = config();
  RetargetingSimulation loop(*c.robot.model, c.settings);
  SamplePlayer player(samples, 0.0);
  ASSERT_TRUE(loop.tick(player.next(loop.time())));
  // The control half of each tick (what runs on a robot) allocates nothing; DART's physics steps do, so they run
  // outside the count.
  std::size_t allocations = 0;
  auto control = [&](const mocap::HumanSample* h) {
    bool ok = false;
    {
      locoman::testing::ScopedAllocationCount count;
      ok = loop.control(h);
      allocations += count.count();
    }
    return ok && loop.advance();
  };
  for (int k = 0; k < 150; ++k) ASSERT_TRUE(control(player.next(loop.time())));
  mocap::HumanSample bad = samples[10];
  bad.joint_angles[3].x() = NAN;  // an invalid sample is rejected without allocating
  ASSERT_TRUE(control(&bad));
  for (int k = 0; k < 50; ++k) ASSERT_TRUE(control(nullptr));  // no data
  EXPECT_EQ(allocations, 0u);
  EXPECT_FALSE(loop.advance());  // advance() needs a control() before it
  EXPECT_EQ(loop.retargeter().counters().invalid_samples, 1);
}

TEST(RetargetSim, LiveStreamOnLoopbackThenTheStreamStops) {
  const auto samples = recording("T-N");
  const auto& c = config();
  mocap::mxtp::ReceiverSettings rs;
  rs.bind.port = 0;  // any free port
  rs.skip_to_latest = true;
  mocap::mxtp::Receiver receiver(rs);
  RetargetingSimulation loop(*c.robot.model, c.settings);
  mocap::mxtp::ReplayResult sent;
  std::thread sender_thread([&] {
    mocap::mxtp::Sender sender(mocap::mxtp::Endpoint{"127.0.0.1", receiver.port()});
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    // Garbage and an oversized datagram before the stream: counted and dropped by the receiver.
    const std::vector<std::uint8_t> garbage(40, 0xAB), oversized(6000, 0x4D);
    sender.sendRaw(garbage);
    sender.sendRaw(oversized);
    sent = mocap::mxtp::replay(samples, sender);  // real time: 4 s, beyond the 3 s approach
  });
  TeleopOptions to;
  to.duration = 0.0;  // until the stream has stopped and the robot is home
  to.real_time = true;
  std::vector<RetargetSample> log;
  const TeleopResult r = runTeleop(loop, receiver, to, [&](const RetargetSample& s) { log.push_back(s); });
  sender_thread.join();
  EXPECT_FALSE(r.fell) << loop.summary().fall_reason;
  EXPECT_TRUE(r.stream_stopped);
  EXPECT_GT(r.samples, static_cast<long>(0.5 * static_cast<double>(sent.samples_sent)));
  EXPECT_GE(receiver.statistics().garbage + receiver.statistics().oversized, 2u);
  EXPECT_EQ(loop.retargeter().state(), retarget::RetargetState::kHome);
  EXPECT_EQ(loop.retargeter().counters().timeouts, 1);
  // The stream was tracked, then the timeout returned the robot home: its joints are back at the home posture.
  const auto tracked = std::count_if(log.begin(), log.end(),
                                     [](const auto& s) { return s.state == retarget::RetargetState::kTracking; });
  EXPECT_GT(tracked, 50);
  const auto& home = loop.retargeter().homePosture();
  const int roll = c.robot.model->jointIndex("r_shoulder_roll");
  const Eigen::VectorXd q_end = [&] {
    Eigen::VectorXd q(c.robot.model->nq()), v(c.robot.model->nv());
    loop.simulator().state(q, v);
    return q;
  }();
  EXPECT_NEAR(q_end[7 + roll], home[roll], 0.05);
  const RetargetSummary sum = loop.summary();
  EXPECT_GT(sum.worst_position_margin, 0.0);
  EXPECT_GE(sum.zmp_in_support_share, 0.95);
}

}  // namespace
}  // namespace locoman::sim
