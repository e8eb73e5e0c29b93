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
    sent = mocap::mxtp::replay(samples, sender);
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

// ---- the command line ----

std::string cli() { return LOCOMAN_CLI; }

int runCli(const std::string& args) {
  const int rc = std::system((cli() + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

fs::path workDir(const std::string& name) {
  const fs::path p = fs::path(locoman::testing::binaryPath("tests/retarget_cli")) / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

TEST(RetargetCli, WritesTheLogAndTheSummary) {
  const fs::path out = workDir("t-n");
  const std::string cfg = locoman::testing::sourcePath("problems/icub/retarget.yaml");
  const std::string rec = locoman::testing::sourcePath("data/xsens_recordings/T-N");
  ASSERT_EQ(runCli("sim retarget --config " + cfg + " --recording " + rec + " --duration 2 --out " + out.string()), 0);
  std::ifstream f(out / "sim.csv");
  std::string header;
  std::getline(f, header);
  EXPECT_EQ(header,
            "t,base_x,base_y,base_z,base_roll,base_pitch,base_yaw,com_ref_x,com_ref_y,com_ref_z,com_x,com_y,com_z,"
            "zmp_ref_x,zmp_ref_y,zmp_x,zmp_y,left_contact,right_contact,fallen,com_retarget_x,com_retarget_y,"
            "zmp_unstabilised_x,zmp_unstabilised_y");
  int rows = 0;
  std::string line;
  double last_t = 0.0;
  while (std::getline(f, line)) {
    ++rows;
    std::stringstream ss(line);
    std::string cell;
    int cols = 0;
    while (std::getline(ss, cell, ',')) {
      if (cols == 0) last_t = std::stod(cell);
      ++cols;
    }
    ASSERT_EQ(cols, 24) << line;
  }
  EXPECT_EQ(rows, 200);  // 2 s of 10 ms ticks
  EXPECT_NEAR(last_t, 2.0, 1e-9);
  std::ifstream summary(out / "summary.txt");
  std::stringstream ss;
  ss << summary.rdbuf();
  EXPECT_NE(ss.str().find("fell: no"), std::string::npos);
  EXPECT_NE(ss.str().find("zmp_in_support_share: "), std::string::npos);
}

TEST(RetargetCli, ExitCodes) {
  const fs::path dir = workDir("codes");
  const std::string cfg = locoman::testing::sourcePath("problems/icub/retarget.yaml");
  const std::string rec = locoman::testing::sourcePath("data/xsens_recordings/T-N");
  // A fall: thresholds above the standing robot's base height make the first tick a fall -> exit 1.
  {
    std::ifstream in(cfg);
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const std::string key = "min_base_height: 0.35";
    ASSERT_NE(text.find(key), std::string::npos);
    text.replace(text.find(key), key.size(), "min_base_height: 0.9");
    // Paths in the configuration are relative to it: point them at the source tree.
    text.replace(text.find("robot: robot.yaml"), 17, "robot: " + locoman::testing::sourcePath("problems/icub/robot.yaml"));
    text.replace(text.find("retargeting: retargeting.yaml"), 29,
                 "retargeting: " + locoman::testing::sourcePath("problems/icub/retargeting.yaml"));
    std::ofstream(dir / "fall.yaml") << text;
    std::ofstream(dir / "unknown_key.yaml") << text << "\nsurprise: 1\n";
  }
  EXPECT_EQ(runCli("sim retarget --config " + (dir / "fall.yaml").string() + " --recording " + rec + " --out " +
                (dir / "fall").string()),
            1);
  EXPECT_EQ(runCli("sim retarget --config " + (dir / "unknown_key.yaml").string() + " --recording " + rec + " --out " +
                (dir / "x").string()),
            2);
  EXPECT_EQ(runCli("sim retarget --config " + cfg + " --recording " + (dir / "missing").string()), 2);
  // A truncated recording: a joint-angle line with too few values.
  const fs::path bad = dir / "truncated";
  fs::create_directories(bad / "jointAngles");
  std::ofstream(bad / "jointAngles" / "data.log") << "-1 1000.0 1 2 3\n";
  EXPECT_EQ(runCli("sim retarget --config " + cfg + " --recording " + bad.string() + " --out " + (dir / "y").string()), 2);
  EXPECT_EQ(runCli("sim retarget --config " + cfg + " --recording " + rec + " --duration -1"), 2);
  EXPECT_EQ(runCli("teleop --config " + cfg + " --listen not-an-address"), 2);
}

}  // namespace
}  // namespace locoman::sim
