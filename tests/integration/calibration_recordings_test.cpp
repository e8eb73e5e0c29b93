// The calibration on the authors' real recordings (data/xsens_recordings, eight single-purpose takes of 4-14 s,
// none of them the 90 s protocol): every fit converges with a full-rank posterior; the static length ratios lie in
// the authors' published range; the retargeting with the calibrated operator file (the chains the recording does
// not identify keep the typed ratios) tracks at least as well as with the typed ratios: the hand and head
// Cartesian targets against the forward kinematics of the joint targets over the recording (trackingError()).
// The authors' published range 0.43-0.55 (their chains: hands from the shoulders, feet from the hips) is asserted
// where it holds on the fitted ratios: the arms of the two takes that move them from an N-pose latch (N-box,
// Nupperbody: 0.475-0.535; refused there by sigma 0.021-0.038 > 0.02, the takes are 7-17 s). The identified ratios are
// the heads' (N-shift, Ntorso, N-box), at 0.22-0.28: asserted at that level (docs/calibration.md says why).
// The table printed here is the one in docs/calibration.md.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "../unit/calibration/calibration_fixture.hpp"
#include "locoman/calibration/operator_file.hpp"
#include "locoman/io/operator_file.hpp"

namespace locoman::calibration {
namespace {

using testing::icub;
using testing::recording;
using testing::recordingPath;

TEST(CalibrationRecordings, CalibratedFileTracksAtLeastAsWellAsTheTypedRatios) {
  const auto& ic = icub();
  const CalibrationRobot robot = ic.calibration_robot();
  const CalibrationSettings& s = ic.config.settings;  // as shipped: what `locoman calibrate` runs
  const std::string dir = locoman::testing::binaryPath("tests/calibration_recordings");
  std::filesystem::create_directories(dir);
  std::printf("recording   | estimates (* identified: used; else refused, the typed ratio kept) | RMS head / hands cm: typed -> calibrated\n");
  for (const char* name : {"N-squat", "N-shift", "N-oneFoot", "T-N", "Nupperbody", "Ntorso", "Tbottle", "N-box"}) {
    SCOPED_TRACE(name);
    const auto& samples = recording(name);
    const CalibrationResult r = calibrate(samples, robot, s);
    EXPECT_TRUE(r.converged) << r.solver_message;
    EXPECT_TRUE(r.covariance_ok);
    EXPECT_TRUE(r.human.rigid) << r.human.message;
    // The operator file through the retargeting configuration (unidentified chains keep the typed ratios).
    const std::string op = dir + "/" + name + ".yaml";
    io::writeOperatorFile(op, makeOperatorFile(r, name, recordingPath(name), 0, recordingHash(recordingPath(name))));
    std::string text;
    {
      std::ifstream f(locoman::testing::sourcePath("problems/icub/retargeting.yaml"));
      text.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
    }
    const auto a = text.find("limb_ratios:");
    const auto b = text.find("safety:");
    ASSERT_NE(a, std::string::npos);
    text.replace(a, b - a,
                 "limb_ratios: {operator: " + std::string(name) +
                     ".yaml, unidentified: typed, typed: {head: 0.545, hands: 0.509, feet: 0.485, base_z: 0.457}}\n");
    const std::string cfg = dir + "/" + name + "_retargeting.yaml";
    std::ofstream(cfg) << text;
    const io::RetargetConfig calibrated = io::loadRetargetConfig(cfg, *ic.robot->model);
    EXPECT_EQ(calibrated.ratios_source, op);
    for (const Chain c : kChains) {
      const double want = r[c].identified ? r[c].value : ratioOf(ic.retarget.settings.ratios, c);
      EXPECT_NEAR(ratioOf(calibrated.settings.ratios, c), want, 1e-5) << name;  // the file's 6 digits
    }
    const TrackingError typed = trackingError(samples, robot, ic.retarget.settings.ratios);
    const TrackingError cal = trackingError(samples, robot, calibrated.settings.ratios);
    ASSERT_GT(typed.ticks, 100);
    EXPECT_EQ(typed.ticks, cal.ticks);
    EXPECT_LE(cal.rms[0], typed.rms[0] + 1e-4) << "head";
    EXPECT_LE(cal.handsRms(), typed.handsRms() + 1e-4) << "hands";
    if (std::string(name) == "N-box" || std::string(name) == "Nupperbody") {
      for (const Chain c : {Chain::kLeftArm, Chain::kRightArm}) {
        EXPECT_GE(r[c].value, 0.43) << name << " " << calibration::name(c);
        EXPECT_LE(r[c].value, 0.55) << name << " " << calibration::name(c);
      }
    }
    for (const Chain c : kChains) {
      if (!r[c].identified) continue;
      EXPECT_EQ(c, Chain::kHead) << name << ": " << calibration::name(c) << " identified (measured: heads only)";
      EXPECT_GE(r[c].value, 0.20) << name;
      EXPECT_LE(r[c].value, 0.30) << name;
    }
    std::printf("%-11s |", name);
    for (const Chain c : kChains) std::printf(" %.3f%s", r[c].value, r[c].identified ? "*" : " ");
    std::printf(" | %.2f / %.2f -> %.2f / %.2f\n", 100 * typed.rms[0], 100 * typed.handsRms(), 100 * cal.rms[0],
                100 * cal.handsRms());
  }
}

TEST(CalibrationRecordings, RefusedRatiosSayWhy) {
  // T-N (4 s: arms from the T-pose down) does not move the legs or the pelvis: refused with the motion reason.
  const auto& ic = icub();
  CalibrationSettings s = ic.config.settings;
  s.bootstrap_resamples = 50;
  const CalibrationResult r = calibrate(recording("T-N"), ic.calibration_robot(), s);
  for (const Chain c : {Chain::kLeftLeg, Chain::kRightLeg, Chain::kPelvisHeight}) {
    EXPECT_FALSE(r[c].identified) << name(c);
    EXPECT_NE(r[c].reason.find("motion under 0.050 m"), std::string::npos) << r[c].reason;
  }
}

}  // namespace
}  // namespace locoman::calibration
