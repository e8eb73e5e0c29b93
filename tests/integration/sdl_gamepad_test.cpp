// SDL2 end to end, headless (no video subsystem): SDL's virtual joystick (SDL_JoystickAttachVirtualEx) driven as a
// standard game controller through the shipped problems/icub/gamepad.yaml; hot-plug, a detach mid-run, the re-attach
// with the sticks held, device selection, the allocation count of read().
#include "locoman/input/sdl_gamepad.hpp"

#include <SDL.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "alloc_counter.hpp"
#include "sdl_virtual_pad.hpp"
#include "locoman/core/error.hpp"
#include "locoman/io/gamepad_config.hpp"
#include "test_paths.hpp"

namespace locoman::input {
namespace {

using control::EventType;
using control::Mode;
using control::OperatorInput;
using testing::VirtualPad;

const std::vector<std::string> kPrimitives = {"foot_spread_left", "foot_spread_right", "stand_up"};
constexpr double kDt = 0.01;

class SdlGamepadTest : public ::testing::Test {
 protected:
  // SDL stays initialised around each test, so virtual pads can exist before and after an SdlGamepad.
  void SetUp() override {
    SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
    ASSERT_EQ(SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER), 0) << SDL_GetError();
    config_ = io::loadGamepadConfig(testing::sourcePath("problems/icub/gamepad.yaml"));
  }
  void TearDown() override { SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER); }

  // One tick; collects its events.
  const OperatorInput& tick(SdlGamepad& pad) {
    t_ += kDt;
    pad.read(t_, out_);
    for (int i = 0; i < out_.num_events; ++i) events_.push_back(out_.events[static_cast<size_t>(i)]);
    return out_;
  }
  int countEvents(EventType type) const {
    return static_cast<int>(
        std::count_if(events_.begin(), events_.end(), [&](const auto& e) { return e.type == type; }));
  }

  GamepadConfig config_;
  OperatorInput out_;
  std::vector<control::Event> events_;
  double t_ = 0.0;
};

TEST_F(SdlGamepadTest, NamesAreSdls) {
  for (int a = 0; a < SDL_CONTROLLER_AXIS_MAX; ++a) {
    EXPECT_STREQ(gamepadAxisName(a), SDL_GameControllerGetStringForAxis(static_cast<SDL_GameControllerAxis>(a)));
  }
  for (int b = 0; b < SDL_CONTROLLER_BUTTON_MAX; ++b) {
    EXPECT_STREQ(gamepadButtonName(b), SDL_GameControllerGetStringForButton(static_cast<SDL_GameControllerButton>(b)));
  }
}

TEST_F(SdlGamepadTest, DrivesTheOperatorInputEndToEnd) {
  SdlGamepad pad(config_, kPrimitives);
  // No controller yet: not ok, nothing sent.
  for (int k = 0; k < 5; ++k) {
    const OperatorInput& in = tick(pad);
    EXPECT_FALSE(in.device_ok);
    EXPECT_EQ(in.num_events, 0);
    EXPECT_EQ(in.velocity.norm(), 0.0);
  }
  EXPECT_FALSE(pad.status().open);

  // Plugged in later (hot-plug), sticks centred: picked up in the next tick.
  VirtualPad virtual_pad("locoman virtual pad");
  EXPECT_TRUE(tick(pad).device_ok);
  EXPECT_TRUE(pad.status().open);
  EXPECT_STREQ(pad.status().name.data(), "locoman virtual pad");
  EXPECT_EQ(pad.status().connects, 1);

  // Full forward on the left stick (SDL: y up is negative) and half right on the right stick.
  virtual_pad.axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
  virtual_pad.axis(SDL_CONTROLLER_AXIS_RIGHTX, 16384);
  const double omega_target = -0.2 * (16384.0 / 32767.0 - 0.15) / 0.85;  // gamepad.yaml: sign -1, dz 0.15, 0.2 rad/s
  for (int k = 1; k <= 150; ++k) {
    const OperatorInput& in = tick(pad);
    const double t = k * kDt;
    ASSERT_TRUE(in.device_ok);
    EXPECT_NEAR(in.velocity.x(), std::min(0.15 * t, 0.15), 1e-9) << "t = " << t;  // 0.15 m/s^2 up to 0.15 m/s
    EXPECT_NEAR(in.velocity.z(), std::max(-0.2 * t, omega_target), 1e-9) << "t = " << t;
    EXPECT_EQ(in.velocity.y(), 0.0);
  }
  EXPECT_NEAR(pad.state().axes[SDL_CONTROLLER_AXIS_LEFTY], -1.0, 0.0);

  // A pressed: one mode:walking; held: no repeat.
  virtual_pad.button(SDL_CONTROLLER_BUTTON_A, true);
  EXPECT_EQ(tick(pad).num_events, 1);
  ASSERT_EQ(events_.size(), 1u);
  EXPECT_EQ(events_[0].type, EventType::kSwitchMode);
  EXPECT_EQ(events_[0].mode, Mode::kWalking);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(tick(pad).num_events, 0);
  virtual_pad.button(SDL_CONTROLLER_BUTTON_A, false);
  EXPECT_EQ(tick(pad).num_events, 0);

  // Left shoulder pressed and released between two ticks (both SDL events in the queue): still fires.
  virtual_pad.button(SDL_CONTROLLER_BUTTON_LEFTSHOULDER, true);
  SDL_JoystickUpdate();
  virtual_pad.button(SDL_CONTROLLER_BUTTON_LEFTSHOULDER, false);
  EXPECT_EQ(tick(pad).num_events, 1);
  EXPECT_EQ(events_.back().type, EventType::kPlayPrimitive);
  EXPECT_EQ(events_.back().primitive, 0);  // foot_spread_left
  EXPECT_FALSE(pad.state().held[SDL_CONTROLLER_BUTTON_LEFTSHOULDER]);

  // X and B in the same tick: both, in button order (B = stop, X = low_level).
  virtual_pad.button(SDL_CONTROLLER_BUTTON_X, true);
  virtual_pad.button(SDL_CONTROLLER_BUTTON_B, true);
  const OperatorInput& both = tick(pad);
  ASSERT_EQ(both.num_events, 2);
  EXPECT_EQ(both.events[0].type, EventType::kStop);
  EXPECT_EQ(both.events[1].mode, Mode::kLowLevel);
  virtual_pad.button(SDL_CONTROLLER_BUTTON_X, false);
  virtual_pad.button(SDL_CONTROLLER_BUTTON_B, false);
  tick(pad);
  EXPECT_EQ(pad.mapping().status().events, 4);
}

TEST_F(SdlGamepadTest, DetachMidRunStopsSafelyAndReattachResumesAfterCentring) {
  SdlGamepad pad(config_, kPrimitives);
  auto virtual_pad = std::make_unique<VirtualPad>("locoman virtual pad");
  ASSERT_TRUE(tick(pad).device_ok);
  virtual_pad->axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
  for (int k = 0; k < 120; ++k) tick(pad);
  ASSERT_NEAR(out_.velocity.x(), 0.15, 1e-12);
  events_.clear();

  // Unplugged while walking at 0.15 m/s.
  virtual_pad.reset();
  const OperatorInput& lost = tick(pad);
  EXPECT_FALSE(lost.device_ok);
  ASSERT_EQ(lost.num_events, 1);
  EXPECT_EQ(lost.events[0].type, EventType::kStop);
  EXPECT_FALSE(pad.status().open);
  EXPECT_EQ(pad.status().disconnects, 1);
  // The command ramps down through the rate limit (0.15 m/s^2): v(k) = 0.15 - 0.0015 k.
  EXPECT_NEAR(lost.velocity.x(), 0.15 - 0.0015, 1e-12);
  for (int k = 2; k <= 130; ++k) {
    const OperatorInput& in = tick(pad);
    EXPECT_FALSE(in.device_ok);
    EXPECT_NEAR(in.velocity.x(), std::max(0.15 - 0.0015 * k, 0.0), 1e-12) << "tick " << k;
  }
  EXPECT_EQ(out_.velocity.x(), 0.0);
  EXPECT_EQ(countEvents(EventType::kStop), 1);
  EXPECT_EQ(static_cast<int>(events_.size()), 1);

  // Plugged in again with the stick still pushed forward and A held: opened, but not driving and A does not fire.
  virtual_pad = std::make_unique<VirtualPad>("locoman virtual pad");
  virtual_pad->axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
  virtual_pad->button(SDL_CONTROLLER_BUTTON_A, true);
  for (int k = 0; k < 20; ++k) {
    const OperatorInput& in = tick(pad);
    EXPECT_FALSE(in.device_ok);
    EXPECT_EQ(in.velocity.x(), 0.0);
    EXPECT_EQ(in.num_events, 0);
  }
  EXPECT_TRUE(pad.status().open);
  EXPECT_EQ(pad.status().connects, 2);
  EXPECT_EQ(pad.mapping().status().link, LinkState::kWaitingForCentre);
  // Centred (inside the 0.15 dead zone): resumes from zero.
  virtual_pad->axis(SDL_CONTROLLER_AXIS_LEFTY, 3000);
  EXPECT_TRUE(tick(pad).device_ok);
  EXPECT_EQ(out_.num_events, 0);
  virtual_pad->axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);
  EXPECT_NEAR(tick(pad).velocity.x(), 0.0015, 1e-12);
  EXPECT_EQ(pad.mapping().status().losses, 1);
}

TEST_F(SdlGamepadTest, AnotherConnectedControllerTakesOverAfterALoss) {
  VirtualPad first("first pad");
  VirtualPad second("second pad");
  SdlGamepad pad(config_, kPrimitives);
  ASSERT_TRUE(tick(pad).device_ok);
  EXPECT_STREQ(pad.status().name.data(), "first pad");  // present at start-up: the first one
  second.axis(SDL_CONTROLLER_AXIS_LEFTY, -32768);      // the other pad's stick is pushed
  first.detach();
  const OperatorInput& in = tick(pad);
  EXPECT_STREQ(pad.status().name.data(), "second pad");
  EXPECT_FALSE(in.device_ok);  // a new connection waits for its sticks to be centred
  ASSERT_EQ(in.num_events, 1);
  EXPECT_EQ(in.events[0].type, EventType::kStop);
  second.axis(SDL_CONTROLLER_AXIS_LEFTY, 0);
  EXPECT_TRUE(tick(pad).device_ok);
}

TEST_F(SdlGamepadTest, SelectsTheConfiguredNameOrGuid) {
  VirtualPad first("first pad");
  VirtualPad second("second pad");
  VirtualPad plain("plain joystick", SDL_JOYSTICK_TYPE_UNKNOWN);  // no game-controller mapping
  std::string second_guid;
  {
    config_.device.name = "SECOND";  // case-insensitive substring
    SdlGamepad pad(config_, kPrimitives);
    ASSERT_TRUE(tick(pad).device_ok);
    EXPECT_STREQ(pad.status().name.data(), "second pad");
    EXPECT_EQ(pad.status().unmapped_joysticks, 1);
    const std::vector<ControllerInfo> list = pad.controllers();
    ASSERT_EQ(list.size(), 3u);
    int matching = 0;
    for (const ControllerInfo& c : list) {
      EXPECT_TRUE(c.is_virtual);
      EXPECT_EQ(c.game_controller, c.name != "plain joystick") << c.name;
      EXPECT_EQ(c.open, c.name == "second pad");
      EXPECT_EQ(c.guid.size(), 32u);
      matching += c.matches ? 1 : 0;
      if (c.name == "second pad") second_guid = c.guid;
    }
    EXPECT_EQ(matching, 1);
    EXPECT_STREQ(pad.status().guid.data(), second_guid.c_str());
  }
  {
    config_.device.name = "no such pad";
    SdlGamepad pad(config_, kPrimitives);
    for (int k = 0; k < 3; ++k) EXPECT_FALSE(tick(pad).device_ok);
    EXPECT_FALSE(pad.status().open);
  }
  {
    // The GUID (upper case) picks the second pad; GUIDs of SDL's virtual pads differ by their name's CRC.
    config_.device.name.clear();
    config_.device.guid = second_guid;
    std::transform(config_.device.guid.begin(), config_.device.guid.end(), config_.device.guid.begin(),
                   [](char c) { return static_cast<char>(std::toupper(static_cast<unsigned char>(c))); });
    SdlGamepad pad(config_, kPrimitives);
    ASSERT_TRUE(tick(pad).device_ok);
    EXPECT_STREQ(pad.status().name.data(), "second pad");
  }
}

TEST_F(SdlGamepadTest, OneInstancePerProcessAndBadMappingsThrowBeforeSdl) {
  SdlGamepad pad(config_, kPrimitives);
  EXPECT_THROW({ const SdlGamepad other(config_, kPrimitives); }, Error);
  // An unknown primitive is the mapping's ConfigError, even while another instance exists.
  EXPECT_THROW({ const SdlGamepad other(config_, {"foot_spread_left"}); }, ConfigError);
}

TEST_F(SdlGamepadTest, EventFloodIsBoundedPerRead) {
  SdlGamepad pad(config_, kPrimitives);
  VirtualPad virtual_pad("locoman virtual pad");
  ASSERT_TRUE(tick(pad).device_ok);
  // Injected joystick events of another device: more than one read consumes.
  for (int i = 0; i < SdlGamepad::kMaxEventsPerRead + 100; ++i) {
    SDL_Event e;
    SDL_zero(e);
    e.type = SDL_JOYAXISMOTION;
    e.jaxis.which = 12345;
    e.jaxis.value = static_cast<Sint16>(i);
    ASSERT_EQ(SDL_PushEvent(&e), 1);
  }
  const long before = pad.status().sdl_events;
  tick(pad);
  EXPECT_EQ(pad.status().sdl_events - before, SdlGamepad::kMaxEventsPerRead);
  EXPECT_EQ(pad.status().deferred_polls, 1);
  tick(pad);
  EXPECT_EQ(pad.status().sdl_events - before, SdlGamepad::kMaxEventsPerRead + 100);
  EXPECT_EQ(pad.status().deferred_polls, 1);
  EXPECT_TRUE(out_.device_ok);
}

TEST_F(SdlGamepadTest, ReadAllocatesNothingWhileTheControllersStayTheSame) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  SdlGamepad pad(config_, kPrimitives);
  VirtualPad virtual_pad("locoman virtual pad");
  {
    // The control case: the counter sees SDL's own allocations (SDL_GameControllerOpen in the read that picks the
    // controller up), so the zero below is SDL's steady state, not a blind counter.
    t_ += kDt;
    testing::ScopedAllocationCount count;
    pad.read(t_, out_);
    EXPECT_GT(count.count(), 0u);
    EXPECT_TRUE(pad.status().open);
  }
  auto drive = [&](int k) {  // every axis and four buttons change every tick: 10+ SDL events per read
    for (int a = 0; a < SDL_CONTROLLER_AXIS_MAX; ++a) {
      const auto value = static_cast<Sint16>(((k * 977 + a * 131) % 60000) - 30000);
      virtual_pad.axis(static_cast<SDL_GameControllerAxis>(a), value);
    }
    for (const auto b : {SDL_CONTROLLER_BUTTON_A, SDL_CONTROLLER_BUTTON_B, SDL_CONTROLLER_BUTTON_X,
                         SDL_CONTROLLER_BUTTON_LEFTSHOULDER}) {
      virtual_pad.button(b, (k + b) % 2 == 0);
    }
  };
  for (int k = 0; k < 50; ++k) {  // warm-up: opens the controller, grows SDL's event free list
    virtual_pad.axis(SDL_CONTROLLER_AXIS_LEFTY, 0);
    virtual_pad.axis(SDL_CONTROLLER_AXIS_LEFTX, 0);
    virtual_pad.axis(SDL_CONTROLLER_AXIS_RIGHTX, 0);
    tick(pad);
  }
  for (int k = 0; k < 50; ++k) {
    drive(k);
    tick(pad);
  }
  ASSERT_TRUE(pad.status().open);
  std::size_t allocations = 0;
  const long events_before = pad.status().sdl_events;
  for (int k = 0; k < 500; ++k) {
    drive(k);
    t_ += kDt;
    testing::ScopedAllocationCount count;
    pad.read(t_, out_);
    allocations += count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(pad.status().sdl_events - events_before, 5000);  // the reads did consume SDL's events
  EXPECT_GT(pad.mapping().status().events, 100);
}

// SDL's Linux joystick and HIDAPI back-ends rescan for devices on a 3 s wall-clock interval when they get no
// hot-plug notifications (no udev, no inotify): reads spread over 3.5 s of wall time include those rescans.
TEST_F(SdlGamepadTest, ReadsOverSdlsRescanIntervalAllocateNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  SdlGamepad pad(config_, kPrimitives);
  VirtualPad virtual_pad("locoman virtual pad");
  for (int k = 0; k < 20; ++k) tick(pad);
  ASSERT_TRUE(pad.status().open);
  const Uint32 start = SDL_GetTicks();
  std::size_t allocations = 0;
  int reads = 0;
  for (int k = 0; SDL_GetTicks() - start < 3500; ++k) {
    virtual_pad.axis(SDL_CONTROLLER_AXIS_LEFTY, static_cast<Sint16>((k % 2) * 1000));
    t_ += kDt;
    {
      testing::ScopedAllocationCount count;
      pad.read(t_, out_);
      allocations += count.count();
    }
    ++reads;
    SDL_Delay(5);
  }
  EXPECT_EQ(allocations, 0u) << "over " << reads << " reads";
  EXPECT_TRUE(out_.device_ok);
}

}  // namespace
}  // namespace locoman::input
