// The BVH reader and its forward kinematics: hand-computed poses of a synthetic file and of the
// first frame of the Xsens export, bone lengths on every frame, the MVN mapping, Euler ZXY, and bad
// input.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <numbers>
#include <random>

#include "locoman/core/error.hpp"
#include "locoman/mocap/bvh_reader.hpp"
#include "locoman/mocap/mvnx_reader.hpp"
#include "mocap_test_util.hpp"

namespace locoman::mocap {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180.0;

const char* kSynthetic = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
  JOINT Arm
  {
    OFFSET 10 0 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 90 0 0 90 0 0
0 0 0 0 0 0 0 0 0
)";

fs::path writeBvh(const testing::ScratchDir& dir, const std::string& name,
                  const std::string& text) {
  const fs::path p = dir.path / name;
  testing::writeText(p, text);
  return p;
}

TEST(Bvh, SyntheticHierarchyAndHandComputedPose) {
  testing::ScratchDir dir("locoman_bvh");
  const BvhMotion m = readBvh(writeBvh(dir, "a.bvh", kSynthetic));
  ASSERT_EQ(m.joints.size(), 3u);
  EXPECT_EQ(m.joints[1].name, "Arm");
  EXPECT_EQ(m.joints[2].name, "Arm_End");
  EXPECT_TRUE(m.joints[2].end_site);
  EXPECT_EQ(m.joints[1].parent, 0);
  EXPECT_EQ(m.num_channels, 9);
  EXPECT_EQ(m.joints[1].first_channel, 6);
  EXPECT_EQ(m.numFrames(), 2);
  EXPECT_EQ(m.frame_time, 0.5);
  BvhPose pose;
  bvhForwardKinematics(m, 0, pose);
  // Root at (1, 2, 3), turned 90 deg about z: its x axis points along world y.
  EXPECT_LT((pose.position[0] - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  // Arm: offset (10, 0, 0) turned to (0, 10, 0).
  EXPECT_LT((pose.position[1] - Eigen::Vector3d(1, 12, 3)).norm(), 1e-12);
  // End site: (0, 5, 0) turned by Rx(90) to (0, 0, 5), then by Rz(90): unchanged.
  EXPECT_LT((pose.position[2] - Eigen::Vector3d(1, 12, 8)).norm(), 1e-12);
  EXPECT_LT((pose.euler[1] - Eigen::Vector3d(90 * kDeg, 0, 0)).norm(), 1e-12);
  bvhForwardKinematics(m, 1, pose);
  EXPECT_LT((pose.position[2] - Eigen::Vector3d(10, 5, 0)).norm(), 1e-12);
}

TEST(Bvh, FirstFrameOfTheXsensExportByHand) {
  const fs::path path = testing::mocapDataDir() / "xsens_test_mocap.bvh";
  const BvhMotion m = readBvh(path);
  ASSERT_EQ(m.joints.size(), 28u);  // 23 joints + 5 end sites
  EXPECT_EQ(m.num_channels, 6 + 22 * 3);
  EXPECT_EQ(m.numFrames(), 112);
  EXPECT_NEAR(m.frame_time, 0.016667, 1e-12);
  // Frame 0 (line 140 of the file), read independently.
  const std::vector<double> v = testing::numbersOfLine(path, 140);
  ASSERT_EQ(v.size(), 72u);
  for (int c = 0; c < 72; ++c) EXPECT_EQ(m.frames(0, c), v[static_cast<std::size_t>(c)]);
  // Hips: position (0, 86.390162, 0), Yrotation 0, Xrotation -5.826342, Zrotation 0. Chest:
  // X 11.116423. Chest2: X -5.290081. Every rotation is about x, so the chain is planar and has a
  // closed form.
  ASSERT_EQ(v[3], 0.0);
  ASSERT_EQ(v[5], 0.0);
  ASSERT_EQ(v[6], 0.0);
  ASSERT_EQ(v[8], 0.0);
  auto rotX = [](double deg, double y, double z) {
    const double a = deg * kDeg;
    return Eigen::Vector3d(0.0, y * std::cos(a) - z * std::sin(a),
                           y * std::sin(a) + z * std::cos(a));
  };
  const Eigen::Vector3d hips(0, 86.390162, 0);
  const Eigen::Vector3d chest =
      hips + rotX(-5.826342, 11.495990, -0.022047);  // Chest OFFSET 0 11.495990 -0.022047
  const Eigen::Vector3d chest2 =
      chest + rotX(-5.826342 + 11.116423, 9.325056, 0.040047);  // Chest2 OFFSET
  const Eigen::Vector3d chest3 = chest2 + rotX(-5.826342 + 11.116423 - 5.290081, 8.424026, 0.0);
  BvhPose pose;
  bvhForwardKinematics(m, 0, pose);
  EXPECT_LT((pose.position[static_cast<std::size_t>(m.find("Hips"))] - hips).norm(), 1e-9);
  EXPECT_LT((pose.position[static_cast<std::size_t>(m.find("Chest"))] - chest).norm(), 1e-9);
  EXPECT_LT((pose.position[static_cast<std::size_t>(m.find("Chest2"))] - chest2).norm(), 1e-9);
  EXPECT_LT((pose.position[static_cast<std::size_t>(m.find("Chest3"))] - chest3).norm(), 1e-9);
  EXPECT_NEAR(chest.y(), 97.8245, 1e-3);
}

TEST(Bvh, BoneLengthsHoldOnEveryFrame) {
  for (const char* name : {"xsens_test_mocap.bvh", "cmu_12_01_walk.bvh"}) {
    const BvhMotion m = readBvh(testing::mocapDataDir() / name);
    BvhPose pose;
    double worst = 0.0;
    for (int f = 0; f < m.numFrames(); ++f) {
      bvhForwardKinematics(m, f, pose);
      for (std::size_t j = 1; j < m.joints.size(); ++j) {
        const auto p = static_cast<std::size_t>(m.joints[j].parent);
        const double len = (pose.position[j] - pose.position[p]).norm();
        worst = std::max(worst, std::abs(len - m.joints[j].offset.norm()));
        worst = std::max(
            worst,
            (pose.rotation[j].transpose() * pose.rotation[j] - Eigen::Matrix3d::Identity()).norm());
      }
    }
    EXPECT_LT(worst, 1e-9) << name;
  }
}

TEST(Bvh, EulerZxyRoundTrip) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> U(-1.5, 1.5);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d e(U(rng), 2 * U(rng), 2 * U(rng));  // x within (-pi/2, pi/2)
    const Eigen::Matrix3d R = (Eigen::AngleAxisd(e.z(), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(e.x(), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(e.y(), Eigen::Vector3d::UnitY()))
                                  .toRotationMatrix();
    EXPECT_LT((eulerZXY(R) - e).norm(), 1e-9);
  }
}

TEST(Bvh, MappingToMvnAndAgreementWithTheMvnxOfTheSameTake) {
  const BvhMotion m = readBvh(testing::mocapDataDir() / "xsens_test_mocap.bvh");
  const BvhMvnMap map = mapBvhToMvn(m);
  EXPECT_EQ(map.segmentsMapped(), 23);
  EXPECT_EQ(map.jointsMapped(), 22);
  EXPECT_EQ(map.segment[static_cast<std::size_t>(Segment::kRightUpperArm)],
            m.find("RightShoulder"));
  const std::vector<HumanSample> bvh = toHumanSamples(m);
  ASSERT_EQ(bvh.size(), 112u);
  EXPECT_TRUE(bvh[0].has_segment_poses);
  EXPECT_FALSE(bvh[0].has_joint_angles);  // filled, but MVN's definition only for the trunk
  EXPECT_FALSE(bvh[0].has_com);
  EXPECT_NEAR(bvh[5].t, 5 * 0.016667, 1e-12);
  // Z up, metres: the head is above the pelvis by 0.5-0.8 m.
  const double dz = bvh[0].segment_position[6].z() - bvh[0].segment_position[0].z();
  EXPECT_GT(dz, 0.5);
  EXPECT_LT(dz, 0.8);
  // The same take exported as MVNX: BVH frame k is MVNX frame k for k >= 1 (BVH frame 0 is the
  // reference pose). Segment positions relative to the pelvis (the upper-body take's pelvis is at
  // the MVNX origin) and segment orientations agree; so do the trunk joint angles, but not the arm
  // joint angles (see bvh_reader.hpp).
  const MvnxFile x = readMvnx(testing::mocapDataDir() / "xsens_test_mocap.mvnx");
  ASSERT_EQ(x.frames.size(), bvh.size());
  double worst_pos = 0.0, worst_rot = 0.0, worst_trunk = 0.0, worst_neck = 0.0, worst_arm = 0.0;
  for (std::size_t k = 1; k < bvh.size(); ++k) {
    for (std::size_t g = 0; g < 23; ++g) {
      const Eigen::Vector3d rb = bvh[k].segment_position[g] - bvh[k].segment_position[0];
      const Eigen::Vector3d rx = x.frames[k].segment_position[g] - x.frames[k].segment_position[0];
      worst_pos = std::max(worst_pos, (rb - rx).norm());
      worst_rot = std::max(worst_rot, bvh[k].segment_orientation[g].angularDistance(
                                          x.frames[k].segment_orientation[g]));
    }
    for (std::size_t j = 0; j < 6; ++j) {
      const double e = (bvh[k].joint_angles[j] - x.frames[k].joint_angles[j]).cwiseAbs().maxCoeff();
      (j < 4 ? worst_trunk : worst_neck) = std::max(j < 4 ? worst_trunk : worst_neck, e);
    }
    const auto elbow = static_cast<std::size_t>(Joint::kLeftElbow);
    worst_arm = std::max(
        worst_arm,
        (bvh[k].joint_angles[elbow] - x.frames[k].joint_angles[elbow]).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst_pos, 0.003);
  EXPECT_LT(worst_rot, 0.1 * kDeg);
  EXPECT_LT(worst_trunk, 2.5 * kDeg);
  EXPECT_LT(worst_neck, 5.0 * kDeg);
  EXPECT_GT(worst_arm,
            45.0 * kDeg);  // the documented limitation: MVN's elbow zero has the forearm pronated
  // The knee flexion of the legs is zero in this upper-body take (legs not tracked), in both files.
  EXPECT_NEAR(bvh[60].joint_angles[static_cast<std::size_t>(Joint::kRightKnee)].norm(), 0.0, 1e-9);
}

TEST(Bvh, CmuSkeletonsMapWhereNamesAllow) {
  const BvhMotion walk = readBvh(testing::mocapDataDir() / "cmu_12_01_walk.bvh");
  const BvhMvnMap map = mapBvhToMvn(walk);
  EXPECT_EQ(map.segment[0], walk.find("Hips"));
  EXPECT_EQ(map.segment[static_cast<std::size_t>(Segment::kLeftLowerLeg)], walk.find("LeftLeg"));
  EXPECT_LT(map.segmentsMapped(), 23);  // no T12
  BvhConversion conv;
  conv.unit_to_m = 2.54 / 0.45 / 100.0;  // CMU ASF units
  conv.first_frame = 1;                  // frame 0 is the converter's T-pose
  const std::vector<HumanSample> s = toHumanSamples(walk, conv);
  ASSERT_EQ(s.size(), 523u);
  EXPECT_FALSE(s[0].has_segment_poses);
  // Standing hip height of a walking adult: 0.8-1.0 m.
  EXPECT_GT(s[100].segment_position[0].z(), 0.8);
  EXPECT_LT(s[100].segment_position[0].z(), 1.05);
  // Knee flexion (z) during a walk: 0 to about 70 deg, never hyperextended; the walk covers
  // about 3.9 m.
  for (auto jn : {Joint::kLeftKnee, Joint::kRightKnee}) {
    double lo = 1e9, hi = -1e9;
    for (const auto& h : s) {
      lo = std::min(lo, h.joint_angles[static_cast<std::size_t>(jn)].z());
      hi = std::max(hi, h.joint_angles[static_cast<std::size_t>(jn)].z());
    }
    EXPECT_GT(lo, -5 * kDeg);
    EXPECT_GT(hi, 55 * kDeg);
    EXPECT_LT(hi, 85 * kDeg);
  }
  EXPECT_NEAR((s.back().segment_position[0] - s.front().segment_position[0]).head<2>().norm(), 3.9,
              0.2);
  EXPECT_THROW((void)toHumanSamples(walk, {1.0, true, 600}), std::invalid_argument);
}

void expectBvhError(const std::string& text, int line, const std::string& message) {
  testing::ScratchDir dir("locoman_bvh_bad");
  try {
    (void)readBvh(writeBvh(dir, "bad.bvh", text));
    ADD_FAILURE() << "no error; expected: " << message;
  } catch (const ParseError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
  }
}

TEST(Bvh, BadInputGivesFileLineExpectedFound) {
  const std::string good = kSynthetic;
  auto replaced = [&](const std::string& a, const std::string& b) {
    std::string s = good;
    s.replace(s.find(a), a.size(), b);
    return s;
  };
  expectBvhError(replaced("CHANNELS 3 Xrotation", "CHANNELS 4 Xrotation"), 9,
                 "expected 3 or 6, found 4");
  expectBvhError(replaced("Yrotation Zrotation\n", "Yrotation Wrotation\n"), 9,
                 "found 'Wrotation'");
  expectBvhError(replaced("1 2 3 90 0 0 90 0 0", "1 2 3 90 0 0 90 0"), 19,
                 "frame 0: expected 9 values");
  expectBvhError(replaced("0 0 0 0 0 0 0 0 0", "0 0 0 0 0 0 0 0 x"), 20,
                 "frame 1 value 9: expected a number, found 'x'");
  expectBvhError(replaced("0 0 0 0 0 0 0 0 0\n", ""), 19, "expected 2 frames");
  expectBvhError(replaced("Frames: 2", "Frames: 1"), 20, "found more");
  expectBvhError(replaced("Frames: 2", "Frames: two"), 17, "Frames: expected a positive integer");
  expectBvhError(replaced("OFFSET 10 0 0", "OFFSET 10 0 nan"), 8,
                 "expected a finite number, found 'nan'");
  expectBvhError(replaced("    }\n  }\n}", "    }\n  }\n"), 16,
                 "expected 'JOINT', 'End Site' or '}', found 'MOTION'");
  expectBvhError("HIERARCHY\nROOT", 2, "found the end of the file");
  EXPECT_THROW((void)readBvh("/nonexistent.bvh"), ParseError);
}

}  // namespace
}  // namespace locoman::mocap

// Robustness: the files cut at random places or with random bytes changed either read or throw
// ParseError.
namespace locoman::mocap {
namespace {

template <typename Reader>
void fuzzFile(const std::filesystem::path& source, const std::string& ext, Reader read, int cases) {
  std::ifstream in(source, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  testing::ScratchDir dir("locoman_mocap_fuzz");
  std::mt19937 rng(11);
  int errors = 0;
  for (int c = 0; c < cases; ++c) {
    std::string t = text;
    if (c % 2 == 0) {
      t.resize(std::uniform_int_distribution<std::size_t>(0, text.size() - 1)(rng));
    } else {
      for (int k = 0; k < 3; ++k) {
        t[std::uniform_int_distribution<std::size_t>(0, t.size() - 1)(rng)] =
            "0123456789 .-+e\n<>/\"{}x"[std::uniform_int_distribution<int>(0, 22)(rng)];
      }
    }
    const auto p = dir.path / ("f" + ext);
    testing::writeText(p, t);
    try {
      read(p);
    } catch (const ParseError& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find("f" + ext), std::string::npos);
    }
  }
  EXPECT_GT(errors, cases / 4);  // most cuts break the file
}

TEST(Bvh, DamagedFilesReadOrThrowParseError) {
  fuzzFile(
      testing::mocapDataDir() / "xsens_test_mocap.bvh", ".bvh",
      [](const std::filesystem::path& p) { (void)toHumanSamples(readBvh(p)); }, 60);
}

TEST(Mvnx, DamagedFilesReadOrThrowParseError) {
  fuzzFile(
      testing::mocapDataDir() / "xsens_Meri-020.mvnx", ".mvnx",
      [](const std::filesystem::path& p) { (void)readMvnx(p); }, 60);
}

}  // namespace
}  // namespace locoman::mocap
