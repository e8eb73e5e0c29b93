// The walking configuration: the shipped file loads with its values; mistakes name file, line and key path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/io/walk_config.hpp"
#include "test_paths.hpp"

namespace locoman::io {
namespace {

std::string shipped() { return testing::sourcePath("problems/icub/walk.yaml"); }

std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

int lineOf(const std::string& text, const std::string& needle) {
  std::istringstream in(text);
  std::string l;
  for (int n = 1; std::getline(in, l); ++n) {
    if (l.find(needle) != std::string::npos) return n;
  }
  return -1;
}

// A copy of walk.yaml with one edit (the gait file made absolute), and the line of the edit.
std::pair<std::string, int> variant(const std::string& name, const std::string& from, const std::string& to) {
  std::string text = readFile(shipped());
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "test setup: '" << from << "' not in walk.yaml";
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  const std::string gait = "gait: ismpc.yaml";
  text.replace(text.find(gait), gait.size(), "gait: " + testing::sourcePath("problems/icub/ismpc.yaml"));
  const auto dir = testing::binaryPath("tests/config_variants");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/walk_" + name + ".yaml";
  std::ofstream(path) << text;
  return {path, lineOf(text, to.substr(0, to.find('\n')))};
}

void expectError(const std::pair<std::string, int>& v, const std::string& key_path, const std::string& fragment) {
  try {
    (void)loadWalkConfig(v.first);
    ADD_FAILURE() << "expected a ConfigError for " << v.first;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), v.first);
    EXPECT_EQ(e.line(), v.second) << e.what();
    EXPECT_EQ(e.keyPath(), key_path) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
  std::filesystem::remove(v.first);
}

TEST(WalkConfig, ShippedFileLoads) {
  const WalkConfig c = loadWalkConfig(shipped());
  EXPECT_EQ(c.settings.wbc.tasks.size(), 7u);
  EXPECT_EQ(c.settings.wbc.tasks[0].name, "com");
  EXPECT_EQ(c.settings.wbc.tasks[1].frame, "l_sole");
  EXPECT_DOUBLE_EQ(c.settings.sim.time_step, 0.001);
  EXPECT_DOUBLE_EQ(c.settings.wbc.dt, 0.01);
  EXPECT_DOUBLE_EQ(c.settings.gait.dt, 0.01);
  EXPECT_FALSE(c.settings.state_feedback);
  EXPECT_EQ(c.settings.sim.servo, "contact_chains");
  EXPECT_DOUBLE_EQ(c.settings.sim.servo_position_gain, 100.0);
  EXPECT_DOUBLE_EQ(c.settings.sim.servo_velocity_lag, 0.005);
  EXPECT_DOUBLE_EQ(c.settings.sim.servo_constraint_mixing, 0.01);
  EXPECT_DOUBLE_EQ(c.settings.sim.servo_engage_height, 0.002);
  EXPECT_EQ(c.settings.sim.implicit_pd_joints, (std::vector<std::string>{"torso_pitch", "torso_roll", "torso_yaw"}));
  EXPECT_EQ(c.settings.home.size(), c.robot.model->nq());
  // The effective configuration names every task and the gait file.
  const std::string y = walkConfigYaml(c);
  EXPECT_NE(y.find("posture: {type: posture"), std::string::npos) << y;
  EXPECT_NE(y.find("ismpc.yaml"), std::string::npos);
}

TEST(WalkConfig, UnknownKeyMissingKeyAndBadValues) {
  expectError(variant("typo", "  friction: 1.0", "  fricton: 1.0"), "simulation.fricton", "unknown key");
  expectError(variant("neg", "  time_step: 0.001", "  time_step: -0.001"), "simulation.time_step", "positive");
  expectError(variant("type", "    com: {type: com,", "    com: {type: comm,"), "controller.tasks.com.type",
              "unknown task type 'comm'");
  expectError(variant("frame", "frame: l_sole,", "frame: l_sol,"), "controller.tasks.left_foot.frame",
              "did you mean 'l_sole'");
  expectError(variant("solver", "  solver: active_set", "  solver: osqp"), "controller.solver",
              "unknown QP solver 'osqp'");
  expectError(variant("servo", "  servo: contact_chains", "  servo: springs"), "simulation.servo",
              "contact_chains, foot_chains, all or implicit_pd, got 'springs'");
  expectError(variant("servo_gain", "  servo_position_gain: 100.0", "  servo_position_gain: 0"),
              "simulation.servo_position_gain", "positive");
  expectError(variant("servo_gain_dt", "  servo_position_gain: 100.0", "  servo_position_gain: 2000.0"),
              "simulation.servo_position_gain", "must be at most 1");
  expectError(variant("lag", "  servo_velocity_lag: 0.005", "  servo_velocity_lag: -0.005"),
              "simulation.servo_velocity_lag", "must be in [0, 1] s");
  expectError(variant("pd_joints", "[torso_pitch, torso_roll, torso_yaw]", "[torso_pitch, torso_rol]"),
              "simulation.implicit_pd_joints", "unknown robot joint 'torso_rol'; did you mean 'torso_roll'?");
  expectError(variant("engage", "  servo_engage_height: 0.002", "  servo_engage_height: 0.5"),
              "simulation.servo_engage_height", "must be in [0, 0.1] m, got 0.5");
  expectError(variant("cfm", "  servo_constraint_mixing: 0.01", "  servo_constraint_mixing: 5"),
              "simulation.servo_constraint_mixing", "must be in [1e-9, 1]");
  expectError(variant("gain", "    com: {type: com, gain: 10.0", "    com: {type: com, gain: 150.0"),
              "controller.tasks", "gain * dt must be below 1");
}

}  // namespace
}  // namespace locoman::io
