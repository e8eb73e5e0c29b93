// The gamepad mapping (pure logic): dead zone, scale and saturation against their closed forms, the rate limit
// against v(t) = min(a t, V), button edges, the lost-device stop and the centring on reconnect.
#include "locoman/input/gamepad_mapping.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "alloc_counter.hpp"
#include "locoman/core/error.hpp"

namespace locoman::input {
namespace {

using control::EventType;
using control::Mode;
using control::OperatorInput;

constexpr int kLeftX = 0, kLeftY = 1, kRightX = 2;
constexpr int kA = 0, kB = 1, kX = 2, kY = 3, kLeftShoulder = 9;

const std::vector<std::string> kPrimitives = {"foot_spread_left", "foot_spread_right", "stand_up"};

AxisSettings axis(int index, double sign, double dead_zone, double scale, double limit, double rate) {
  AxisSettings a;
  a.axis = index;
  a.sign = sign;
  a.dead_zone = dead_zone;
  a.scale = scale;
  a.limit = limit;
  a.rate_limit = rate;
  return a;
}

ButtonBinding binding(int button, const std::string& event, int line = 0) {
  ButtonBinding b;
  b.button = button;
  b.line = line;
  std::string message;
  EXPECT_TRUE(parseEventSpec(event, b.event, message)) << message;
  return b;
}

GamepadMappingSettings standardSettings() {
  GamepadMappingSettings s;
  s.source_file = "test.yaml";
  s.axes[0] = axis(kLeftY, -1.0, 0.2, 0.15, 0.15, 0.15);
  s.axes[1] = axis(kLeftX, -1.0, 0.2, 0.018, 0.018, 0.018);
  s.axes[2] = axis(kRightX, -1.0, 0.2, 0.2, 0.2, 0.2);
  s.buttons = {binding(kA, "mode:walking"), binding(kX, "mode:low_level"), binding(kB, "stop"),
               binding(kLeftShoulder, "primitive:stand_up")};
  return s;
}

GamepadState connectedState(std::uint32_t connection = 1) {
  GamepadState s;
  s.connected = true;
  s.connection = connection;
  return s;
}

// Drives `m` from no device to active with centred sticks.
void activate(GamepadMapping& m, OperatorInput& out, std::uint32_t connection = 1) {
  m.update(connectedState(connection), 0.01, out);
  ASSERT_EQ(m.status().link, LinkState::kActive);
  ASSERT_TRUE(out.device_ok);
}

TEST(GamepadMapping, NamesFollowSdlsOrder) {
  EXPECT_EQ(gamepadAxisIndex("leftx"), 0);
  EXPECT_EQ(gamepadAxisIndex("righttrigger"), 5);
  EXPECT_EQ(gamepadButtonIndex("a"), 0);
  EXPECT_EQ(gamepadButtonIndex("leftshoulder"), 9);
  EXPECT_EQ(gamepadButtonIndex("touchpad"), 20);
  EXPECT_EQ(gamepadButtonIndex("A"), -1);
  EXPECT_EQ(gamepadAxisIndex("left_x"), -1);
  EXPECT_STREQ(gamepadButtonName(10), "rightshoulder");
  EXPECT_STREQ(gamepadButtonName(21), "");
}

TEST(GamepadMapping, DeadZoneRescalesTheTravelOutsideIt) {
  GamepadMappingSettings s = standardSettings();
  s.axes[0] = axis(kLeftY, 1.0, 0.2, 1.0, 1.0, 1.0);
  const GamepadMapping m(s, kPrimitives);
  // Closed form: 0 inside, sign(a) (|a| - d) / (1 - d) outside.
  for (const double a : {-1.0, -0.9, -0.5, -0.2000001, -0.2, -0.1, 0.0, 0.05, 0.2, 0.21, 0.6, 1.0}) {
    const double expected = std::abs(a) <= 0.2 ? 0.0 : std::copysign((std::abs(a) - 0.2) / 0.8, a);
    EXPECT_NEAR(m.shape(Command::kVx, a), expected, 1e-15) << "a = " << a;
  }
  // Continuous at the edge of the dead zone, the full range at full deflection, and SDL's -32768 (-1.00003) clipped.
  EXPECT_LT(std::abs(m.shape(Command::kVx, 0.2 + 1e-9)), 2e-9);
  EXPECT_DOUBLE_EQ(m.shape(Command::kVx, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(m.shape(Command::kVx, -32768.0 / 32767.0), -1.0);
  EXPECT_EQ(m.shape(Command::kVx, std::numeric_limits<double>::quiet_NaN()), 0.0);
}

TEST(GamepadMapping, SignAndScaleOfTheStandardLayout) {
  const GamepadMapping m(standardSettings(), kPrimitives);
  // SDL's lefty is +1 down: the stick pushed up (-1) is forward at 0.15 m/s; leftx -1 (left) is +vy; rightx -1 is
  // a left (positive) turn.
  EXPECT_DOUBLE_EQ(m.shape(Command::kVx, -1.0), 0.15);
  EXPECT_DOUBLE_EQ(m.shape(Command::kVx, 1.0), -0.15);
  EXPECT_DOUBLE_EQ(m.shape(Command::kVy, -1.0), 0.018);
  EXPECT_DOUBLE_EQ(m.shape(Command::kOmega, -1.0), 0.2);
  EXPECT_NEAR(m.shape(Command::kVx, -0.6), 0.15 * (0.6 - 0.2) / 0.8, 1e-15);
}

TEST(GamepadMapping, SaturatesAtTheCommandLimit) {
  GamepadMappingSettings s = standardSettings();
  s.axes[0] = axis(kLeftY, 1.0, 0.1, 0.3, 0.12, 1.0);  // full deflection would be 0.3 m/s; the limit is 0.12
  const GamepadMapping m(s, kPrimitives);
  for (double a = -1.0; a <= 1.0; a += 0.01) {
    const double raw = std::abs(a) <= 0.1 ? 0.0 : std::copysign(0.3 * (std::abs(a) - 0.1) / 0.9, a);
    const double expected = std::clamp(raw, -0.12, 0.12);
    EXPECT_NEAR(m.shape(Command::kVx, a), expected, 1e-15) << "a = " << a;
    EXPECT_LE(std::abs(m.shape(Command::kVx, a)), 0.12);
  }
  // Saturated from |a| = 0.1 + 0.9 * 0.12 / 0.3 = 0.46 on.
  EXPECT_NEAR(m.shape(Command::kVx, 0.459), 0.3 * 0.359 / 0.9, 1e-12);
  EXPECT_DOUBLE_EQ(m.shape(Command::kVx, 0.461), 0.12);
}

TEST(GamepadMapping, RateLimitFollowsTheClosedFormRamp) {
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  activate(m, out);
  GamepadState s = connectedState();
  s.axes[kLeftY] = -1.0;   // full forward: V = 0.15 m/s, a = 0.15 m/s^2
  s.axes[kRightX] = 0.6;   // right turn: W = -0.2 * 0.4 / 0.8 = -0.1 rad/s, 0.2 rad/s^2
  // Ticks of unequal length: v(t) = min(a t, V) holds for the accumulated time.
  double t = 0.0;
  for (int k = 0; k < 200; ++k) {
    const double dt = (k % 3 == 0) ? 0.004 : 0.013;
    m.update(s, dt, out);
    t += dt;
    EXPECT_NEAR(out.velocity.x(), std::min(0.15 * t, 0.15), 1e-12) << "t = " << t;
    EXPECT_NEAR(out.velocity.z(), -std::min(0.2 * t, 0.1), 1e-12) << "t = " << t;
    EXPECT_EQ(out.velocity.y(), 0.0);
  }
  // Released: down at the same rate, v(t) = max(V - a t, 0).
  s.axes[kLeftY] = 0.0;
  s.axes[kRightX] = 0.0;
  t = 0.0;
  for (int k = 0; k < 150; ++k) {
    m.update(s, 0.01, out);
    t += 0.01;
    EXPECT_NEAR(out.velocity.x(), std::max(0.15 - 0.15 * t, 0.0), 1e-12);
    EXPECT_NEAR(out.velocity.z(), -std::max(0.1 - 0.2 * t, 0.0), 1e-12);
  }
  // A non-finite or negative dt holds the command.
  s.axes[kLeftY] = -1.0;
  m.update(s, std::numeric_limits<double>::quiet_NaN(), out);
  m.update(s, -1.0, out);
  EXPECT_EQ(out.velocity.x(), 0.0);
}

TEST(GamepadMapping, ButtonsFireOnceOnTheirRisingEdge) {
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  activate(m, out);
  GamepadState s = connectedState();
  s.held[kA] = true;
  m.update(s, 0.01, out);
  ASSERT_EQ(out.num_events, 1);
  EXPECT_EQ(out.events[0].type, EventType::kSwitchMode);
  EXPECT_EQ(out.events[0].mode, Mode::kWalking);
  for (int k = 0; k < 10; ++k) {  // held: no repeat
    m.update(s, 0.01, out);
    EXPECT_EQ(out.num_events, 0);
  }
  s.held[kA] = false;
  m.update(s, 0.01, out);
  EXPECT_EQ(out.num_events, 0);
  // Pressed and released inside one tick (SDL's button-down event seen, the button up again).
  s.pressed[kLeftShoulder] = true;
  m.update(s, 0.01, out);
  ASSERT_EQ(out.num_events, 1);
  EXPECT_EQ(out.events[0].type, EventType::kPlayPrimitive);
  EXPECT_EQ(out.events[0].primitive, 2);  // "stand_up" in kPrimitives
  s.pressed[kLeftShoulder] = false;
  // Two buttons at once: both, in button order; an unbound button: nothing.
  s.held[kX] = true;
  s.held[kB] = true;
  s.held[kY] = true;
  m.update(s, 0.01, out);
  ASSERT_EQ(out.num_events, 2);
  EXPECT_EQ(out.events[0].type, EventType::kStop);
  EXPECT_EQ(out.events[1].mode, Mode::kLowLevel);
  EXPECT_EQ(m.status().events, 4);
}

TEST(GamepadMapping, EventsBeyondTheTicksCapacityAreCountedAsDropped) {
  GamepadMappingSettings s = standardSettings();
  s.buttons.clear();
  for (int b = 0; b < 10; ++b) s.buttons.push_back(binding(b, "stop"));
  GamepadMapping m(s, kPrimitives);
  OperatorInput out;
  activate(m, out);
  GamepadState st = connectedState();
  for (int b = 0; b < 10; ++b) st.held[static_cast<size_t>(b)] = true;
  m.update(st, 0.01, out);
  EXPECT_EQ(out.num_events, OperatorInput::kMaxEvents);
  EXPECT_EQ(m.status().events_dropped, 10 - OperatorInput::kMaxEvents);
}

TEST(GamepadMapping, LostDeviceStopsOnceAndRampsToZero) {
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  activate(m, out);
  GamepadState s = connectedState();
  s.axes[kLeftY] = -1.0;
  for (int k = 0; k < 150; ++k) m.update(s, 0.01, out);
  ASSERT_NEAR(out.velocity.x(), 0.15, 1e-12);

  GamepadState lost;  // disconnected; the last stick values are gone
  lost.pressed[kA] = true;  // a stale press is ignored while lost
  m.update(lost, 0.01, out);
  EXPECT_FALSE(out.device_ok);
  ASSERT_EQ(out.num_events, 1);
  EXPECT_EQ(out.events[0].type, EventType::kStop);
  EXPECT_NEAR(out.velocity.x(), 0.15 - 0.0015, 1e-12);
  int stops = 1;
  double t = 0.01;
  for (int k = 0; k < 200; ++k) {
    m.update(lost, 0.01, out);
    t += 0.01;
    stops += out.num_events;
    EXPECT_FALSE(out.device_ok);
    EXPECT_NEAR(out.velocity.x(), std::max(0.15 - 0.15 * t, 0.0), 1e-12);
  }
  EXPECT_EQ(stops, 1);
  EXPECT_EQ(out.velocity.x(), 0.0);
  EXPECT_EQ(m.status().losses, 1);
  EXPECT_EQ(m.status().link, LinkState::kNoDevice);
}

TEST(GamepadMapping, ReconnectedDeviceResumesOnlyOnceCentred) {
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  // First connection with the stick pushed and A held: waits, sends nothing.
  GamepadState s = connectedState(1);
  s.axes[kLeftY] = -0.8;
  s.held[kA] = true;
  for (int k = 0; k < 20; ++k) {
    m.update(s, 0.01, out);
    EXPECT_FALSE(out.device_ok);
    EXPECT_EQ(out.num_events, 0);
    EXPECT_EQ(out.velocity.x(), 0.0);
    EXPECT_EQ(m.status().link, LinkState::kWaitingForCentre);
  }
  // Inside the dead zone (|a| <= 0.2) counts as centred; A still held does not fire.
  s.axes[kLeftY] = 0.19;
  m.update(s, 0.01, out);
  EXPECT_TRUE(out.device_ok);
  EXPECT_EQ(out.num_events, 0);
  EXPECT_EQ(m.status().activations, 1);
  m.update(s, 0.01, out);
  EXPECT_EQ(out.num_events, 0);
  // Release and press again: fires.
  s.held[kA] = false;
  m.update(s, 0.01, out);
  s.held[kA] = true;
  m.update(s, 0.01, out);
  EXPECT_EQ(out.num_events, 1);
  // Now it drives: from zero, through the rate limit.
  s.axes[kLeftY] = -1.0;
  m.update(s, 0.01, out);
  EXPECT_NEAR(out.velocity.x(), 0.0015, 1e-12);
}

TEST(GamepadMapping, AButtonHeldWhileConnectingDoesNotFire) {
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  GamepadState s = connectedState();  // sticks centred: active in this very tick
  s.held[kB] = true;
  s.pressed[kX] = true;               // a press SDL queued before the connection
  m.update(s, 0.01, out);
  EXPECT_TRUE(out.device_ok);
  EXPECT_EQ(out.num_events, 0);
  s.pressed[kX] = false;
  m.update(s, 0.01, out);
  EXPECT_EQ(out.num_events, 0);
  s.held[kB] = false;
  m.update(s, 0.01, out);
  s.held[kB] = true;
  m.update(s, 0.01, out);
  ASSERT_EQ(out.num_events, 1);
  EXPECT_EQ(out.events[0].type, EventType::kStop);
}

TEST(GamepadMapping, AnotherConnectionIsALossFollowedByCentring) {
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  activate(m, out, 7);
  GamepadState s = connectedState(7);
  s.axes[kLeftY] = -1.0;
  for (int k = 0; k < 50; ++k) m.update(s, 0.01, out);
  // The same tick shows a different controller, its stick deflected: one Stop, not driving.
  s.connection = 8;
  m.update(s, 0.01, out);
  ASSERT_EQ(out.num_events, 1);
  EXPECT_EQ(out.events[0].type, EventType::kStop);
  EXPECT_FALSE(out.device_ok);
  EXPECT_EQ(m.status().link, LinkState::kWaitingForCentre);
  EXPECT_NEAR(out.velocity.x(), 0.075 - 0.0015, 1e-12);
}

TEST(GamepadMapping, EnableButtonGatesTheSticks) {
  GamepadMappingSettings settings = standardSettings();
  settings.enable_button = kY;
  GamepadMapping m(settings, kPrimitives);
  OperatorInput out;
  activate(m, out);
  GamepadState s = connectedState();
  s.axes[kLeftY] = -1.0;
  for (int k = 0; k < 10; ++k) m.update(s, 0.01, out);
  EXPECT_TRUE(out.device_ok);
  EXPECT_EQ(out.velocity.x(), 0.0);
  EXPECT_FALSE(m.status().enabled);
  s.held[kY] = true;
  for (int k = 0; k < 10; ++k) m.update(s, 0.01, out);
  EXPECT_NEAR(out.velocity.x(), 0.015, 1e-12);
  s.held[kY] = false;  // released: back down through the rate limit, no Stop, still ok
  m.update(s, 0.01, out);
  EXPECT_NEAR(out.velocity.x(), 0.0135, 1e-12);
  EXPECT_TRUE(out.device_ok);
  EXPECT_EQ(out.num_events, 0);
}

TEST(GamepadMapping, UnknownPrimitiveIsAConfigErrorAtItsBinding) {
  GamepadMappingSettings s = standardSettings();
  s.buttons.push_back(binding(kY, "primitive:foot_sprad_left", 31));
  try {
    GamepadMapping m(s, kPrimitives);
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), "test.yaml");
    EXPECT_EQ(e.line(), 31);
    EXPECT_EQ(e.keyPath(), "buttons.y");
    EXPECT_NE(e.message().find("did you mean 'foot_spread_left'"), std::string::npos) << e.what();
  }
  // With no primitive list at all, every primitive is unknown.
  EXPECT_THROW((void)GamepadMapping(standardSettings(), {}), ConfigError);
}

TEST(GamepadMapping, InvalidSettingsNameTheirField) {
  auto expectInvalid = [](const GamepadMappingSettings& s, const std::string& fragment) {
    try {
      s.validate();
      ADD_FAILURE() << "expected std::invalid_argument for " << fragment;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  GamepadMappingSettings s = standardSettings();
  s.axes[1].dead_zone = 1.0;
  expectInvalid(s, "axes.vy.dead_zone");
  s = standardSettings();
  s.axes[2].sign = 0.5;
  expectInvalid(s, "axes.omega.sign");
  s = standardSettings();
  s.axes[0].rate_limit = std::numeric_limits<double>::infinity();
  expectInvalid(s, "axes.vx.rate_limit");
  s = standardSettings();
  s.axes[0].axis = 6;
  expectInvalid(s, "axes.vx.axis");
  s = standardSettings();
  s.buttons.push_back(binding(kA, "stop"));
  expectInvalid(s, "buttons.a: the button is bound twice");
  s = standardSettings();
  s.enable_button = kA;
  expectInvalid(s, "buttons.a: the enable button");
}

TEST(GamepadMapping, EventSpecGrammar) {
  EventSpec e;
  std::string message;
  EXPECT_TRUE(parseEventSpec("mode:low_level", e, message));
  EXPECT_EQ(e.type, EventType::kSwitchMode);
  EXPECT_EQ(e.mode, Mode::kLowLevel);
  EXPECT_EQ(toString(e), "mode:low_level");
  EXPECT_TRUE(parseEventSpec("primitive:foot_spread_left", e, message));
  EXPECT_EQ(e.primitive, "foot_spread_left");
  EXPECT_TRUE(parseEventSpec("stop", e, message));
  EXPECT_EQ(e.type, EventType::kStop);
  for (const char* bad : {"", "Stop", "mode:", "mode:run", "mode:playback", "primitive:", "primitive:a b", "jump",
                          "button:a"}) {
    EXPECT_FALSE(parseEventSpec(bad, e, message)) << bad;
    EXPECT_FALSE(message.empty());
  }
}

TEST(GamepadMapping, UpdateAllocatesNothing) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  GamepadMapping m(standardSettings(), kPrimitives);
  OperatorInput out;
  GamepadState s = connectedState();
  std::size_t allocations = 0;
  double sink = 0.0;
  {
    testing::ScopedAllocationCount count;
    for (int k = 0; k < 2000; ++k) {
      s.connected = (k / 300) % 2 == 0;  // lost and back
      s.axes[kLeftY] = std::sin(0.01 * k);
      s.held[kA] = (k / 7) % 2 == 0;
      m.update(s, 0.01, out);
      sink += out.velocity.x() + out.num_events;
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(sink));
  EXPECT_GE(m.status().losses, 3);
}

}  // namespace
}  // namespace locoman::input
