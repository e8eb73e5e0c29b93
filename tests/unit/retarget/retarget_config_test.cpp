// The retargeting configuration: the shipped file is the authors' map (checked against the field-notes
// indices); every kind of mistake names the file, the line and the key path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/io/retarget_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "test_paths.hpp"
#include "text_files.hpp"

namespace locoman::io {
namespace {

using locoman::testing::readFile;
using locoman::testing::lineOf;

std::string shippedPath() { return testing::sourcePath("problems/icub/retargeting.yaml"); }

class RetargetConfigTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { robot_ = new Robot(loadRobot(testing::icubRobotYaml())); }
  static void TearDownTestSuite() {
    delete robot_;
    robot_ = nullptr;
  }
  // The shipped file with one edit; returns its path and the line of `to` in it.
  std::string variant(const std::string& name, const std::string& from, const std::string& to, int* line = nullptr) {
    std::string text = readFile(shippedPath());
    const auto pos = text.find(from);
    EXPECT_NE(pos, std::string::npos) << "test setup: '" << from << "' not in retargeting.yaml";
    if (pos != std::string::npos) text.replace(pos, from.size(), to);
    if (line != nullptr) *line = lineOf(text, to);
    const auto dir = testing::binaryPath("tests/retarget_config_variants");
    std::filesystem::create_directories(dir);
    const std::string path = dir + "/" + name + ".yaml";
    std::ofstream(path) << text;
    return path;
  }
  void expectError(const std::string& path, int line, const std::string& key_path, const std::string& fragment) {
    try {
      (void)loadRetargetConfig(path, *robot_->model);
      ADD_FAILURE() << "expected a ConfigError for " << path;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.file(), path);
      EXPECT_EQ(e.line(), line) << e.what();
      EXPECT_EQ(e.keyPath(), key_path) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  }
  static Robot* robot_;
};
Robot* RetargetConfigTest::robot_ = nullptr;

TEST_F(RetargetConfigTest, ShippedFileIsTheAuthorsMap) {
  const RetargetConfig c = loadRetargetConfig(shippedPath(), *robot_->model);
  EXPECT_EQ(c.settings.mode, retarget::JointMode::kDelta);
  EXPECT_EQ(c.settings.joint_map.entries.size(), 32u);
  // Field notes section 2 (the authors' retargetingIcub.ini), as signed 0-based indices into the 66-vector.
  const std::map<std::string, std::vector<int>> expected = {
      {"torso_pitch", {+5, +8, +11}},  {"torso_roll", {-3, -6, -9}},   {"torso_yaw", {-1, -4, -7, -10}},
      {"neck_pitch", {-17}},           {"neck_roll", {+15}},           {"neck_yaw", {+16}},
      {"l_shoulder_pitch", {-35}},     {"l_shoulder_roll", {+33}},     {"l_shoulder_yaw", {+34}},
      {"l_elbow", {+38}},              {"l_wrist_prosup", {+40}},      {"l_wrist_pitch", {-39}},
      {"l_wrist_yaw", {-41}},          {"r_shoulder_pitch", {-23}},    {"r_shoulder_roll", {+21}},
      {"r_shoulder_yaw", {+22}},       {"r_elbow", {+26}},             {"r_wrist_prosup", {+28}},
      {"r_wrist_pitch", {-27}},        {"r_wrist_yaw", {-29}},         {"l_hip_pitch", {+56}},
      {"l_hip_roll", {+54}},           {"l_hip_yaw", {-55}},           {"l_knee", {-59}},
      {"l_ankle_pitch", {-62}},        {"l_ankle_roll", {+60}},        {"r_hip_pitch", {+44}},
      {"r_hip_roll", {+42}},           {"r_hip_yaw", {-43}},           {"r_knee", {-47}},
      {"r_ankle_pitch", {-50}},        {"r_ankle_roll", {+48}}};
  for (const auto& e : c.settings.joint_map.entries) {
    const auto it = expected.find(e.robot_joint);
    ASSERT_NE(it, expected.end()) << e.robot_joint;
    ASSERT_EQ(e.terms.size(), it->second.size()) << e.robot_joint;
    for (size_t k = 0; k < e.terms.size(); ++k) {
      const int signed_index = static_cast<int>(e.terms[k].sign) * e.terms[k].streamIndex();
      EXPECT_EQ(signed_index, it->second[k]) << e.robot_joint << " term " << k;
    }
  }
  EXPECT_DOUBLE_EQ(c.settings.ratios.head, 0.545);
  EXPECT_DOUBLE_EQ(c.settings.ratios.pelvis_height, 0.457);
  EXPECT_DOUBLE_EQ(c.settings.ratios.left_arm, 0.509);
  EXPECT_DOUBLE_EQ(c.settings.ratios.right_leg, 0.485);
  EXPECT_EQ(c.settings.chain_origin, retarget::ChainOrigin::kLimbRoot);
  EXPECT_EQ(c.settings.limb_roots.right_arm, "r_shoulder_1");
  EXPECT_EQ(c.settings.limb_roots.left_leg, "l_hip_2");
  EXPECT_DOUBLE_EQ(c.settings.safety.spike_threshold, 0.5);
  EXPECT_EQ(c.settings.absolute_joints.size(), 6u);
}

TEST_F(RetargetConfigTest, UnknownRobotJointSuggestsTheNearestName) {
  int line = 0;
  const auto p = variant("robot_joint", "  torso_roll:", "  torso_rol:", &line);
  expectError(p, line, "joint_map.torso_rol", "unknown robot joint 'torso_rol'; did you mean 'torso_roll'?");
}

TEST_F(RetargetConfigTest, UnknownHumanJointSuggestsTheNearestName) {
  int line = 0;
  const auto p = variant("human_joint", "\"-jLeftKnee.z\"", "\"-jLeftKnea.z\"", &line);
  expectError(p, line, "joint_map.l_knee", "unknown MVN joint 'jLeftKnea'; did you mean 'jLeftKnee'?");
}

TEST_F(RetargetConfigTest, BadComponentModeAndNumbers) {
  int line = 0;
  auto p = variant("component", "\"+jRightElbow.z\"", "\"+jRightElbow.q\"", &line);
  expectError(p, line, "joint_map.r_elbow", "expected the component x, y or z");
  p = variant("mode", "mode: delta ", "mode: deltas ", &line);
  expectError(p, line, "mode", "expected delta, absolute or hybrid, got 'deltas'");
  p = variant("negative", "spike_threshold: 0.5", "spike_threshold: -0.5", &line);
  expectError(p, line, "safety.spike_threshold", "expected a positive number");
  p = variant("not_a_number", "timeout: 1.0", "timeout: soon", &line);
  expectError(p, line, "safety.timeout", "expected a number, got 'soon'");
  p = variant("hold", "spike_max_hold: 10", "spike_max_hold: 2.5", &line);
  expectError(p, line, "safety.spike_max_hold", "expected an integer");
  p = variant("origin", "chain_origin: limb_root ", "chain_origin: shoulders ", &line);
  expectError(p, line, "chain_origin", "expected limb_root (hands from the shoulders, feet from the hips) or waist, "
                                       "got 'shoulders'");
  p = variant("root_frame", "  left_leg: l_hip_2 ", "  left_leg: l_hip_9 ", &line);
  expectError(p, line, "limb_roots.left_leg", "unknown robot frame 'l_hip_9'");
  p = variant("roots_with_waist", "chain_origin: limb_root ", "chain_origin: waist ", &line);
  expectError(p, lineOf(readFile(p), "  left_arm: l_shoulder_1"), "limb_roots", "read only with chain_origin: limb_root");
  p = variant("roots_missing", "  right_arm: r_shoulder_1", "  # right_arm: r_shoulder_1", &line);
  expectError(p, lineOf(readFile(p), "limb_roots:"), "limb_roots.right_arm", "missing required key");
}

TEST_F(RetargetConfigTest, UnknownAndMissingKeys) {
  int line = 0;
  auto p = variant("unknown", "  timeout: 1.0", "  timeout: 1.0\n  time_out: 2.0", &line);
  expectError(p, line + 1, "safety.time_out", "unknown key");
  p = variant("missing", "  base_z: 0.457", "  # base_z: 0.457");
  const std::string text = readFile(p);
  expectError(p, lineOf(text, "limb_ratios:"), "limb_ratios.base_z", "missing required key");
  p = variant("absolute_unmapped", "  r_wrist_yaw:", "  # r_wrist_yaw:");
  expectError(p, lineOf(readFile(p), "hybrid_absolute_joints:") + 1, "hybrid_absolute_joints[5]",
              "'r_wrist_yaw': it is not in joint_map");
}

TEST_F(RetargetConfigTest, DuplicatedRobotJointAndWrongType) {
  int line = 0;
  auto p = variant("duplicate", "  neck_yaw: \"+jC1Head.y\"", "  neck_yaw: \"+jC1Head.y\"\n  neck_yaw: \"-jC1Head.y\"");
  expectError(p, lineOf(readFile(p), "  neck_yaw:"), "joint_map.neck_yaw", "mapped twice");
  p = variant("list", "  neck_roll: \"+jC1Head.x\"", "  neck_roll: [jC1Head.x]", &line);
  expectError(p, line, "joint_map.neck_roll", "expected a string");
}

TEST_F(RetargetConfigTest, MalformedYamlAndMissingFile) {
  int line = 0;
  const auto p = variant("malformed", "joint_map:\n", "joint_map:\n  torso_pitch: [\n", &line);
  try {
    (void)loadRetargetConfig(p, *robot_->model);
    ADD_FAILURE() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), p);
    EXPECT_GT(e.line(), 0);
    EXPECT_NE(std::string(e.what()).find("malformed YAML"), std::string::npos) << e.what();
  }
  expectError(testing::binaryPath("no/such/retargeting.yaml"), 0, "", "file does not exist");
}

}  // namespace
}  // namespace locoman::io
