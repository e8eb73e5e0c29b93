// The closed-loop retargeting configuration (problems/icub/retarget.yaml): the shipped file gives the settings it
// says, with the derived ones (robot sole, stabiliser period) filled in; every kind of mistake is a ConfigError with
// the file, the line and the key path.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "locoman/core/error.hpp"
#include "locoman/experiment/retarget_sim_config.hpp"
#include "test_paths.hpp"
#include "text_files.hpp"

namespace locoman::io {
namespace {

using locoman::testing::readFile;
using locoman::testing::lineOf;

namespace fs = std::filesystem;

std::string shipped() { return testing::sourcePath("problems/icub/retarget.yaml"); }

// The shipped file with `from` replaced by `to` (paths made absolute); returns the new file's path.
std::string edited(const std::string& from, const std::string& to, std::string* text_out = nullptr) {
  std::string text = readFile(shipped());
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  // Paths in the file are relative to it: point them at the source tree (unless the edit changed them).
  const auto robot = text.find("robot: robot.yaml");
  if (robot != std::string::npos) {
    text.replace(robot, 17, "robot: " + testing::sourcePath("problems/icub/robot.yaml"));
  }
  const auto map = text.find("retargeting: retargeting.yaml");
  if (map != std::string::npos) {
    text.replace(map, 29, "retargeting: " + testing::sourcePath("problems/icub/retargeting.yaml"));
  }
  const fs::path dir = fs::path(testing::binaryPath("tests/retarget_sim_config"));
  fs::create_directories(dir);
  static int n = 0;
  const fs::path p = dir / ("edited_" + std::to_string(n++) + ".yaml");
  std::ofstream(p) << text;
  if (text_out != nullptr) *text_out = text;
  return p.string();
}

ConfigError loadError(const std::string& path) {
  try {
    (void)loadRetargetSimConfig(path);
  } catch (const ConfigError& e) {
    return e;
  }
  ADD_FAILURE() << path << " loaded without error";
  return ConfigError(path, -1, "", "none");
}

TEST(RetargetSimConfig, ShippedFileGivesItsSettings) {
  const RetargetSimConfig c = loadRetargetSimConfig(shipped());
  const auto& s = c.settings;
  EXPECT_EQ(s.stabilizer_state, sim::StabilizerState::kMeasured);
  EXPECT_DOUBLE_EQ(s.com_offset_limit, 0.0);
  EXPECT_EQ(s.support.source, sim::SupportSource::kAuto);
  EXPECT_DOUBLE_EQ(s.stabilizer.com_height, 0.53);
  EXPECT_DOUBLE_EQ(s.stabilizer.dt, s.wbc.dt);  // derived: the stabiliser runs at the controller's period
  EXPECT_DOUBLE_EQ(s.wbc.dt, 0.01);
  EXPECT_DOUBLE_EQ(s.settle_time, 0.5);
  EXPECT_DOUBLE_EQ(s.support.lift_height, 0.05);
  EXPECT_DOUBLE_EQ(s.support.land_height, 0.025);
  ASSERT_EQ(s.wbc.tasks.size(), 7u);
  EXPECT_EQ(s.wbc.tasks[0].name, "com");
  EXPECT_EQ(s.wbc.tasks[4].name, "left_hand");
  EXPECT_FALSE(s.wbc.tasks[4].enabled);
  EXPECT_EQ(s.wbc.tasks[6].type, "posture");
  // The stabiliser's footprint is the robot's sole (robot.yaml) with the configured margin.
  EXPECT_DOUBLE_EQ(s.foot.length, c.robot.description.sole.length);
  EXPECT_DOUBLE_EQ(s.foot.width, c.robot.description.sole.width);
  EXPECT_DOUBLE_EQ(s.foot.margin, 0.01);
  EXPECT_EQ(s.home.size(), c.robot.model->nq());
  EXPECT_EQ(s.retarget.joint_map.entries.size(), 32u);
  EXPECT_EQ(s.sim.servo, "contact_chains");
  EXPECT_DOUBLE_EQ(s.sim.servo_position_gain, 100.0);
  EXPECT_DOUBLE_EQ(s.sim.servo_velocity_lag, 0.005);
  EXPECT_DOUBLE_EQ(s.sim.servo_constraint_mixing, 0.01);
  EXPECT_DOUBLE_EQ(s.sim.servo_engage_height, 0.002);
  EXPECT_EQ(s.sim.implicit_pd_joints, (std::vector<std::string>{"torso_pitch", "torso_roll", "torso_yaw"}));
}

TEST(RetargetSimConfig, MistakesNameFileLineAndKey) {
  std::string text;
  {
    const std::string p = edited("  com_height: 0.53 ", "  com_height: -0.53 ", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "stabilizer.com_height");
    EXPECT_EQ(e.line(), lineOf(text, "com_height: -0.53"));
  }
  {
    const std::string p = edited("  state: measured ", "  state: sensed ", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "stabilizer.state");
    EXPECT_NE(std::string(e.what()).find("expected measured or command, got 'sensed'"), std::string::npos) << e.what();
  }
  {
    const std::string p = edited("  min_lift: 0.01 ", "  min_lift: 0.01\n  lift_speed: 2 ", &text);
    const ConfigError e = loadError(p);
    EXPECT_NE(std::string(e.what()).find("lift_speed"), std::string::npos) << e.what();
    EXPECT_EQ(e.line(), lineOf(text, "lift_speed"));
  }
  {
    const std::string p = edited("  servo: contact_chains ", "  servo: legs ", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "sim.servo");
    EXPECT_EQ(e.line(), lineOf(text, "servo: legs"));
    EXPECT_NE(std::string(e.what()).find("got 'legs'"), std::string::npos) << e.what();
  }
  {
    const std::string p = edited("  servo_velocity_lag: 0.005 ", "  servo_velocity_lag: 2.0 ", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "sim.servo_velocity_lag");
    EXPECT_EQ(e.line(), lineOf(text, "servo_velocity_lag: 2.0"));
  }
  {
    const std::string p = edited("  land_height: 0.025 ", "  land_height: 0.08 ", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "support.land_height");
  }
  {
    const std::string p = edited("waist: {type: orientation,", "waist: {type: orient,", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "controller.tasks.waist.type");
    EXPECT_EQ(e.line(), lineOf(text, "waist: {type: orient"));
  }
  {
    const std::string p = edited("com: {type: com, gain", "com: {type: com, frame: root_link, gain", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "controller.tasks.com.frame");
  }
  {
    const std::string p = edited("  time_step: 0.001 ", "  time_step: fast ", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "sim.time_step");
    EXPECT_EQ(e.line(), lineOf(text, "time_step: fast"));
  }
  {
    const std::string p = edited("fall:\n  min_base_height: 0.35 ", "fall:\n ", &text);
    const ConfigError e = loadError(p);
    EXPECT_NE(std::string(e.what()).find("min_base_height"), std::string::npos) << e.what();
  }
  {
    // The schema walk.yaml uses: a task of another type's keys, a missing controller key.
    const std::string p = edited("  max_torque_rows: 6\n", "", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "controller.max_torque_rows");
    EXPECT_NE(std::string(e.what()).find("missing required key"), std::string::npos) << e.what();
  }
  {
    // Version 1 (a `wbc:` task list) says how it changed.
    const std::string p = edited("schema_version: 2", "schema_version: 1", &text);
    const ConfigError e = loadError(p);
    EXPECT_EQ(e.keyPath(), "schema_version");
    EXPECT_NE(std::string(e.what()).find("`controller:`"), std::string::npos) << e.what();
  }
  {
    const std::string p = edited("retargeting: retargeting.yaml", "retargeting: missing.yaml", &text);
    EXPECT_THROW((void)loadRetargetSimConfig(p), ConfigError);
  }
}

}  // namespace
}  // namespace locoman::io
