// The gamepad mapping file: the shipped default layout as read, and every kind of mistake at its file, line and key.
#include "locoman/io/gamepad_config.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "locoman/core/error.hpp"
#include "test_paths.hpp"
#include "text_files.hpp"

namespace locoman::io {
namespace {

using locoman::testing::readFile;
using locoman::testing::lineOf;

using control::EventType;
using control::Mode;

std::string shippedPath() { return testing::sourcePath("problems/icub/gamepad.yaml"); }

// The shipped file with one edit; returns its path and the line of `to` in it.
std::string variant(const std::string& name, const std::string& from, const std::string& to, int* line = nullptr) {
  std::string text = readFile(shippedPath());
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "test setup: '" << from << "' not in gamepad.yaml";
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  if (line != nullptr) *line = lineOf(text, to);
  const auto dir = testing::binaryPath("tests/gamepad_config_variants");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name + ".yaml";
  std::ofstream(path) << text;
  return path;
}

void expectError(const std::string& path, int line, const std::string& key_path, const std::string& fragment) {
  try {
    (void)loadGamepadConfig(path);
    ADD_FAILURE() << "expected a ConfigError for " << path;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.keyPath(), key_path) << e.what();
    EXPECT_NE(e.message().find(fragment), std::string::npos) << e.what();
  }
}

TEST(GamepadConfig, ShippedDefaultLayout) {
  const input::GamepadConfig c = loadGamepadConfig(shippedPath());
  EXPECT_EQ(c.device.name, "");
  EXPECT_EQ(c.device.guid, "");
  const auto& vx = c.mapping.axes[0];
  EXPECT_EQ(vx.axis, input::gamepadAxisIndex("lefty"));
  EXPECT_EQ(vx.sign, -1.0);
  EXPECT_EQ(vx.dead_zone, 0.15);
  EXPECT_EQ(vx.limit, 0.15);
  EXPECT_EQ(vx.rate_limit, 0.15);
  EXPECT_EQ(c.mapping.axes[1].axis, input::gamepadAxisIndex("leftx"));
  EXPECT_EQ(c.mapping.axes[1].limit, 0.018);
  EXPECT_EQ(c.mapping.axes[2].axis, input::gamepadAxisIndex("rightx"));
  EXPECT_EQ(c.mapping.axes[2].limit, 0.2);
  EXPECT_EQ(c.mapping.enable_button, -1);
  ASSERT_EQ(c.mapping.buttons.size(), 7u);
  const std::vector<std::string> primitives = {"return_home_left", "foot_spread_left", "foot_spread_right"};
  const input::GamepadMapping m(c.mapping, primitives);
  auto eventOf = [&](const char* button) {
    const control::Event* e = m.eventOf(input::gamepadButtonIndex(button));
    EXPECT_NE(e, nullptr) << button;
    return e != nullptr ? *e : control::Event{};
  };
  EXPECT_EQ(eventOf("a").mode, Mode::kWalking);
  EXPECT_EQ(eventOf("x").mode, Mode::kLowLevel);
  EXPECT_EQ(eventOf("y").mode, Mode::kStanding);
  EXPECT_EQ(eventOf("b").type, EventType::kStop);
  EXPECT_EQ(eventOf("leftshoulder").primitive, 1);
  EXPECT_EQ(eventOf("rightshoulder").primitive, 2);
  EXPECT_EQ(eventOf("start").primitive, 0);
  EXPECT_EQ(m.eventOf(input::gamepadButtonIndex("back")), nullptr);
}

TEST(GamepadConfig, UnknownPrimitiveIsReportedAtItsLineWhenResolved) {
  const input::GamepadConfig c = loadGamepadConfig(shippedPath());
  const std::string text = readFile(shippedPath());
  try {
    input::GamepadMapping m(c.mapping, {"foot_spread_left", "foot_spread_right"});
    FAIL() << "return_home_left is not in the list";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), shippedPath());
    EXPECT_EQ(e.line(), lineOf(text, "start: \"primitive:return_home_left\""));
    EXPECT_EQ(e.keyPath(), "buttons.start");
    EXPECT_NE(e.message().find("unknown primitive 'return_home_left'"), std::string::npos) << e.what();
  }
}

TEST(GamepadConfig, MistakesNameFileLineAndKey) {
  int line = 0;
  std::string p = variant("schema", "schema_version: 1", "schema_version: 2", &line);
  expectError(p, line, "schema_version", "unsupported schema version 2");

  p = variant("unknown_top", "enable_button: none", "enable_buton: none", &line);
  expectError(p, line, "enable_buton", "unknown key");

  p = variant("unknown_axis_key", "{axis: leftx,  sign: -1,", "{axis: leftx,  sgn: -1,", &line);
  expectError(p, line, "axes.vy.sgn", "did you mean 'sign'");

  p = variant("unknown_axis", "{axis: rightx,", "{axis: right_x,", &line);
  expectError(p, line, "axes.omega.axis", "unknown axis 'right_x'; did you mean 'rightx'?");

  p = variant("sign", "{axis: lefty,  sign: -1,", "{axis: lefty,  sign: -2,", &line);
  expectError(p, line, "axes.vx.sign", "expected 1 or -1");

  p = variant("dead_zone", "{axis: lefty,  sign: -1, dead_zone: 0.15,", "{axis: lefty,  sign: -1, dead_zone: 1.5,",
              &line);
  expectError(p, line, "axes.vx.dead_zone", "expected a fraction of the axis range in [0, 1)");

  p = variant("limit", "limit: 0.2,", "limit: -0.2,", &line);
  expectError(p, line, "axes.omega.limit", "expected a positive number");

  p = variant("rate_nan", "rate_limit: 0.018}", "rate_limit: .nan}", &line);
  expectError(p, line, "axes.vy.rate_limit", "");

  p = variant("missing_omega", "  omega: {axis: rightx,", "  omga: {axis: rightx,", &line);
  expectError(p, line, "axes.omga", "did you mean 'omega'");

  p = variant("unknown_button", "  x: \"mode:low_level\"", "  X: \"mode:low_level\"", &line);
  expectError(p, line, "buttons.X", "unknown button 'X'; did you mean 'x'?");

  p = variant("bad_event", "  y: \"mode:standing\"", "  y: \"mode:stand\"", &line);
  expectError(p, line, "buttons.y", "unknown mode 'stand'");

  p = variant("event_list", "  b: \"stop\"", "  b: [stop]", &line);
  expectError(p, line, "buttons.b", "expected an event");

  p = variant("twice", "  b: \"stop\"", "  b: \"stop\"\n  b: \"mode:walking\"", &line);
  expectError(p, line + 1, "buttons.b", "the button is bound twice (first at line " + std::to_string(line) + ")");

  p = variant("enable_bound", "enable_button: none", "enable_button: a", &line);
  expectError(p, lineOf(readFile(p), "  a: \"mode:walking\""), "buttons.a", "is the enable_button");

  p = variant("enable_unknown", "enable_button: none", "enable_button: trigger", &line);
  expectError(p, line, "enable_button", "unknown button 'trigger'");

  p = variant("guid", "guid: \"\"", "guid: \"0300abcd\"", &line);
  expectError(p, line, "device.guid", "32 hex digits");
}

TEST(GamepadConfig, EnableButtonAndGuidAreRead) {
  std::string p = variant("enable", "enable_button: none", "enable_button: rightshoulder");
  // rightshoulder also fires a primitive in the shipped file: rebind it.
  std::string text = readFile(p);
  text.replace(text.find("  rightshoulder: \"primitive:foot_spread_right\"\n"),
               std::string("  rightshoulder: \"primitive:foot_spread_right\"\n").size(), "");
  text.replace(text.find("guid: \"\""), 8, "guid: \"03000000de280000ff11000001000000\"");
  std::ofstream(p) << text;
  const input::GamepadConfig c = loadGamepadConfig(p);
  EXPECT_EQ(c.mapping.enable_button, input::gamepadButtonIndex("rightshoulder"));
  EXPECT_EQ(c.device.guid, "03000000de280000ff11000001000000");
  EXPECT_EQ(c.mapping.buttons.size(), 6u);
}

}  // namespace
}  // namespace locoman::io
