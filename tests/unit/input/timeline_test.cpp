// The scripted timeline: the existing velocity files read as gait::CommandSchedule reads them, events fire exactly
// once in the tick that reaches them, bad files fail at their line.
#include "locoman/input/timeline.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <ostream>

#include "alloc_counter.hpp"
#include "locoman/core/error.hpp"
#include "locoman/io/gait_config.hpp"
#include "test_paths.hpp"

namespace locoman::input {
namespace {

using control::EventType;
using control::Mode;
using control::OperatorInput;

const std::vector<std::string> kPrimitives = {"foot_spread_left", "foot_spread_right", "stand_up"};

std::string writeFile(const std::string& name, const std::string& text) {
  const std::string dir = testing::binaryPath("tests/timeline_files");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name + ".csv";
  std::ofstream(path) << text;
  return path;
}

TEST(Timeline, ReadsTheVelocityFilesLikeTheGaitsReader) {
  int files = 0;
  int velocity_files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(testing::sourcePath("problems/icub/commands"))) {
    if (entry.path().extension() != ".csv") continue;
    ++files;
    const std::string path = entry.path().string();
    const TimelineScript script = readTimeline(path);
    // Operator scripts with events (pick_box.csv) are not velocity files; the gaits' reader refuses them.
    if (script.has_event_column) continue;
    ++velocity_files;
    const ScriptedTimeline timeline(script, kPrimitives);
    EXPECT_EQ(timeline.numEvents(), 0);
    // The reference: io::readCommands, the reader `locoman gait` and `sim walk` use.
    const gait::CommandSchedule reference = io::readCommands(path);
    ASSERT_EQ(script.rows.size(), reference.commands().size()) << path;
    // Between ticks' rounding and the rows (the timeline counts a time within 1e-9 s of a row as reaching it), and
    // at each row's own time.
    std::vector<double> times;
    for (int k = 0; 0.01 * k < timeline.endTime() + 5.0; ++k) times.push_back(0.005 + 0.01 * k);
    for (const TimelineRow& row : script.rows) times.push_back(row.t);
    for (const double t : times) {
      const gait::VelocityCommand& c = reference.at(t);
      const Eigen::Vector3d v = timeline.velocityAt(t);
      ASSERT_EQ(v.x(), c.vx) << path << " t = " << t;
      ASSERT_EQ(v.y(), c.vy) << path << " t = " << t;
      ASSERT_EQ(v.z(), c.omega) << path << " t = " << t;
    }
  }
  EXPECT_GE(files, 7);
  EXPECT_GE(velocity_files, 6);
}

TEST(Timeline, EventsFireExactlyOnceInTheTickThatReachesThem) {
  const std::string path = writeFile("events",
                                     "t,vx,vy,omega,event\n"
                                     "0,0,0,0,\n"
                                     "# walk to the box\n"
                                     "0.5,0,0,0,mode:walking\n"
                                     "1.0,0.1,0,0,\n"
                                     "3.07,0,0,0,stop\n"
                                     "4.0,0,0,0,primitive:foot_spread_right\n"
                                     "4.0,0,0,0,mode:low_level\n"
                                     "\n"
                                     "6.5,0.05,0,0.1,\n");
  const TimelineScript script = readTimeline(path);
  ASSERT_EQ(script.rows.size(), 7u);
  EXPECT_TRUE(script.has_event_column);
  EXPECT_EQ(script.rows[1].line, 4);
  ScriptedTimeline timeline(script, kPrimitives);
  EXPECT_EQ(timeline.numEvents(), 4);

  // A runtime clock summed tick by tick (3.07 is not reached exactly by 307 sums of 0.01).
  OperatorInput out;
  const double expected_times[] = {0.5, 3.07, 4.0, 4.0};
  std::vector<double> fired_at;
  std::vector<control::Event> fired;
  double t = 0.0;
  for (int k = 0; k <= 800; ++k) {
    timeline.read(t, out);
    EXPECT_TRUE(out.device_ok);
    for (int i = 0; i < out.num_events; ++i) {
      fired.push_back(out.events[static_cast<size_t>(i)]);
      fired_at.push_back(t);
    }
    // Velocity: the last row at or before t.
    const double expected_vx = t < 1.0 - 1e-9 ? 0.0 : t < 3.07 - 1e-9 ? 0.1 : t < 6.5 - 1e-9 ? 0.0 : 0.05;
    EXPECT_EQ(out.velocity.x(), expected_vx) << "t = " << t;
    t += 0.01;
  }
  ASSERT_EQ(fired.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_GE(fired_at[i], expected_times[i] - 1e-9);
    EXPECT_LT(fired_at[i], expected_times[i] + 0.01 - 1e-9) << "event " << i << " late";
  }
  EXPECT_EQ(fired[0].type, EventType::kSwitchMode);
  EXPECT_EQ(fired[0].mode, Mode::kWalking);
  EXPECT_EQ(fired[1].type, EventType::kStop);
  EXPECT_EQ(fired[2].type, EventType::kPlayPrimitive);
  EXPECT_EQ(fired[2].primitive, 1);
  EXPECT_EQ(fired[3].mode, Mode::kLowLevel);  // same time: file order
  EXPECT_EQ(timeline.firedEvents(), 4);

  // Back in time: nothing fires again; reset() replays.
  timeline.read(0.6, out);
  EXPECT_EQ(out.num_events, 0);
  timeline.read(10.0, out);
  EXPECT_EQ(out.num_events, 0);
  timeline.reset();
  timeline.read(10.0, out);  // one coarse tick passes every row: all four at once, in order
  ASSERT_EQ(out.num_events, 4);
  EXPECT_EQ(out.events[0].mode, Mode::kWalking);
  EXPECT_EQ(out.events[3].mode, Mode::kLowLevel);
  EXPECT_DOUBLE_EQ(out.velocity.z(), 0.1);
}

TEST(Timeline, MoreEventsThanATickHoldsFireInTheNextTicks) {
  std::string text = "t,vx,vy,omega,event\n";
  for (int i = 0; i < 11; ++i) text += "1,0,0,0,stop\n";
  ScriptedTimeline timeline(readTimeline(writeFile("burst", text)), {});
  OperatorInput out;
  timeline.read(0.99, out);
  EXPECT_EQ(out.num_events, 0);
  EXPECT_EQ(out.velocity.x(), 0.0);  // before the first row
  timeline.read(1.0, out);
  EXPECT_EQ(out.num_events, OperatorInput::kMaxEvents);
  timeline.read(1.01, out);
  EXPECT_EQ(out.num_events, 11 - OperatorInput::kMaxEvents);
  timeline.read(1.02, out);
  EXPECT_EQ(out.num_events, 0);
}

TEST(Timeline, ReadAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  std::string text = "t,vx,vy,omega,event\n";
  for (int i = 0; i < 100; ++i) text += std::to_string(0.1 * i) + ",0.1,0,0," + (i % 2 ? "stop" : "") + "\n";
  ScriptedTimeline timeline(readTimeline(writeFile("many", text)), {});
  OperatorInput out;
  int events = 0;
  std::size_t allocations = 0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 1200; ++k) {
      timeline.read(0.01 * k, out);
      events += out.num_events;
    }
    timeline.reset();
    timeline.read(20.0, out);
    (void)timeline.velocityAt(3.3);
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_EQ(events, 50);
}

struct BadFile {
  const char* name;
  const char* text;
  int line;
  const char* fragment;
};

void PrintTo(const BadFile& b, std::ostream* os) { *os << b.name; }  // readable ctest names

class TimelineBadFile : public ::testing::TestWithParam<BadFile> {};

TEST_P(TimelineBadFile, FailsAtItsLine) {
  const BadFile& b = GetParam();
  const std::string path = writeFile(b.name, b.text);
  try {
    const ScriptedTimeline timeline(readTimeline(path), kPrimitives);
    FAIL() << "expected a ParseError for " << b.name;
  } catch (const ParseError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), b.line) << e.what();
    EXPECT_NE(std::string(e.what()).find(b.fragment), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(
    Timeline, TimelineBadFile,
    ::testing::Values(
        BadFile{"malformed_number", "t,vx,vy,omega\n0,0.1,0,0\n1,0.1x,0,0\n", 3,
                "column vx: expected a number, got '0.1x'"},
        BadFile{"empty_number", "t,vx,vy,omega\n0,,0,0\n", 2, "column vx: expected a number, got ''"},
        BadFile{"nan", "t,vx,vy,omega\n0,0,0,0\n2,0,nan,0\n", 3, "column vy: expected a finite number, got 'nan'"},
        BadFile{"infinite", "t,vx,vy,omega\n0,0,0,inf\n", 2, "column omega: expected a finite number"},
        BadFile{"backwards", "t,vx,vy,omega,event\n0,0,0,0,\n2,0,0,0,\n1.5,0,0,0,\n", 4,
                "times must not go backwards: 1.5 s after 2.000000 s (line 3)"},
        BadFile{"negative_time", "t,vx,vy,omega\n-1,0,0,0\n", 2, "expected t >= 0 s"},
        BadFile{"unknown_event", "t,vx,vy,omega,event\n0,0,0,0,\n1,0,0,0,jump\n", 3,
                "column event: expected 'mode:<standing|walking|low_level>', 'primitive:<name>', 'grip:<close|open>' or 'stop', got 'jump'"},
        BadFile{"unknown_mode", "t,vx,vy,omega,event\n0,0,0,0,mode:running\n", 2, "unknown mode 'running'"},
        BadFile{"playback_mode", "t,vx,vy,omega,event\n0,0,0,0,mode:playback\n", 2, "started by its primitive"},
        BadFile{"unknown_primitive", "t,vx,vy,omega,event\n0,0,0,0,\n\n5,0,0,0,primitive:foot_spread\n", 4,
                "unknown primitive 'foot_spread'; did you mean 'foot_spread_left'?"},
        BadFile{"header", "time,vx,vy,omega\n0,0,0,0\n", 1, "expected the header 't,vx,vy,omega' or"},
        BadFile{"too_few_fields", "t,vx,vy,omega,event\n0,0,0,0\n", 2,
                "expected 5 fields (t,vx,vy,omega,event), got 4"},
        BadFile{"too_many_fields", "t,vx,vy,omega\n0,0,0,0,stop\n", 2, "expected 4 fields (t,vx,vy,omega), got 5"},
        BadFile{"empty", "\n# nothing\n", 2, "empty file"},
        BadFile{"no_rows", "t,vx,vy,omega\n", 1, "no rows after the header"}),
    [](const ::testing::TestParamInfo<BadFile>& p) { return std::string(p.param.name); });

TEST(Timeline, MissingFileIsAParseError) {
  EXPECT_THROW((void)readTimeline(testing::binaryPath("tests/timeline_files/does_not_exist.csv")), ParseError);
}

}  // namespace
}  // namespace locoman::input
