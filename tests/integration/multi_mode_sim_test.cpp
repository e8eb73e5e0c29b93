// The multi-mode runtime in closed loop in DART: the paper's experiment as `locoman run` runs it
// (problems/icub/pick_box.yaml), with its balance measures and a control case; the SDL gamepad driving the runtime
// end to end and a gamepad lost mid-walk stopping the robot.
#include <SDL.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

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
  double max_spacing = 0.0;    // m, the measured soles' largest lateral distance (the spread stance)
  // m: the measured CoP's distance to the support polygon's edge, 5th percentile over the ticks with both feet down
  // outside walking (standing, the primitives, the squat and the lift)
  double cop_margin_p05_standing = 0.0;
  double final_spacing = 0.0;  // m, the same at the end (back at the home stance)
};

// The experiment, run once for the tests that read it.
const Outcome& experimentRun() {
  static const Outcome o = [] {
    Outcome out;
    experiment::Run run(pickBox());
    std::vector<double> margins;
    run.run([&](const RunSample& s) {
      const sim::WalkSample& w = s.loop.walk;
      if (s.loop.mode != control::Mode::kWalking && w.contact[0] && w.contact[1] && std::isfinite(w.cop_margin)) {
        margins.push_back(w.cop_margin);
      }
      if (w.contact[0] && w.contact[1]) {
        out.final_spacing = std::abs(w.sole_position[0].y() - w.sole_position[1].y());
        out.max_spacing = std::max(out.max_spacing, out.final_spacing);
      }
    });
    out.summary = run.summary();
    if (!margins.empty()) {
      std::sort(margins.begin(), margins.end());
      out.cop_margin_p05_standing = margins[margins.size() / 20];
    }
    return out;
  }();
  return o;
}

bool accepted(const RunSummary& s, control::Mode from, control::Mode to) {
  return std::any_of(s.switches.begin(), s.switches.end(),
                     [&](const ModeSwitch& m) { return m.accepted && m.from == from && m.to == to; });
}

TEST(PickBox, WalksToTheBoxSpreadsTheFeetSquatsLiftsItAndWalksBackWithIt) {
  const Outcome& o = experimentRun();
  const RunSummary& s = o.summary;
  ASSERT_FALSE(s.loop.fell) << s.loop.fall_reason << " at " << s.loop.fall_time << " s\n" << s.text();
  using control::Mode;
  EXPECT_TRUE(accepted(s, Mode::kStanding, Mode::kWalking)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kWalking, Mode::kStanding)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kStanding, Mode::kPlayback)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kPlayback, Mode::kStanding)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kStanding, Mode::kLowLevel)) << s.text();
  EXPECT_TRUE(accepted(s, Mode::kLowLevel, Mode::kStanding)) << s.text();
  EXPECT_EQ(s.refused, 0) << s.text();
  // The feet spread by the pre-optimised motion (6 cm outward, the stance 20 cm wide) and back (14 cm).
  EXPECT_NEAR(o.max_spacing, 0.20, 0.01) << s.text();
  EXPECT_NEAR(o.final_spacing, 0.14, 0.01) << s.text();
  // The squat (the waist 8 cm down or more), the box lifted at least 5 cm off the stand and still 5 cm up at the
  // end, between the hands through the return of the feet and 0.5 m walked back.
  EXPECT_GE(s.max_waist_drop, 0.08) << s.text();
  EXPECT_TRUE(s.lifted) << s.text();
  EXPECT_GE(s.held_time, 15.0) << s.text();
  EXPECT_TRUE(s.held_at_end) << s.text();
  EXPECT_GE(s.lift_at_end, 0.05) << s.text();
  EXPECT_LT(s.max_hand_to_object, 0.07) << s.text();
  EXPECT_GE(s.walked_back, 0.5) << s.text();
  // Balance measures that can fail (push-only contacts keep the CoP inside the feet; how close it comes to their
  // edge, and how far from the reference ZMP, is what the controller decides). Outside walking: while walking, the
  // measured CoP of the closed loop sits on the edge of the support in 5 % of the ticks (`sim walk` straight too,
  // p05 0.004 mm), which is issue 16's.
  EXPECT_GT(o.cop_margin_p05_standing, 0.002) << s.text();
  std::printf("[ pick-box ] CoP margin p05 outside walking %.4f m, over the run %.5f m\n", o.cop_margin_p05_standing,
              s.loop.cop_margin_p05);
  EXPECT_LT(s.loop.zmp_error_rms, 0.05) << s.text();
  EXPECT_EQ(s.loop.controller_failures, 0);
  EXPECT_GT(s.loop.worst_position_margin, 0.0);
}

TEST(PickBox, WithoutTheGripTheBoxStaysOnTheStand) {
  // The control case of the lift: the same run with the operator's grip trigger never pressed.
  io::RunConfig c = pickBox();
  c.runtime.low_level->grip.enabled = false;
  c.duration = 33.0;  // the lift is done by then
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
