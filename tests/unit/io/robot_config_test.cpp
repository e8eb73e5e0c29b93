// Strict robot configuration: the shipped file loads; every kind of mistake names file, line and key path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/io/robot_config.hpp"
#include "test_paths.hpp"
#include "text_files.hpp"

namespace locoman::io {
namespace {

using locoman::testing::readFile;

// A copy of the shipped robot.yaml with one edit, in the build tree; the URDF path made absolute on its line.
std::string variant(const std::string& name, const std::string& from, const std::string& to) {
  std::string text = readFile(testing::icubRobotYaml());
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << "test setup: '" << from << "' not in robot.yaml";
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  const std::string rel = "urdf: ../../models/icub/";
  if (auto u = text.find(rel); u != std::string::npos) {
    text.replace(u, rel.size(), "urdf: " + testing::sourcePath("models/icub/"));
  }
  const auto dir = testing::binaryPath("tests/config_variants");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/" + name + ".yaml";
  std::ofstream(path) << text;
  return path;
}

struct Expected {
  int line;
  std::string key_path;
  std::string fragment;
};

void expectConfigError(const std::string& path, const Expected& e, bool load_model = true) {
  try {
    if (load_model) {
      (void)loadRobot(path);
    } else {
      (void)parseRobotDescription(path);
    }
    ADD_FAILURE() << "expected a ConfigError for " << path;
  } catch (const ConfigError& err) {
    EXPECT_EQ(err.file(), path);
    EXPECT_EQ(err.line(), e.line) << err.what();
    EXPECT_EQ(err.keyPath(), e.key_path) << err.what();
    EXPECT_NE(std::string(err.what()).find(e.fragment), std::string::npos) << err.what();
  }
  std::filesystem::remove(path);
}

int lineOf(const std::string& needle) {
  std::ifstream f(testing::icubRobotYaml());
  std::string l;
  for (int n = 1; std::getline(f, l); ++n) {
    if (l.rfind(needle, 0) == 0) return n;  // the line starts with it
  }
  return -1;
}

TEST(RobotConfig, ShippedIcubLoads) {
  const Robot r = loadRobot(testing::icubRobotYaml());
  EXPECT_EQ(r.description.name, "iCub");
  EXPECT_EQ(r.model->nj(), 32);
  EXPECT_EQ(r.description.frames.left_sole, "l_sole");
  EXPECT_EQ(r.description.joint_groups.at("left_leg").size(), 6u);
  EXPECT_DOUBLE_EQ(r.description.sole.length, 0.195);
  EXPECT_DOUBLE_EQ(r.description.home_problem.com_height, 0.53);
  EXPECT_TRUE(r.description.home.has_value());
}

TEST(RobotConfig, UnknownKeyIsAnErrorWithLineAndSuggestion) {
  const int line = lineOf("  width: 0.095");
  expectConfigError(variant("typo", "  width: 0.095", "  widht: 0.095"),
                    {line, "sole.widht", "unknown key; did you mean 'width'"}, false);
}

TEST(RobotConfig, MissingKey) {
  const int line = lineOf("sole:");
  expectConfigError(variant("missing", "  length: 0.195", "  "), {line, "sole.length", "missing required key"}, false);
  // A key far from any known one is reported as unknown, with the list of known keys.
  const int wline = lineOf("  width: 0.095");
  expectConfigError(variant("unknown", "  width: 0.095", "  width: 0.095\n  colour: red"),
                    {wline + 1, "sole.colour", "unknown key (expected one of:"}, false);
}

TEST(RobotConfig, WrongTypeAndNonFinite) {
  const int line = lineOf("  length: 0.195");
  expectConfigError(variant("type", "  length: 0.195", "  length: long"),
                    {line, "sole.length", "expected a number, got 'long'"}, false);
  expectConfigError(variant("nan", "  length: 0.195", "  length: .nan"), {line, "sole.length", "finite"}, false);
  expectConfigError(variant("neg", "  length: 0.195", "  length: -0.195"), {line, "sole.length", "positive"}, false);
  const int cline = lineOf("  centre: [0.0315, 0.004]");
  expectConfigError(variant("size", "  centre: [0.0315, 0.004]", "  centre: [0.0315]"),
                    {cline, "sole.centre", "expected a list of 2 numbers, got 1"}, false);
}

TEST(RobotConfig, MalformedYaml) {
  const int line = lineOf("  width: 0.095");
  expectConfigError(variant("malformed", "  width: 0.095", "  width: [0.095"), {line + 1, "", "malformed YAML"}, false);
}

// Found by fuzz_yaml (fuzz/regressions/yaml/map-as-key-robot-description): a list as a key escaped as a
// YAML::TypedBadConversion instead of a ConfigError.
TEST(RobotConfig, AListAsAKeyIsAClearError) {
  const int line = lineOf("  width: 0.095");
  expectConfigError(variant("list_key", "  width: 0.095", "  ? [width, w]\n  : 0.095"),
                    {line, "sole", "expected a key (a name), got a list of 2 as a key"}, false);
}

TEST(RobotConfig, UnknownJointPointsAtItsLine) {
  const int line = lineOf("         l_hip_pitch, l_hip_roll");
  expectConfigError(variant("joint", "         l_hip_pitch, l_hip_roll", "         l_hip_pich, l_hip_roll"),
                    {line, "joints[20]", "no joint 'l_hip_pich'"});
}

TEST(RobotConfig, UnknownFramePointsAtItsLine) {
  const int line = lineOf("  left_hand: l_hand_dh_frame");
  expectConfigError(variant("frame", "  left_hand: l_hand_dh_frame", "  left_hand: l_hand_dh"),
                    {line, "frames.left_hand", "no frame (link) 'l_hand_dh' in"});
}

TEST(RobotConfig, UnknownJointInAReferenceOrGroup) {
  const int line = lineOf("      l_elbow: 0.6");
  expectConfigError(variant("ref", "      l_elbow: 0.6", "      l_elbo: 0.6"),
                    {line, "home_posture.problem.reference.l_elbo", "no joint 'l_elbo'"});
}

TEST(RobotConfig, WrongSchemaVersionAndMissingFile) {
  expectConfigError(variant("schema", "schema_version: 1", "schema_version: 7"),
                    {3, "schema_version", "unsupported schema version 7"}, false);
  try {
    (void)loadRobot("/nonexistent/robot.yaml");
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.yaml: file does not exist"), std::string::npos);
  }
}

TEST(RobotConfig, MissingUrdfIsReported) {
  expectConfigError(variant("urdf", "urdf: ../../models/icub/model.urdf", "urdf: /nonexistent/nope.urdf"),
                    {0, "urdf", "does not exist"});
}

TEST(RobotConfig, FloatingBaseMustBeTheRoot) {
  const int line = lineOf("floating_base: root_link");
  expectConfigError(variant("fb", "floating_base: root_link", "floating_base: chest"),
                    {line, "floating_base", "expected the URDF's root link 'root_link', got 'chest'"});
}

}  // namespace
}  // namespace locoman::io
