// The walking configuration: the shipped file loads with its values; mistakes name file, line and key path.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/io/gait_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/model/step_envelope.hpp"
#include "test_paths.hpp"
#include "text_files.hpp"

namespace locoman::io {
namespace {

using locoman::testing::readFile;

std::string shipped() { return testing::sourcePath("problems/icub/walk.yaml"); }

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

// The kinematic box from the legs is memoised per process (a sweep reads every case's configuration before any
// runs): a second read returns the same box, and a read whose envelope inputs differ (theta_max) returns the box of
// a fresh computation with those inputs, not the cached one.
TEST(GaitConfig, TheStepEnvelopeIsMemoisedOnItsInputs) {
  const std::string ismpc = testing::sourcePath("problems/icub/ismpc.yaml");
  const GaitConfig a = loadGaitConfig(ismpc), b = loadGaitConfig(ismpc);
  ASSERT_TRUE(a.envelope && b.envelope);
  EXPECT_EQ(a.envelope->x_min, b.envelope->x_min);
  EXPECT_EQ(a.envelope->x_max, b.envelope->x_max);
  EXPECT_EQ(a.envelope->y_min, b.envelope->y_min);
  EXPECT_EQ(a.envelope->y_max, b.envelope->y_max);
  EXPECT_EQ(a.envelope->inner_lateral, b.envelope->inner_lateral);

  std::string text = readFile(ismpc);
  const std::string from = "  theta_max: 0.39269908169872414";
  ASSERT_NE(text.find(from), std::string::npos);
  text.replace(text.find(from), from.size(), "  theta_max: 0.2");
  text.replace(text.find("robot: robot.yaml"), 17, "robot: " + testing::sourcePath("problems/icub/robot.yaml"));
  const auto dir = testing::binaryPath("tests/config_variants");
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/ismpc_theta.yaml";
  std::ofstream(path) << text;
  const GaitConfig c = loadGaitConfig(path);
  ASSERT_TRUE(c.envelope && c.envelope_problem);
  EXPECT_DOUBLE_EQ(c.envelope_problem->theta_max, 0.2);
  const Robot robot = loadRobot(testing::sourcePath("problems/icub/robot.yaml"));
  const model::StepEnvelope fresh = model::computeStepEnvelope(*robot.model, robot.description.home->q, *c.envelope_problem);
  EXPECT_EQ(c.envelope->x_min, fresh.x_min);
  EXPECT_EQ(c.envelope->x_max, fresh.x_max);
  EXPECT_EQ(c.envelope->y_min, fresh.y_min);
  EXPECT_EQ(c.envelope->y_max, fresh.y_max);
  EXPECT_EQ(c.envelope->inner_lateral, fresh.inner_lateral);
  EXPECT_NE(c.envelope->inner_lateral, a.envelope->inner_lateral) << "theta_max must change the box's inner bound";
  std::filesystem::remove(path);
}

TEST(WalkConfig, ShippedFileLoads) {
  const WalkConfig c = loadWalkConfig(shipped());
  EXPECT_EQ(c.settings.wbc.tasks.size(), 7u);
  EXPECT_EQ(c.settings.wbc.tasks[0].name, "com");
  EXPECT_EQ(c.settings.wbc.tasks[1].frame, "l_sole");
  EXPECT_DOUBLE_EQ(c.settings.sim.time_step, 0.001);
  EXPECT_DOUBLE_EQ(c.settings.wbc.dt, 0.01);
  EXPECT_DOUBLE_EQ(c.settings.gait.dt, 0.01);
  EXPECT_TRUE(c.settings.state_feedback);  // balance feedback on by default (issue 16)
  EXPECT_TRUE(c.settings.use_stabilizer);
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
  EXPECT_NE(y.find("feedback: stabilizer"), std::string::npos) << y;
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
              "contact_chains, foot_chains, all, implicit_pd or bounded, got 'springs'");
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
              "controller.tasks.com.gain", "gain * dt must be below 1");
  expectError(variant("joint_filter", "  joint_filter: 0.0 ", "  joint_filter: -1.0 "), "estimation.joint_filter",
              "must be in [0, 10] s");
}

// The task types' own keys are read and checked through the registry (wbc/task_registry.hpp): each mistake is a
// ConfigError at the task's key, saying what was expected.
TEST(WalkConfig, TaskTypeKeysAreCheckedThroughTheRegistry) {
  const std::string posture = "    posture: {type: posture,";
  auto add = [&](const std::string& name, const std::string& task) {
    return variant(name, posture, "    " + task + "\n" + posture);
  };
  const std::string box = "box: {type: relative_position, frame: r_hand_dh_frame, gain: 5.0, weight: 1.0";
  expectError(add("tt_type", "box: {type: relative_pos, frame: r_hand_dh_frame, gain: 5.0, weight: 1.0}"),
              "controller.tasks.box.type",
              "unknown task type 'relative_pos' (known types: com, pose, position, orientation, height, posture, "
              "relative_position, joint) (did you mean 'relative_position'?)");
  expectError(add("tt_missing", box + "}"), "controller.tasks.box.relative_to", "missing required key");
  expectError(add("tt_frame", box + ", relative_to: l_hand_dh_fram}"), "controller.tasks.box.relative_to",
              "unknown frame 'l_hand_dh_fram' (did you mean 'l_hand_dh_frame'?)");
  expectError(add("tt_choice", box + ", relative_to: l_hand_dh_frame, expressed_in: base}"),
              "controller.tasks.box.expressed_in", "expected one of relative_to, world, got 'base'");
  expectError(add("tt_same", box + ", relative_to: r_hand_dh_frame}"), "controller.tasks.box",
              "relative_to must differ from frame");
  expectError(add("tt_other", "lf: {type: pose, frame: l_sole, relative_to: r_sole, gain: 5.0, weight: 1.0}"),
              "controller.tasks.lf.relative_to",
              "a pose task takes no 'relative_to' (a key of relative_position tasks");
  expectError(add("tt_noframe", "c2: {type: com, frame: root_link, gain: 5.0, weight: 1.0}"),
              "controller.tasks.c2.frame", "a com task takes no 'frame'");
  expectError(add("tt_joint", "neck: {type: joint, joints: [neck_pitch, neck_rol], gain: 5.0, weight: 1.0}"),
              "controller.tasks.neck.joints[1]", "unknown joint 'neck_rol' (did you mean 'neck_roll'?)");
  expectError(add("tt_twice", "neck: {type: joint, joints: [neck_pitch, neck_pitch], gain: 5.0, weight: 1.0}"),
              "controller.tasks.neck.joints[1]", "joint 'neck_pitch' is listed twice");
  expectError(add("tt_typo", "neck: {type: joint, joints: [neck_pitch], gain: 5.0, weight: 1.0, enable: false}"),
              "controller.tasks.neck.enable", "did you mean 'enabled'");
  expectError(add("tt_gain", "neck: {type: joint, joints: [neck_pitch], gain: -1.0, weight: 1.0}"),
              "controller.tasks.neck.gain", "expected a number >= 0");
  expectError(variant("tt_posture", "    posture: {type: posture, gain: 5.0, weight: 0.01, priority: 0}",
                      "    posture: {type: posture, gain: 5.0, weight: 0.01, priority: 0}\n"
                      "    neck: {type: joint, joints: [neck_pitch], gain: 5.0, weight: 1.0, priority: 1}"),
              "controller.tasks.posture.priority", "must be in the lowest priority level (1), got 0");
}

// A configuration with the two newer types loads, and its effective configuration (walkConfigYaml) writes every
// task key back in the same schema: read again, it gives the same tasks.
TEST(WalkConfig, EffectiveConfigurationWritesEveryTaskKeyBack) {
  const auto v = variant("tt_ok", "    posture: {type: posture,",
                         "    box: {type: relative_position, frame: r_hand_dh_frame, relative_to: l_hand_dh_frame, "
                         "expressed_in: world, gain: 5.0, weight: 1.0, enabled: false}\n"
                         "    neck: {type: joint, joints: [neck_yaw, neck_pitch], gain: 2.0, weight: 0.5}\n"
                         "    posture: {type: posture,");
  const WalkConfig c = loadWalkConfig(v.first);
  ASSERT_EQ(c.settings.wbc.tasks.size(), 9u);
  const auto& box = c.settings.wbc.tasks[6];
  EXPECT_EQ(box.type, "relative_position");
  EXPECT_EQ(box.frame, "r_hand_dh_frame");
  EXPECT_EQ(box.parameters.string("relative_to"), "l_hand_dh_frame");
  EXPECT_EQ(box.parameters.string("expressed_in"), "world");
  EXPECT_FALSE(box.enabled);
  const auto& neck = c.settings.wbc.tasks[7];
  EXPECT_EQ(neck.parameters.strings("joints"), (std::vector<std::string>{"neck_yaw", "neck_pitch"}));
  EXPECT_TRUE(neck.frame.empty());
  const std::string written = testing::binaryPath("tests/config_variants/walk_effective.yaml");
  std::ofstream(written) << walkConfigYaml(c);
  const WalkConfig again = loadWalkConfig(written);
  ASSERT_EQ(again.settings.wbc.tasks.size(), c.settings.wbc.tasks.size());
  for (size_t i = 0; i < c.settings.wbc.tasks.size(); ++i) {
    const auto& a = c.settings.wbc.tasks[i];
    const auto& b = again.settings.wbc.tasks[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.type, b.type);
    EXPECT_EQ(a.frame, b.frame);
    EXPECT_EQ(a.gain, b.gain);
    EXPECT_EQ(a.weight, b.weight);
    EXPECT_EQ(a.priority, b.priority);
    EXPECT_EQ(a.enabled, b.enabled);
    EXPECT_EQ(a.parameters.keys(), b.parameters.keys()) << a.name;
  }
  EXPECT_EQ(again.settings.wbc.tasks[7].parameters.strings("joints"), neck.parameters.strings("joints"));
  EXPECT_DOUBLE_EQ(again.settings.wbc.contact_moment_arm, c.settings.wbc.contact_moment_arm);
  std::filesystem::remove(v.first);
  std::filesystem::remove(written);
}

}  // namespace
}  // namespace locoman::io
