// Operator files and the calibration configuration: written files read back exactly; the retargeting
// configuration's three limb_ratios forms; every mistake names the file, the line and the key.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "calibration_fixture.hpp"
#include "locoman/core/error.hpp"
#include "locoman/io/operator_file.hpp"
#include "text_files.hpp"

namespace locoman::calibration {
namespace {

using locoman::testing::readFile;
using locoman::testing::lineOf;

using testing::icub;

std::string dir() {
  const std::string d = locoman::testing::binaryPath("tests/calibration_io");
  std::filesystem::create_directories(d);
  return d;
}

OperatorFile sample() {
  OperatorFile f;
  f.name = "alice";
  f.recording = "data/xsens_recordings/N-box";
  f.date = "2026-01-01T00:00:00Z";
  f.loss = "cauchy";
  f.data_hash = "fnv1a64:0123456789abcdef";
  f.commit = "abc";
  for (int c = 0; c < kNumChains; ++c) {
    OperatorRatio& r = f.ratios[static_cast<size_t>(c)];
    r.value = 0.4 + 0.01 * c;
    r.sigma = 0.003;
    r.sigma_bootstrap = 0.004 + 0.001 * c;
    r.static_ratio = 0.5;
    r.closed_form = r.value;
    r.identified = c != 2;
    if (!r.identified) r.reason = "sigma 0.03 > 0.020 (refused)";
    r.residual_rms = 0.01;
    r.human_length = 0.6;
    r.robot_length = 0.3;
  }
  f.correlation(0, 1) = f.correlation(1, 0) = 0.25;
  f.bootstrap_correlation(2, 3) = f.bootstrap_correlation(3, 2) = std::numeric_limits<double>::quiet_NaN();
  f.frames_used = 100;
  f.samples_total = 1000;
  return f;
}

void expectError(const std::string& path, int line, const std::string& key, const std::string& fragment,
                 bool retargeting = false) {
  try {
    if (retargeting) {
      (void)io::loadRetargetConfig(path, *icub().robot->model);
    } else {
      (void)io::readOperatorFile(path);
    }
    ADD_FAILURE() << "expected a ConfigError for " << path;
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.keyPath(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(OperatorFile, WrittenFileReadsBackExactly) {
  const std::string p = dir() + "/alice.yaml";
  const OperatorFile f = sample();
  io::writeOperatorFile(p, f);
  const OperatorFile g = io::readOperatorFile(p);
  EXPECT_EQ(g.name, "alice");
  EXPECT_EQ(g.data_hash, f.data_hash);
  EXPECT_EQ(g.chain_origin, "limb_root");
  for (int c = 0; c < kNumChains; ++c) {
    const auto k = static_cast<size_t>(c);
    EXPECT_NEAR(g.ratios[k].value, f.ratios[k].value, 1e-6);
    EXPECT_NEAR(g.ratios[k].sigma_bootstrap, f.ratios[k].sigma_bootstrap, 1e-8);
    EXPECT_EQ(g.ratios[k].identified, f.ratios[k].identified);
    EXPECT_EQ(g.ratios[k].reason, f.ratios[k].reason);
  }
  EXPECT_NEAR(g.correlation(1, 0), 0.25, 1e-12);
  EXPECT_TRUE(std::isnan(g.bootstrap_correlation(3, 2)));
  // The layout: ratios first, then correlations, residual RMS, outlier share, frames, hash, commit.
  const std::string text = readFile(p);
  EXPECT_LT(lineOf(text, "ratios:"), lineOf(text, "correlations:"));
  EXPECT_LT(lineOf(text, "correlations:"), lineOf(text, "residual_rms:"));
  EXPECT_LT(lineOf(text, "residual_rms:"), lineOf(text, "\noutlier_share:"));
  EXPECT_LT(lineOf(text, "frames_used:"), lineOf(text, "data_hash:"));
  EXPECT_LT(lineOf(text, "data_hash:"), lineOf(text, "commit:"));
}

std::string variant(const std::string& name, const std::string& from, const std::string& to) {
  std::string text = readFile(dir() + "/alice.yaml");
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  if (pos != std::string::npos) text.replace(pos, from.size(), to);
  const std::string p = dir() + "/" + name + ".yaml";
  std::ofstream(p) << text;
  return p;
}

TEST(OperatorFile, MistakesNameFileLineAndKey) {
  io::writeOperatorFile(dir() + "/alice.yaml", sample());
  const std::string text = readFile(dir() + "/alice.yaml");
  // A missing chain.
  std::string p = variant("no_chain", "  pelvis_height:\n", "  pelvis_heigth:\n");
  expectError(p, lineOf(readFile(p), "pelvis_heigth:"), "ratios.pelvis_heigth", "did you mean 'pelvis_height'");
  // NaN (not null) where a number is required.
  p = variant("nan", "value: 0.4\n", "value: .nan\n");
  expectError(p, lineOf(readFile(p), "value: .nan"), "ratios.head.value", "expected a finite number");
  // An unidentified ratio without its reason.
  p = variant("no_reason", "    reason: \"sigma 0.03 > 0.020 (refused)\"\n", "");
  expectError(p, lineOf(readFile(p), "  right_arm:"), "ratios.right_arm.reason", "missing required key");
  // Unknown key and schema version.
  p = variant("unknown", "frames_used: 100", "frames_used: 100\nframes_use: 3");
  expectError(p, lineOf(readFile(p), "frames_use: 3"), "frames_use", "unknown key");
  p = variant("schema", "schema_version: 1", "schema_version: 2");
  expectError(p, lineOf(readFile(p), "schema_version"), "schema_version", "unsupported schema version 2");
  p = variant("origin", "chain_origin: limb_root", "chain_origin: shoulder");
  expectError(p, lineOf(readFile(p), "chain_origin:"), "chain_origin", "expected limb_root or waist, got 'shoulder'");
  // A file without the key was written before it: its ratios scale the waist vectors.
  p = variant("no_origin", "chain_origin: limb_root\n", "");
  EXPECT_EQ(io::readOperatorFile(p).chain_origin, "waist");
}

// ---- the retargeting configuration naming an operator file ----

std::string retargetingWith(const std::string& name, const std::string& limb_ratios) {
  std::string text = readFile(locoman::testing::sourcePath("problems/icub/retargeting.yaml"));
  const auto a = text.find("limb_ratios:");
  const auto b = text.find("safety:");
  text.replace(a, b - a, limb_ratios);
  const std::string p = dir() + "/" + name + "_retargeting.yaml";
  std::ofstream(p) << text;
  return p;
}

TEST(RetargetingConfig, OperatorFileTypedFormsAndErrors) {
  io::writeOperatorFile(dir() + "/alice.yaml", sample());
  const auto& model = *icub().robot->model;
  // Operator file, right arm unidentified: error naming the operator file's line of that chain and the reason.
  std::string p = retargetingWith("strict", "limb_ratios:\n  operator: alice.yaml\n");
  try {
    (void)io::loadRetargetConfig(p, model);
    ADD_FAILURE() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.file(), dir() + "/alice.yaml");
    EXPECT_EQ(e.line(), lineOf(readFile(dir() + "/alice.yaml"), "  right_arm:"));
    EXPECT_EQ(e.keyPath(), "ratios.right_arm");
    EXPECT_NE(std::string(e.what()).find("sigma 0.03 > 0.020 (refused)"), std::string::npos) << e.what();
  }
  // static: that chain at its static ratio, the others at their values.
  p = retargetingWith("static", "limb_ratios: {operator: alice.yaml, unidentified: static}\n");
  io::RetargetConfig c = io::loadRetargetConfig(p, model);
  EXPECT_NEAR(c.settings.ratios.head, 0.40, 1e-9);
  EXPECT_NEAR(c.settings.ratios.right_arm, 0.5, 1e-9);
  EXPECT_NEAR(c.settings.ratios.pelvis_height, 0.45, 1e-9);
  EXPECT_EQ(c.ratios_source, dir() + "/alice.yaml");
  ASSERT_TRUE(c.operator_file.has_value());
  // typed: that chain from the typed fallback.
  p = retargetingWith("typed", "limb_ratios:\n  operator: alice.yaml\n  unidentified: typed\n  typed: {head: 0.5, "
                               "left_arm: 0.6, right_arm: 0.61, left_leg: 0.4, right_leg: 0.41, pelvis_height: 0.45}\n");
  c = io::loadRetargetConfig(p, model);
  EXPECT_NEAR(c.settings.ratios.right_arm, 0.61, 1e-12);
  EXPECT_NEAR(c.settings.ratios.left_arm, 0.41, 1e-9);  // identified: the file's value
  // Six typed ratios.
  p = retargetingWith("six", "limb_ratios: {head: 0.5, left_arm: 0.6, right_arm: 0.61, left_leg: 0.4, right_leg: "
                             "0.41, pelvis_height: 0.45}\n");
  c = io::loadRetargetConfig(p, model);
  EXPECT_DOUBLE_EQ(c.settings.ratios.right_leg, 0.41);
  EXPECT_EQ(c.ratios_source, "typed");
  // Mistakes: typed and operator together, a typed fallback without unidentified: typed, an unknown policy, a
  // missing operator file.
  p = retargetingWith("both", "limb_ratios:\n  operator: alice.yaml\n  head: 0.5\n");
  expectError(p, lineOf(readFile(p), "  head: 0.5"), "limb_ratios.head", "exclude each other", true);
  p = retargetingWith("stray_typed", "limb_ratios:\n  operator: alice.yaml\n  typed: {head: 0.5}\n");
  expectError(p, lineOf(readFile(p), "  typed:"), "limb_ratios.typed", "only with unidentified: typed", true);
  p = retargetingWith("policy", "limb_ratios:\n  operator: alice.yaml\n  unidentified: guess\n");
  expectError(p, lineOf(readFile(p), "  unidentified:"), "limb_ratios.unidentified", "expected error, static or typed", true);
  p = retargetingWith("missing", "limb_ratios:\n  operator: nobody.yaml\n");
  expectError(p, lineOf(readFile(p), "  operator:"), "limb_ratios.operator", "does not exist", true);
  // Ratios calibrated for other vectors: a file of chain_origin waist under the shipped limb_root retargeting.
  OperatorFile w = sample();
  w.chain_origin = "waist";
  io::writeOperatorFile(dir() + "/walt.yaml", w);
  p = retargetingWith("origin", "limb_ratios: {operator: walt.yaml, unidentified: static}\n");
  expectError(p, lineOf(readFile(p), "limb_ratios:"), "limb_ratios.operator",
              "was calibrated with chain_origin waist, this retargeting uses limb_root", true);
}

TEST(CalibrationConfig, ShippedFileAndMistakes) {
  const auto& cfg = icub().config;
  EXPECT_EQ(cfg.settings.loss, Loss::kCauchy);
  EXPECT_EQ(cfg.settings.bootstrap_resamples, 200);
  EXPECT_EQ(cfg.settings.robot_chain_frames[static_cast<size_t>(index(Chain::kLeftLeg))].size(), 3u);
  const std::string shipped = readFile(locoman::testing::sourcePath("problems/icub/calibration.yaml"));
  auto write = [&](const std::string& name, const std::string& from, const std::string& to) {
    std::string text = shipped;
    const auto pos = text.find(from);
    EXPECT_NE(pos, std::string::npos) << from;
    text.replace(pos, from.size(), to);
    const std::string p = dir() + "/" + name + "_calibration.yaml";
    std::ofstream(p) << text;
    return p;
  };
  auto expectCfg = [&](const std::string& p, const std::string& key, const std::string& fragment) {
    try {
      (void)io::loadCalibrationConfig(p);
      ADD_FAILURE() << "expected a ConfigError for " << p;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.keyPath(), key) << e.what();
      EXPECT_GT(e.line(), 0) << e.what();
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expectCfg(write("loss", "loss: cauchy", "loss: tukey"), "fit.loss", "expected cauchy, huber or least_squares");
  expectCfg(write("chain", "  right_leg: [r_hip_2", "  right_legs: [r_hip_2"), "robot_chains.right_legs", "did you mean 'right_leg'");
  expectCfg(write("boot", "bootstrap_resamples: 200", "bootstrap_resamples: 1"), "uncertainty.bootstrap_resamples", "0 (no bootstrap)");
  expectCfg(write("bounds", "bounds: [0.2, 1.5]", "bounds: [0.8, 0.3]"), "fit.bounds", "0 < lower < upper");
  expectCfg(write("nan", "max_sigma: 0.02", "max_sigma: .nan"), "uncertainty.max_sigma", "expected a finite number");
}

}  // namespace
}  // namespace locoman::calibration
