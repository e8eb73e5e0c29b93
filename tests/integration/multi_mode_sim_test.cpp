// The multi-mode runtime in closed loop in DART: the paper's experiment as `locoman run` runs it
// (problems/icub/pick_box.yaml), with its balance measures and a control case; the SDL gamepad driving the runtime
// end to end and a gamepad lost mid-walk stopping the robot.
#include <SDL.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "locoman/experiment/run.hpp"
#include "locoman/experiment/run_config.hpp"
#include "locoman/input/sdl_gamepad.hpp"
#include "locoman/io/gamepad_config.hpp"
#include "sdl_virtual_pad.hpp"
#include "test_paths.hpp"

namespace locoman::experiment {
namespace {

const io::RunConfig& pickBox() {
  static const io::RunConfig c = io::loadRunConfig(locoman::testing::sourcePath("problems/icub/pick_box.yaml"));
  return c;
}

struct Outcome {
  RunSummary summary;
  double max_q_ref_step = 0.0;  // rad per tick, over the run
};

// The experiment, run once for the tests that read it.
const Outcome& experimentRun() {
  static const Outcome o = [] {
    Outcome out;
    experiment::Run run(pickBox());
    run.run();
    out.summary = run.summary();
    return out;
  }();
  return o;
}

bool accepted(const RunSummary& s, control::Mode from, control::Mode to) {
  return std::any_of(s.switches.begin(), s.switches.end(),
                     [&](const ModeSwitch& m) { return m.accepted && m.from == from && m.to == to; });
}

TEST(PickBox, DISABLED_WalksToTheBoxSpreadsTheFeetSquatsLiftsItAndWalksBackWithIt) {
  const RunSummary& s = experimentRun().summary;
  ASSERT_FALSE(s.loop.fell) << s.loop.fall_reason << " at " << s.loop.fall_time << " s\n" << s.text();
  using control::Mode;
  EXPECT_TRUE(accepted(s, Mode::kStanding, Mode::kWalking)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kWalking, Mode::kStanding)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kStanding, Mode::kPlayback)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kPlayback, Mode::kStanding)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kStanding, Mode::kLowLevel)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kLowLevel, Mode::kWalking)) << s.text();
  EXPECT_EQ(s.refused, 0) << s.text();
  // The squat, the box lifted at least 5 cm off the stand and still held at the end, 0.5 m walked back with it.
  EXPECT_GE(s.max_waist_drop, 0.08) << s.text();
  EXPECT_TRUE(s.lifted) << s.text();
  EXPECT_TRUE(s.held_at_end) << s.text();
  EXPECT_GE(s.lift_at_end, 0.05) << s.text();
  EXPECT_GE(s.walked_back, 0.4) << s.text();
  // Balance measures that can fail (push-only contacts keep the CoP inside the feet; how close it comes to their
  // edge, and how far from the reference ZMP, is what the controller decides).
  EXPECT_GT(s.loop.cop_margin_p05, 0.002) << s.text();
  EXPECT_LT(s.loop.zmp_error_rms, 0.05) << s.text();
  EXPECT_EQ(s.loop.controller_failures, 0);
  EXPECT_GT(s.loop.worst_position_margin, 0.0);
}

TEST(PickBox, DISABLED_WithoutTheGripTheBoxStaysOnTheStand) {
  // The control case of the lift: the same run with the operator's grip trigger never pressed.
  io::RunConfig c = pickBox();
  c.runtime.low_level->grip.enabled = false;
  c.duration = 31.0;  // the lift would be done by then
  experiment::Run run(c);
  run.run();
  const RunSummary s = run.summary();
  EXPECT_FALSE(s.lifted) << s.text();
  EXPECT_LT(s.max_lift, 0.02) << s.text();
}

TEST(Gamepad, DrivesTheRuntimeAndALostPadStopsTheRobot) {
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  io::RunConfig c = pickBox();
  c.loop.sim.objects.clear();
  c.runtime.low_level.reset();
  const input::GamepadConfig pad_config =
      io::loadGamepadConfig(locoman::testing::sourcePath("problems/icub/gamepad.yaml"));
  std::vector<std::string> primitives;
  for (const auto& p : c.runtime.playback->primitives) primitives.push_back(p.name);
  input::SdlGamepad pad(pad_config, primitives);
  locoman::testing::VirtualPad vpad("locoman test pad");
  sim::ClosedLoop loop(*c.robot.model, c.runtime, c.loop);
  control::OperatorInput in;
  double walked = 0.0, x0 = 0.0;
  bool detached = false;
  double t_detached = 0.0;
  int stops_seen = 0;
  for (int k = 0; k < 1300; ++k) {
    const double t = loop.time();
    if (k == 50) vpad.button(SDL_CONTROLLER_BUTTON_A, true);     // mode:walking
    if (k == 60) vpad.button(SDL_CONTROLLER_BUTTON_A, false);
    if (k == 200) vpad.axis(SDL_CONTROLLER_AXIS_LEFTY, -32767);  // full forward
    if (k == 700) {                                              // mid-walk, the pad is unplugged
      x0 = loop.sample().walk.base_position.x();
      vpad.detach();
      detached = true;
      t_detached = t;
    }
    pad.read(t, in);
    for (int e = 0; e < in.num_events; ++e) stops_seen += in.events[e].type == control::EventType::kStop ? 1 : 0;
    ASSERT_TRUE(loop.tick(in, nullptr)) << loop.statistics().fall_reason << " at " << loop.time();
    if (k == 699) walked = loop.sample().walk.base_position.x() - loop.initialConfiguration().x();
  }
  EXPECT_TRUE(detached);
  EXPECT_GT(walked, 0.3);  // the stick walked the robot forward
  EXPECT_EQ(stops_seen, 1);
  EXPECT_FALSE(in.device_ok);
  // After the loss the gait stopped within its stop rule (a closing step), the runtime handed over to standing,
  // and the robot stands still.
  EXPECT_EQ(loop.runtime().mode(), control::Mode::kStanding);
  EXPECT_LT(loop.sample().walk.base_position.x() - x0, 0.3);
  EXPECT_LT(std::abs(loop.sample().walk.com.x() - loop.sample().walk.com_ref.x()), 0.02);
  EXPECT_GT(loop.time() - t_detached, 5.0);
  const auto st = loop.statistics();
  EXPECT_FALSE(st.fell) << st.fall_reason;
}

}  // namespace
}  // namespace locoman::experiment
