// The calibration module against independent references: the MVN joint convention re-checked on another
// recording, Stage H against known lengths and the authors' iCub numbers, Stage R against the normal equations
// (least squares) and its own closed form (robust), the errors-in-variables correction, the bootstrap's
// determinism, the negative controls that must be refused or flagged, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "calibration_fixture.hpp"
#include "locoman/core/error.hpp"

namespace locoman::calibration {
namespace {

using testing::icub;
using testing::motionSources;
using testing::protocolCorruption;
using testing::protocolMotion;
using testing::recording;
using testing::sourceSkeleton;

CalibrationSettings quickSettings() {
  CalibrationSettings s = icub().config.settings;
  s.bootstrap_resamples = 0;
  return s;
}

SyntheticRecording syntheticRecording(const SyntheticMotion& m, const SyntheticCorruption& c, double height = 1.75) {
  SyntheticSubject subject;
  subject.height = height;
  subject.left_forearm_extra = 0.02;
  return synthesize(sourceSkeleton(), subject, m, c, motionSources());
}

// ---- MVN model ----

TEST(MvnSkeleton, ZxyConventionReproducesAnotherRecordingsOrientations) {
  // Fitted from Tbottle, checked on T-N (a T-pose to N-pose: the shoulders through 65 degrees).
  const MvnSkeleton& sk = sourceSkeleton();
  for (int j = 0; j < mocap::kNumJoints; ++j) {
    EXPECT_LT(sk.joints[static_cast<size_t>(j)].fit_rms, 0.005) << mocap::kJointNames[static_cast<size_t>(j)];
    EXPECT_LT(jointModelError(sk, j, recording("T-N")), 0.005) << mocap::kJointNames[static_cast<size_t>(j)];
  }
  // Control: the same model with the Euler order of the shoulder swapped (XZY) does not fit.
  MvnSkeleton wrong = sk;
  wrong.joints[static_cast<size_t>(mocap::Joint::kRightShoulder)].sign.x() *= -1.0;
  EXPECT_GT(jointModelError(wrong, static_cast<int>(mocap::Joint::kRightShoulder), recording("T-N")), 0.05);
}

TEST(MvnSkeleton, ForwardKinematicsReproducesTheRecordingsPositions) {
  // From the pelvis pose and the joint angles alone, every segment of Tbottle within 1 cm (MVN's own model; its
  // hip and ankle offsets vary by 1-2 mm in the data).
  const MvnSkeleton& sk = sourceSkeleton();
  const auto& rec = recording("Tbottle");
  double worst = 0.0;
  for (size_t i = 0; i < rec.size(); i += 20) {
    mocap::HumanSample out;
    sk.forward(rec[i].segment_position[0], rec[i].segment_orientation[0], rec[i].joint_angles, out);
    for (int g = 0; g < mocap::kNumSegments; ++g) {
      worst = std::max(worst, (out.segment_position[static_cast<size_t>(g)] - rec[i].segment_position[static_cast<size_t>(g)]).norm());
    }
  }
  EXPECT_LT(worst, 0.01);
}

// ---- Stage H ----

TEST(StageH, ShippedRecordingsAreRigidAndTheStaticRatiosMatchThePublishedRange) {
  const auto& ic = icub();
  const auto robot = ic.calibration_robot();
  const auto len = robotChainLengths(*robot.model, robot.frames, robot.q_home, ic.config.settings.robot_chain_frames);
  // The authors' iCub hip-foot 43.5 cm is thigh 0.2345 + shank 0.2005 m (doc/limbRatio.txt).
  EXPECT_NEAR(len[static_cast<size_t>(index(Chain::kLeftLeg))], 0.435, 0.001);
  EXPECT_NEAR(len[static_cast<size_t>(index(Chain::kRightLeg))], 0.435, 0.001);
  for (const char* rec : {"N-squat", "N-shift", "N-oneFoot", "T-N", "Nupperbody", "Ntorso", "Tbottle", "N-box"}) {
    SCOPED_TRACE(rec);
    const SegmentLengths h = estimateSegmentLengths(recording(rec), ic.config.settings.segments);
    EXPECT_TRUE(h.rigid) << h.message;
    EXPECT_LT(h.worst_residual_rms, 0.005);
    // The authors' published ratios span 0.431-0.545 (two operators); these operators' length ratios lie there.
    for (const Chain c : kChains) {
      const double r = len[static_cast<size_t>(index(c))] / h.chain_length[static_cast<size_t>(index(c))];
      EXPECT_GT(r, 0.43) << name(c);
      EXPECT_LT(r, 0.56) << name(c);
    }
  }
}

// Stage H on a BVH source (data/mocap/xsens_test_mocap.bvh, MVN's own BVH export of an upper-body take: 23 joints,
// 112 frames): its positions come from the file's skeleton, so Stage H must read back the skeleton's offsets. The
// reference lengths are parsed here from the file's text (each JOINT's OFFSET line, cm), independently of the BVH
// reader and of Stage H. Noise-free: every joint within 1e-6 m; with 1 cm / 1 degree noise on the segment poses
// (a real estimate, as on optical data): within 5 mm, the chains within 6 mm.
std::map<std::string, double> bvhOffsetLengths(const std::string& file) {
  std::ifstream in(file);
  std::map<std::string, double> len;
  std::string line, joint;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "ROOT" || word == "JOINT") {
      ls >> joint;
    } else if (word == "End") {
      joint.clear();
    } else if (word == "OFFSET" && !joint.empty()) {
      double x = 0.0, y = 0.0, z = 0.0;
      ls >> x >> y >> z;
      len[joint] = 0.01 * std::sqrt(x * x + y * y + z * z);  // cm -> m
      joint.clear();
    } else if (word == "MOTION") {
      break;
    }
  }
  return len;
}

TEST(StageH, RecoversTheSegmentLengthsOfABvhSkeleton) {
  const std::string file = locoman::testing::sourcePath("data/mocap/xsens_test_mocap.bvh");
  const auto offsets = bvhOffsetLengths(file);
  ASSERT_EQ(offsets.size(), 23u);
  // MVN joint -> the BVH joint whose OFFSET is the child segment's origin in the parent's frame (MVN's export names).
  const std::array<const char*, mocap::kNumJoints> child = {
      "Chest",       "Chest2",        "Chest3",     "Chest4",     "Neck",         "Head",
      "RightCollar", "RightShoulder", "RightElbow", "RightWrist", "LeftCollar",   "LeftShoulder",
      "LeftElbow",   "LeftWrist",     "RightHip",   "RightKnee",  "RightAnkle",   "RightToe",
      "LeftHip",     "LeftKnee",      "LeftAnkle",  "LeftToe"};
  auto truth = [&](int j) { return offsets.at(child[static_cast<size_t>(j)]); };
  std::array<double, kNumChains - 1> chain_truth{};
  chain_truth[static_cast<size_t>(index(Chain::kHead))] = 0.5 * truth(0) + truth(1) + truth(2) + truth(3) + truth(4) + truth(5);
  chain_truth[static_cast<size_t>(index(Chain::kLeftArm))] = offsets.at("LeftElbow") + offsets.at("LeftWrist");
  chain_truth[static_cast<size_t>(index(Chain::kRightArm))] = offsets.at("RightElbow") + offsets.at("RightWrist");
  chain_truth[static_cast<size_t>(index(Chain::kLeftLeg))] = offsets.at("LeftKnee") + offsets.at("LeftAnkle");
  chain_truth[static_cast<size_t>(index(Chain::kRightLeg))] = offsets.at("RightKnee") + offsets.at("RightAnkle");

  const std::vector<mocap::HumanSample> clean = mocap::readHumanMotion(file);
  ASSERT_GT(clean.size(), 100u);
  ASSERT_TRUE(clean.front().has_segment_poses);
  SegmentLengthSettings exact = icub().config.settings.segments;
  exact.symmetry_sigma = 0.0;  // the file's skeleton, not a mirrored one
  const SegmentLengths h = estimateSegmentLengths(clean, exact);
  EXPECT_TRUE(h.converged) << h.solver_message;
  EXPECT_TRUE(h.rigid) << h.message;
  for (int j = 0; j < mocap::kNumJoints; ++j) {
    EXPECT_NEAR(h.joints[static_cast<size_t>(j)].length, truth(j), 1e-6) << mocap::kJointNames[static_cast<size_t>(j)];
  }
  for (int c = 0; c < kNumChains - 1; ++c) {
    EXPECT_NEAR(h.chain_length[static_cast<size_t>(c)], chain_truth[static_cast<size_t>(c)], 1e-6) << kChainNames[static_cast<size_t>(c)];
  }

  // The same take with 1 cm position and 1 degree orientation noise per segment and sample (the shipped settings,
  // symmetry prior included).
  std::vector<mocap::HumanSample> noisy = clean;
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  const double deg = 3.14159265358979323846 / 180.0;
  for (auto& s : noisy) {
    for (size_t k = 0; k < s.segment_position.size(); ++k) {
      s.segment_position[k] += 0.01 * Eigen::Vector3d(g(rng), g(rng), g(rng));
      const Eigen::Vector3d w = deg * Eigen::Vector3d(g(rng), g(rng), g(rng));
      s.segment_orientation[k] = (s.segment_orientation[k] * Eigen::Quaterniond(Eigen::AngleAxisd(w.norm(), w.normalized()))).normalized();
    }
  }
  const SegmentLengths hn = estimateSegmentLengths(noisy, icub().config.settings.segments);
  EXPECT_TRUE(hn.converged) << hn.solver_message;
  EXPECT_FALSE(hn.rigid) << "1 cm of noise is above the 5 mm integrity threshold";
  double worst = 0.0;
  for (int j = 0; j < mocap::kNumJoints; ++j) worst = std::max(worst, std::abs(hn.joints[static_cast<size_t>(j)].length - truth(j)));
  EXPECT_LT(worst, 0.005);
  for (int c = 0; c < kNumChains - 1; ++c) {
    EXPECT_NEAR(hn.chain_length[static_cast<size_t>(c)], chain_truth[static_cast<size_t>(c)], 0.006) << kChainNames[static_cast<size_t>(c)];
  }
  std::printf("Stage H on BVH with noise: worst joint length error %.2f mm\n", 1000.0 * worst);
}

// The rigidity screening (extractChainSeries with Stage H's offsets) leaves out exactly the outlier samples: every
// sample of the 10 cm bursts (2 %) under 1 cm / 1 degree noise, and none of the same recording without the
// bursts, nor of the shipped MVN recordings. (Its earlier form, the largest joint residual against 5 x its median,
// let 1-29 of 43-60 burst samples per seed through on the Monte Carlo's seeds 1-4.)
TEST(StageR, RigidityScreeningLeavesOutTheOutlierSamplesAndNoOthers) {
  const auto& ic = icub();
  const CalibrationRobot robot = ic.calibration_robot();
  const CalibrationSettings s = quickSettings();
  for (std::uint64_t seed = 1; seed <= 2; ++seed) {
    SCOPED_TRACE(seed);
    SyntheticCorruption c = protocolCorruption(seed);
    c.dropouts = 0;
    const SyntheticRecording rec = syntheticRecording(protocolMotion(seed, 12.0), c);
    ASSERT_GT(rec.outlier_samples, 0);
    const SegmentLengths h = estimateSegmentLengths(rec.samples, s.segments);
    EXPECT_EQ(extractChainSeries(rec.samples, robot, s, &h).samples_nonrigid, rec.outlier_samples);
    c.outlier_share = 0.0;
    const SyntheticRecording quiet = syntheticRecording(protocolMotion(seed, 12.0), c);
    const SegmentLengths hq = estimateSegmentLengths(quiet.samples, s.segments);
    EXPECT_EQ(extractChainSeries(quiet.samples, robot, s, &hq).samples_nonrigid, 0);
  }
  for (const char* name : {"N-squat", "N-shift", "N-oneFoot", "T-N", "Nupperbody", "Ntorso", "Tbottle", "N-box"}) {
    const SegmentLengths h = estimateSegmentLengths(recording(name), s.segments);
    EXPECT_EQ(extractChainSeries(recording(name), robot, s, &h).samples_nonrigid, 0) << name;
  }
}

// A burst inside the latch window (the N-pose averaged into the reference) is left out of the reference as it is of
// the fit: the ratios equal those of the same recording with the burst's samples missing. Before, the reference took
// every finite sample, and a burst there was a constant error in every delta (the Monte Carlo's seed 3 without any
// noise: head 0.8465 against 0.8652; that mechanism was most of the head's and the legs' bias). Control: without the
// screening (no Stage H offsets) the same burst moves the ratios.
TEST(StageR, AnOutlierBurstInTheLatchWindowStaysOutOfTheReference) {
  const auto& ic = icub();
  const CalibrationRobot robot = ic.calibration_robot();
  const CalibrationSettings s = quickSettings();
  SyntheticCorruption none;
  const SyntheticRecording rec = syntheticRecording(protocolMotion(3, 12.0), none);
  std::vector<mocap::HumanSample> burst = rec.samples, missing = rec.samples;
  for (size_t k = 10; k < 30; ++k) {  // 0.1-0.3 s: inside the 0.5 s latch window
    for (size_t g = 0; g < burst[k].segment_position.size(); ++g) {
      const double a = 0.7 * static_cast<double>(g);
      burst[k].segment_position[g] += 0.08 * Eigen::Vector3d(std::cos(a), std::sin(a), std::cos(2.0 * a));
      missing[k].segment_position[g].setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  const SegmentLengths h = estimateSegmentLengths(burst, s.segments);
  const ChainSeries screened = extractChainSeries(burst, robot, s, &h);
  EXPECT_EQ(screened.samples_nonrigid, 20);
  std::array<double, kNumChains> prior{};
  prior.fill(0.5);
  const CalibrationResult a = fitRatios(screened, prior, s);
  const CalibrationResult b = fitRatios(extractChainSeries(missing, robot, s), prior, s);
  const CalibrationResult control = fitRatios(extractChainSeries(burst, robot, s), prior, s);
  double moved = 0.0;
  for (int c = 0; c < kNumChains; ++c) {
    const auto k = static_cast<size_t>(c);
    EXPECT_NEAR(a.chains[k].value, b.chains[k].value, 1e-6) << kChainNames[k];
    moved = std::max(moved, std::abs(control.chains[k].value - b.chains[k].value));
  }
  EXPECT_GT(moved, 0.01) << "control: the burst unscreened moves some ratio";
}

// The noise sandwich against its closed form: least squares on exact linear data y = s h + b (the residual zero),
// white noise of tau_y on the robot side and tau_h on the human side per component and frame: the ratio's
// variance is (tau_y^2 + s^2 tau_h^2) / sum |h - mean h|^2 (the prior and the offsets' prior aside: under 1 %
// here). With the whitening at tau_y and no human noise it equals ceres::Covariance's unscaled sigma.
TEST(StageR, NoiseSandwichMatchesTheClosedForm) {
  CalibrationSettings s = quickSettings();
  s.loss = Loss::kLeastSquares;
  s.robust_scale = false;
  s.errors_in_variables = false;
  const double tau_y = 0.004, s_true = 0.6;
  s.residual_sigma = tau_y;
  for (const double tau_h : {0.0, 0.003}) {
    SCOPED_TRACE(tau_h);
    ChainSeries series;
    const int N = 400;
    std::array<double, kNumChains> hh{};
    for (int c = 0; c < kNumChains; ++c) {
      const auto cc = static_cast<size_t>(c);
      const int d = dimension(kChains[cc]);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int t = 0; t < N; ++t) {
        Eigen::Vector3d h(0.1 * std::sin(0.1 * t + c), 0.08 * std::cos(0.13 * t), 0.05 * std::sin(0.07 * t + 0.5 * c));
        if (d == 1) h.tail<2>().setZero();
        series.human[cc].push_back(h);
        series.robot[cc].push_back(s_true * h + Eigen::Vector3d(0.01, -0.02, 0.005));  // offset b
        Eigen::Matrix3d Sh = Eigen::Matrix3d::Zero(), Sy = Eigen::Matrix3d::Zero();
        Sh.topLeftCorner(d, d).setIdentity();
        Sy.topLeftCorner(d, d).setIdentity();
        series.human_cov[cc].push_back(tau_h * tau_h * Sh);
        series.robot_cov[cc].push_back(tau_y * tau_y * Sy);
        mean += h / N;
      }
      for (const auto& h : series.human[cc]) hh[cc] += (h - mean).head(d).squaredNorm();
    }
    for (int t = 0; t < N; ++t) series.t.push_back(0.1 * t);
    std::array<double, kNumChains> prior{};
    prior.fill(s_true);
    const CalibrationResult r = fitRatios(series, prior, s);
    ASSERT_TRUE(r.covariance_ok);
    for (int c = 0; c < kNumChains; ++c) {
      const auto cc = static_cast<size_t>(c);
      const ChainEstimate& e = r.chains[cc];
      EXPECT_NEAR(e.value, s_true, 1e-6) << kChainNames[cc];
      const double closed = std::sqrt((tau_y * tau_y + s_true * s_true * tau_h * tau_h) / hh[cc]);
      EXPECT_NEAR(e.sigma_noise / closed, 1.0, 0.01) << kChainNames[cc];
      if (tau_h == 0.0) {
        EXPECT_NEAR(e.sigma_noise / e.sigma_unscaled, 1.0, 0.01) << kChainNames[cc];
      }
    }
  }
}

TEST(StageH, FlagsAStreamThatIsNotRigid) {
  std::vector<mocap::HumanSample> v = recording("N-squat");
  for (size_t i = 0; i < v.size(); ++i) v[i].segment_position[static_cast<size_t>(mocap::Segment::kLeftHand)].z() += 0.03 * std::sin(0.1 * i);
  const SegmentLengths h = estimateSegmentLengths(v, icub().config.settings.segments);
  EXPECT_FALSE(h.rigid);
  EXPECT_NE(h.message.find("jLeftWrist"), std::string::npos) << h.message;
}

// ---- Stage R against independent references ----

TEST(StageR, LeastSquaresEqualsTheNormalEquations) {
  const auto robot = icub().calibration_robot();
  CalibrationSettings s = quickSettings();
  s.loss = Loss::kLeastSquares;
  s.errors_in_variables = false;
  const SyntheticRecording rec = syntheticRecording(protocolMotion(7, 12.0), protocolCorruption(7));
  const ChainSeries series = extractChainSeries(rec.samples, robot, s);
  const std::array<double, kNumChains> prior = {0.5, 0.6, 0.6, 0.5, 0.5, 0.55};
  const CalibrationResult r = fitRatios(series, prior, s);
  for (const Chain c : kChains) {
    const ChainEstimate& e = r[c];
    const LinearFit f = leastSquaresChain(series, c, prior[static_cast<size_t>(index(c))], e.residual_sigma, s);
    // Within the solver's tolerance (relative cost change 1e-10).
    EXPECT_NEAR(e.value, f.s, 2e-6) << name(c);
    for (int k = 0; k < dimension(c); ++k) EXPECT_NEAR(e.offset[k], f.b[k], 1e-6) << name(c);
  }
}

TEST(StageR, AnalyticJacobiansMatchNumericDifferences) {
  // Ceres's gradient checker (Solver::Options::check_gradients: numeric differences of every residual block at
  // every iteration, relative precision 1e-6) on Stage H's offset and mirror costs and on Stage R's chain and
  // prior costs, with the joint offsets estimated too (their Jacobian columns) and the Cauchy loss: a mismatch
  // would end a solve with FAILURE ("Gradient error detected") and the calibration would not converge (control,
  // done by hand: a 0.1 % error in Stage R's ratio or joint-offset columns or in Stage H's offset Jacobian fails
  // this test).
  const auto robot = icub().calibration_robot();
  CalibrationSettings s = quickSettings();
  s.check_gradients = true;
  s.segments.check_gradients = true;
  s.joint_offsets = true;
  s.segments.max_frames = 100;  // the check differentiates every block at every iteration: few frames
  s.frame_rate = 2.0;
  const SyntheticRecording rec = syntheticRecording(protocolMotion(8, 6.0), protocolCorruption(8));
  const CalibrationResult r = calibrate(rec.samples, robot, s);
  EXPECT_TRUE(r.human.converged) << r.human.solver_message;
  EXPECT_TRUE(r.converged) << r.solver_message;
  EXPECT_EQ(r.solver_message.find("radient"), std::string::npos) << r.solver_message;
  EXPECT_FALSE(r.joint_offsets.empty());
  // The check does not change the answer: the same calibration without it.
  s.check_gradients = false;
  s.segments.check_gradients = false;
  const CalibrationResult plain = calibrate(rec.samples, robot, s);
  for (const Chain c : kChains) EXPECT_NEAR(r[c].value, plain[c].value, 1e-9) << name(c);
}

TEST(StageR, RobustSolutionSatisfiesItsClosedForm) {
  const auto robot = icub().calibration_robot();
  const CalibrationSettings s = quickSettings();
  const SyntheticRecording rec = syntheticRecording(protocolMotion(8, 12.0), protocolCorruption(8));
  const CalibrationResult r = calibrate(rec.samples, robot, s);
  EXPECT_TRUE(r.converged);
  for (const Chain c : kChains) EXPECT_NEAR(r[c].closed_form, r[c].value, 1e-5) << name(c);
  // Control: the closed form at a perturbed ratio is not the solution.
  EXPECT_GT(std::abs(r[Chain::kLeftArm].value - 1.05 * r[Chain::kLeftArm].value), 1e-3);
}

TEST(StageR, ErrorsInVariablesRemovesTheAttenuation) {
  // Noise on the human side only: the least-squares ratio of the head (the chain that moves least) falls by
  // ~1.5 % without the correction and stays within 0.5 % with it (mean of three seeds against the clean fit).
  const auto robot = icub().calibration_robot();
  CalibrationSettings on = quickSettings(), off = quickSettings();
  on.loss = off.loss = Loss::kLeastSquares;
  off.errors_in_variables = false;
  double e_on = 0.0, e_off = 0.0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SyntheticCorruption c;
    c.seed = seed;
    c.position_noise = 0.01;
    const SyntheticRecording rec = syntheticRecording(protocolMotion(seed, 16.0), c);
    const ChainSeries noisy = extractChainSeries(rec.samples, robot, on);
    const ChainSeries clean = extractChainSeries(rec.clean, robot, on);
    EXPECT_NEAR(noisy.human_noise[0], 0.01 * std::sqrt(1.5 * 3.14159 / 2.0 / 10.0), 0.0015);  // median of 10
    EXPECT_LT(clean.human_noise[0], 1e-3);
    const std::array<double, kNumChains> prior = {0.7, 0.6, 0.6, 0.6, 0.6, 0.55};
    const double truth = fitRatios(clean, prior, on)[Chain::kHead].value;
    e_on += fitRatios(noisy, prior, on)[Chain::kHead].value - truth;
    e_off += fitRatios(noisy, prior, off)[Chain::kHead].value - truth;
  }
  e_on /= 3.0;
  e_off /= 3.0;
  EXPECT_LT(e_off, -0.006);
  EXPECT_LT(std::abs(e_on), 0.5 * std::abs(e_off));
}

TEST(StageR, BootstrapIsDeterministicAndIndependentOfTheThreadCount) {
  const auto robot = icub().calibration_robot();
  CalibrationSettings s = quickSettings();
  s.bootstrap_resamples = 40;
  const SyntheticRecording rec = syntheticRecording(protocolMotion(9, 16.0), protocolCorruption(9));
  const ChainSeries series = extractChainSeries(rec.samples, robot, s);
  const std::array<double, kNumChains> prior = {0.7, 0.6, 0.6, 0.6, 0.6, 0.55};
  s.threads = 1;
  const CalibrationResult a = fitRatios(series, prior, s);
  s.threads = 2;
  const CalibrationResult b = fitRatios(series, prior, s);
  s.seed = 2;
  const CalibrationResult c = fitRatios(series, prior, s);
  for (const Chain ch : kChains) {
    EXPECT_GT(a[ch].sigma_bootstrap, 0.0) << name(ch);
    EXPECT_EQ(a[ch].sigma_bootstrap, b[ch].sigma_bootstrap) << name(ch);
    EXPECT_NE(a[ch].sigma_bootstrap, c[ch].sigma_bootstrap) << name(ch);
  }
  EXPECT_EQ(a.bootstrap_failures, 0);
  for (int i = 0; i < kNumChains; ++i) EXPECT_NEAR(a.bootstrap_correlation(i, i), 1.0, 1e-12);
}

TEST(StageR, LatchWithinTheNPoseChangesTheRatiosByLessThanSigma) {
  const auto robot = icub().calibration_robot();
  CalibrationSettings s = quickSettings();
  const SyntheticRecording rec = syntheticRecording(protocolMotion(10, 16.0), protocolCorruption(10));
  const CalibrationResult a = calibrate(rec.samples, robot, s);
  s.first_sample = 60;  // 0.6 s later, still in the 2 s N-pose
  const CalibrationResult b = calibrate(rec.samples, robot, s);
  for (const Chain c : kChains) EXPECT_LT(std::abs(a[c].value - b[c].value), a[c].sigma) << name(c);
}

TEST(StageR, JointOffsetsStillIdentifyAWellExcitedRecording) {
  const auto robot = icub().calibration_robot();
  CalibrationSettings s = quickSettings();
  s.joint_offsets = true;
  const SyntheticRecording rec = syntheticRecording(protocolMotion(11, 24.0), protocolCorruption(11));
  const CalibrationResult r = calibrate(rec.samples, robot, s);
  EXPECT_TRUE(r.converged);
  EXPECT_GE(r.joint_offset_names.size(), 30u);  // the mapped joints that move a chain's end
  const CalibrationResult plain = calibrate(rec.samples, robot, quickSettings());
  for (const Chain c : {Chain::kLeftArm, Chain::kRightArm, Chain::kPelvisHeight}) {
    EXPECT_TRUE(r[c].identified) << name(c) << ": " << r[c].reason;
    EXPECT_NEAR(r[c].value, plain[c].value, 0.05) << name(c);
  }
}

// ---- Negative controls: refused or flagged, not answered ----

SyntheticMotion still(std::uint64_t seed) {
  SyntheticMotion m = protocolMotion(seed, 16.0);
  m.use_sources = false;
  m.excitation = 0.0;
  m.tpose = 0.0;
  return m;
}

TEST(NegativeControls, StaticPoseOnlyIsRefused) {
  const SyntheticRecording rec = syntheticRecording(still(12), protocolCorruption(12));
  const CalibrationResult r = calibrate(rec.samples, icub().calibration_robot(), quickSettings());
  for (const Chain c : kChains) {
    EXPECT_FALSE(r[c].identified) << name(c);
    EXPECT_NE(r[c].reason.find("motion under 0.050 m"), std::string::npos) << name(c) << ": " << r[c].reason;
  }
}

TEST(NegativeControls, NAndTPosesOnlyWithJointOffsets) {
  // The plan's control (a): two pose clusters per arm with the joint offsets free (prior 3 degrees). The plan
  // expected null directions; measured, the offsets rotate the N-to-T displacement without changing its length
  // much, and the transitions, the sway and the noise make the data-only problem full rank: the arm ratios stay
  // determined, so this is not a control that must be refused (docs/calibration.md).
  SyntheticMotion m = still(13);
  m.tpose = 6.0;
  CalibrationSettings s = quickSettings();
  s.joint_offsets = true;
  const SyntheticRecording rec = syntheticRecording(m, protocolCorruption(13));
  const CalibrationResult r = calibrate(rec.samples, icub().calibration_robot(), s);
  std::printf("N/T poses with joint offsets: data-only null space '%s'\n", r.data_null_space.c_str());
  for (const Chain c : {Chain::kLeftArm, Chain::kRightArm}) {
    EXPECT_FALSE(r[c].rank_deficient) << name(c);
    std::printf("  %s %.4f +- %.4f (%s)\n", std::string(name(c)).c_str(), r[c].value, r[c].sigma, r[c].reason.c_str());
  }
  // The chains that only the N-to-T transition moves (legs, pelvis) are refused.
  for (const Chain c : {Chain::kLeftLeg, Chain::kRightLeg, Chain::kPelvisHeight}) EXPECT_FALSE(r[c].identified) << name(c);
}

TEST(NegativeControls, AnArmNeverMovedIsRefused) {
  SyntheticMotion m = protocolMotion(14, 16.0);
  m.use_sources = false;
  m.tpose = 0.0;
  m.frozen[static_cast<size_t>(index(Chain::kLeftArm))] = true;
  m.frozen[static_cast<size_t>(index(Chain::kHead))] = true;  // the trunk still too: the hand stays at the waist
  const SyntheticRecording rec = syntheticRecording(m, protocolCorruption(14));
  const CalibrationResult r = calibrate(rec.samples, icub().calibration_robot(), quickSettings());
  EXPECT_FALSE(r[Chain::kLeftArm].identified);
  EXPECT_NE(r[Chain::kLeftArm].reason.find("motion under"), std::string::npos) << r[Chain::kLeftArm].reason;
  for (const Chain c : {Chain::kRightArm, Chain::kLeftLeg, Chain::kRightLeg}) {
    EXPECT_TRUE(r[c].identified) << name(c) << ": " << r[c].reason;
  }
}

TEST(NegativeControls, MotionsUnderFiveCentimetresAreRefused) {
  SyntheticMotion m = protocolMotion(15, 16.0);
  m.amplitude = 0.04;
  const SyntheticRecording rec = syntheticRecording(m, protocolCorruption(15));
  const CalibrationResult r = calibrate(rec.samples, icub().calibration_robot(), quickSettings());
  for (const Chain c : kChains) {
    EXPECT_FALSE(r[c].identified) << name(c);
    EXPECT_LT(r[c].motion, 0.05) << name(c);
  }
  // Control: the same motion at full amplitude is identified.
  const SyntheticRecording full = syntheticRecording(protocolMotion(15, 16.0), protocolCorruption(15));
  const CalibrationResult rf = calibrate(full.samples, icub().calibration_robot(), quickSettings());
  for (const Chain c : kChains) EXPECT_TRUE(rf[c].identified) << name(c) << ": " << rf[c].reason;
}

TEST(NegativeControls, SigmaAboveTheLimitIsRefusedWithTheReason) {
  // The same well-excited recording as the control above, judged against a sigma limit between its chains'
  // sigmas: a chain whose sigma exceeds the limit is refused with the sigma in its reason, the others stay
  // identified (the shipped limit is 0.02; here it is moved so that the one recording falls on both sides).
  const SyntheticRecording rec = syntheticRecording(protocolMotion(15, 16.0), protocolCorruption(15));
  CalibrationSettings s = quickSettings();
  const CalibrationResult base = calibrate(rec.samples, icub().calibration_robot(), s);
  std::vector<double> sigmas;
  for (const Chain c : kChains) {
    ASSERT_TRUE(base[c].identified) << name(c) << ": " << base[c].reason;
    sigmas.push_back(base[c].sigma);
  }
  std::sort(sigmas.begin(), sigmas.end());
  s.max_sigma = 0.5 * (sigmas[2] + sigmas[3]);
  ASSERT_LT(sigmas[2], s.max_sigma);
  ASSERT_GT(sigmas[3], s.max_sigma);
  const CalibrationResult r = calibrate(rec.samples, icub().calibration_robot(), s);
  int refused = 0;
  for (const Chain c : kChains) {
    EXPECT_NEAR(r[c].sigma, base[c].sigma, 1e-12) << name(c);  // the limit changes the decision only
    EXPECT_NEAR(r[c].value, base[c].value, 1e-12) << name(c);
    if (base[c].sigma > s.max_sigma) {
      ++refused;
      EXPECT_FALSE(r[c].identified) << name(c);
      char want[32];
      std::snprintf(want, sizeof want, "sigma %.4f > ", base[c].sigma);
      EXPECT_NE(r[c].reason.find(want), std::string::npos) << name(c) << ": " << r[c].reason;
      EXPECT_NE(r[c].reason.find("(refused)"), std::string::npos) << name(c) << ": " << r[c].reason;
    } else {
      EXPECT_TRUE(r[c].identified) << name(c) << ": " << r[c].reason;
    }
  }
  EXPECT_EQ(refused, 3);
}

TEST(NegativeControls, DataOnlyRankDeficiencyIsNamed) {
  // A chain that never moves at all (noise-free): its ratio's column of the data-only Jacobian is zero.
  SyntheticMotion m = protocolMotion(16, 12.0);
  m.use_sources = false;
  m.tpose = 0.0;
  m.frozen[static_cast<size_t>(index(Chain::kLeftArm))] = true;
  m.frozen[static_cast<size_t>(index(Chain::kHead))] = true;
  m.amplitude = 1.0;
  SyntheticRecording rec = syntheticRecording(m, SyntheticCorruption{});
  // Hold the left hand exactly at its reference relative to the waist (no sway either).
  const auto& ref = rec.clean.front();
  const Eigen::Vector3d offset = ref.segment_position[static_cast<size_t>(mocap::Segment::kLeftHand)] -
                                 0.5 * (ref.segment_position[0] + ref.segment_position[1]);
  for (auto& s : rec.samples) {
    s.segment_position[static_cast<size_t>(mocap::Segment::kLeftHand)] = 0.5 * (s.segment_position[0] + s.segment_position[1]) + offset;
  }
  CalibrationSettings st = quickSettings();
  st.rigidity_factor = 0.0;
  const CalibrationResult r = calibrate(rec.samples, icub().calibration_robot(), st);
  EXPECT_TRUE(r[Chain::kLeftArm].rank_deficient) << r[Chain::kLeftArm].reason;
  EXPECT_NE(r.data_null_space.find("s_left_arm"), std::string::npos) << r.data_null_space;
  EXPECT_FALSE(r[Chain::kLeftArm].identified);
  EXPECT_TRUE(r.covariance_ok);  // with the priors the posterior is full rank
}

// ---- Bad input ----

TEST(BadInput, MissingStreamsNaNAndUnknownFramesAreClearErrors) {
  const auto robot = icub().calibration_robot();
  const CalibrationSettings s = quickSettings();
  std::vector<mocap::HumanSample> v = recording("N-squat");
  for (auto& x : v) x.has_segment_poses = false;
  try {
    (void)calibrate(v, robot, s);
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("segment positions"), std::string::npos) << e.what();
  }
  v = recording("N-squat");
  for (auto& x : v) x.has_joint_angles = false;
  EXPECT_THROW((void)extractChainSeries(v, robot, s), std::invalid_argument);
  try {
    (void)extractChainSeries(v, robot, s);
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint angles"), std::string::npos) << e.what();
  }
  v = recording("N-squat");
  for (auto& x : v) x.segment_position[3].x() = std::numeric_limits<double>::quiet_NaN();
  try {
    (void)calibrate(v, robot, s);
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("finite segment positions"), std::string::npos) << e.what();
  }
  v = recording("N-squat");
  v.front().joint_angles[0].x() = std::numeric_limits<double>::quiet_NaN();
  try {
    (void)extractChainSeries(v, robot, s);
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("latch sample 0"), std::string::npos) << e.what();
  }
  CalibrationSettings missing = s;
  missing.robot_chain_frames[static_cast<size_t>(index(Chain::kLeftLeg))] = {"l_hip_2", "l_knee_frame"};
  EXPECT_THROW((void)calibrate(recording("N-squat"), robot, missing), UnknownNameError);
  missing.robot_chain_frames[static_cast<size_t>(index(Chain::kLeftLeg))] = {"l_hip_2"};
  EXPECT_THROW((void)calibrate(recording("N-squat"), robot, missing), std::invalid_argument);
  CalibrationSettings bad = s;
  bad.max_sigma = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW((void)calibrate(recording("N-squat"), robot, bad), std::invalid_argument);
}

}  // namespace
}  // namespace locoman::calibration

namespace locoman::calibration {
namespace {

TEST(StageR, LossesOnCleanData) {
  // Without corruption the losses fit the same disagreement and differ by the weights of its large residuals.
  // Where it is small and even (head, arms) the three agree within 0.03; for the legs and the pelvis height its
  // tail is heavy and the ratio depends on the loss by up to 0.13 (Cauchy > Huber > least squares: measured,
  // printed, docs/calibration.md). Asserted: the agreement where it holds, the order where it does not.
  const auto robot = testing::icub().calibration_robot();
  CalibrationSettings s = quickSettings();
  const SyntheticRecording rec = syntheticRecording(testing::protocolMotion(17, 16.0), SyntheticCorruption{});
  const ChainSeries series = extractChainSeries(rec.samples, robot, s);
  const std::array<double, kNumChains> prior = {0.7, 0.6, 0.6, 0.6, 0.6, 0.55};
  const CalibrationResult cauchy = fitRatios(series, prior, s);
  s.loss = Loss::kHuber;
  s.loss_scale = 1.345;
  const CalibrationResult huber = fitRatios(series, prior, s);
  s.loss = Loss::kLeastSquares;
  const CalibrationResult l2 = fitRatios(series, prior, s);
  EXPECT_EQ(huber.loss, Loss::kHuber);
  for (const Chain c : {Chain::kHead, Chain::kLeftArm, Chain::kRightArm}) {
    EXPECT_NEAR(huber[c].value, cauchy[c].value, 0.03) << name(c);
    EXPECT_NEAR(l2[c].value, cauchy[c].value, 0.03) << name(c);
  }
  for (const Chain c : {Chain::kLeftLeg, Chain::kRightLeg, Chain::kPelvisHeight}) {
    EXPECT_GE(cauchy[c].value, huber[c].value - 0.005) << name(c);
    EXPECT_GE(huber[c].value, l2[c].value - 0.005) << name(c);
  }
  for (const Chain c : kChains) {
    std::printf("%-14s cauchy %.4f huber %.4f least squares %.4f\n", std::string(name(c)).c_str(), cauchy[c].value,
                huber[c].value, l2[c].value);
  }
}

}  // namespace
}  // namespace locoman::calibration
