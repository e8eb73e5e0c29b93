// The low-level mode in closed loop in DART: the operator's weight shift followed laterally (both stabiliser
// variants), the allocation-free control tick, the live pipeline on loopback, the command line's files and exit
// codes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "locoman/core/error.hpp"
#include "locoman/experiment/retarget_sim_config.hpp"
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

const std::vector<mocap::HumanSample>& recordingSamples(const std::string& name) {
  static std::map<std::string, std::vector<mocap::HumanSample>> cache;
  auto it = cache.find(name);
  if (it == cache.end()) it = cache.emplace(name, recording(name)).first;
  return it->second;
}

// The live pipeline on loopback, driven by a clock the test controls: the clock also plays the stream (each
// sample is sent over UDP when the clock passes its time code), so what the loop receives does not depend on how
// fast the host is. `work_per_tick` adds that much clock time to every tick's computation: 0 is a host that keeps
// real time, 0.025 s a host 2.5 times too slow for the 10 ms period.
class StreamClock final : public TeleopClock {
 public:
  StreamClock(const std::vector<mocap::HumanSample>& samples, std::uint16_t port, double start)
      : samples_(samples), sender_(mocap::mxtp::Endpoint{"127.0.0.1", port}), start_(start) {}
  double now() noexcept override { return now_; }
  // The loop polls once per tick, after this: the samples sent since the last poll arrive together, and the
  // receiver gives the loop the newest of them.
  void sleepUntil(double t) noexcept override {
    now_ = std::max(now_, t);
    pump();
    expected_stale_ += std::max(0L, since_poll_ - 1);
    since_poll_ = 0;
  }
  void work(double seconds) noexcept {
    now_ += seconds;
    pump();
  }
  [[nodiscard]] long sent() const noexcept { return static_cast<long>(next_); }
  [[nodiscard]] long expectedStale() const noexcept { return expected_stale_; }
  [[nodiscard]] std::uint64_t sendErrors() const noexcept { return sender_.sendErrors(); }

 private:
  void pump() noexcept {
    if (!junk_sent_) {  // garbage and an oversized datagram before the stream: counted and dropped
      const std::vector<std::uint8_t> garbage(40, 0xAB), oversized(6000, 0x4D);
      sender_.sendRaw(garbage);
      sender_.sendRaw(oversized);
      junk_sent_ = true;
    }
    while (next_ < samples_.size() && start_ + samples_[next_].t <= now_) {
      sender_.send(samples_[next_], static_cast<std::uint32_t>(next_));
      ++next_;
      ++since_poll_;
    }
  }
  const std::vector<mocap::HumanSample>& samples_;
  mocap::mxtp::Sender sender_;
  double start_ = 0.0;
  double now_ = 0.0;
  std::size_t next_ = 0;
  long since_poll_ = 0;
  long expected_stale_ = 0;
  bool junk_sent_ = false;
};

struct LiveRun {
  TeleopResult result;
  std::vector<RetargetSample> log;
  long sent = 0;
  long expected_stale = 0;  // from the schedule: samples sent between two polls, less the newest
  mocap::mxtp::ReceiverStatistics receiver;
  RetargetSummary summary;
  double shoulder_roll_end = 0.0, shoulder_roll_home = 0.0;
  retarget::RetargetState state = retarget::RetargetState::kWaiting;
  retarget::RetargetCounters counters;
};

LiveRun runLive(double work_per_tick) {
  const auto& samples = recordingSamples("T-N");
  const auto& c = config();
  mocap::mxtp::ReceiverSettings rs;
  rs.bind.port = 0;  // any free port
  rs.skip_to_latest = true;
  mocap::mxtp::Receiver receiver(rs);
  RetargetingSimulation loop(*c.robot.model, c.settings);
  StreamClock clock(samples, receiver.port(), 0.3);
  TeleopOptions to;
  to.duration = 0.0;  // until the stream has stopped and the robot is home
  to.real_time = true;
  to.clock = &clock;
  LiveRun run;
  run.result = runTeleop(loop, receiver, to, [&](const RetargetSample& s) {
    run.log.push_back(s);
    clock.work(work_per_tick);
  });
  EXPECT_EQ(clock.sendErrors(), 0u);
  run.sent = clock.sent();
  run.expected_stale = clock.expectedStale();
  run.receiver = receiver.statistics();
  run.summary = loop.summary();
  run.state = loop.retargeter().state();
  run.counters = loop.retargeter().counters();
  const int roll = c.robot.model->jointIndex("r_shoulder_roll");
  Eigen::VectorXd q(c.robot.model->nq()), v(c.robot.model->nv());
  loop.simulator().state(q, v);
  run.shoulder_roll_end = q[7 + roll];
  run.shoulder_roll_home = loop.retargeter().homePosture()[roll];
  return run;
}

// What every live run must show: the stream was received whole (loopback, a sample at a time), every received
// sample was either used or counted as skipped as stale, the data timeout was taken once, and the robot went back
// to its home posture without falling.
void expectLiveRunAccounted(const LiveRun& run) {
  const TeleopResult& r = run.result;
  EXPECT_FALSE(r.fell) << run.summary.fall_reason;
  EXPECT_TRUE(r.stream_stopped);
  EXPECT_EQ(run.sent, static_cast<long>(recordingSamples("T-N").size()));
  EXPECT_EQ(static_cast<long>(run.receiver.samples), run.sent);
  EXPECT_EQ(run.receiver.lost_samples, 0u);
  EXPECT_EQ(r.samples + r.samples_stale, static_cast<long>(run.receiver.samples));
  EXPECT_EQ(r.samples_stale, run.expected_stale);
  EXPECT_EQ(run.receiver.garbage + run.receiver.oversized, 2u);
  EXPECT_EQ(run.state, retarget::RetargetState::kHome);
  EXPECT_EQ(run.counters.timeouts, 1);
  EXPECT_EQ(run.counters.samples + run.counters.invalid_samples, r.samples);
  EXPECT_NEAR(run.shoulder_roll_end, run.shoulder_roll_home, 0.05);
  EXPECT_GT(run.summary.worst_position_margin, 0.0);
  EXPECT_GE(run.summary.zmp_in_support_share, 0.95);
}

TEST(RetargetSim, LiveStreamOnLoopbackThenTheStreamStops) {
  const LiveRun run = runLive(0.0);
  expectLiveRunAccounted(run);
  const TeleopResult& r = run.result;
  // A loop that keeps real time: no tick overran. T-N's samples come at 90 Hz on average into 100 Hz ticks, but
  // their time codes are irregular, so a few ticks see two samples and use the newer.
  EXPECT_EQ(r.overruns, 0);
  EXPECT_DOUBLE_EQ(r.max_lag, 0.0);
  EXPECT_LT(r.samples_stale, run.sent / 5);
  // The stream was tracked after the approach (T-N lasts 4.1 s, the approach 3 s), then the timeout returned the
  // robot home.
  const auto tracked = std::count_if(run.log.begin(), run.log.end(),
                                     [](const auto& s) { return s.state == retarget::RetargetState::kTracking; });
  EXPECT_GT(tracked, 50);
}

TEST(RetargetSim, ALoopTooSlowForRealTimeSaysSoAndStaysSafe) {
  // Every tick costs 25 ms of clock time for a 10 ms period: every tick overruns (but the last, which ends the run
  // before it is paced), each 15 ms later than the one before, and of the ~2.3 samples that arrive during a tick
  // the receiver gives the loop the newest and counts the rest as stale.
  const LiveRun run = runLive(0.025);
  expectLiveRunAccounted(run);
  const TeleopResult& r = run.result;
  EXPECT_EQ(r.overruns, r.ticks - 1);
  EXPECT_NEAR(r.max_lag, 0.015 * static_cast<double>(r.ticks - 1), 1e-6);
  EXPECT_GT(r.samples_stale, r.samples);
}

}  // namespace
}  // namespace locoman::sim
