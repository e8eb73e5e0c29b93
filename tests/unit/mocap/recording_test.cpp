// The Xsens YARP-log recording reader, against independent parses of specific lines of the shipped
// recordings, the MVN joint and segment order checked on known motions, and bad input.
#include "locoman/mocap/recording.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <numbers>
#include <random>

#include "locoman/core/error.hpp"
#include "mocap_test_util.hpp"

namespace locoman::mocap {
namespace {

namespace fs = std::filesystem;
using testing::numbersOfFile;
using testing::numbersOfLine;
using testing::recordingsDir;

constexpr double kDeg = std::numbers::pi / 180.0;

std::size_t seg(Segment s) { return static_cast<std::size_t>(s); }
std::size_t jnt(Joint j) { return static_cast<std::size_t>(j); }

TEST(Recording, JointAnglesEqualTheFileLinesInRadians) {
  const fs::path dir = recordingsDir() / "T-N";
  const Recording rec = readRecording(dir);
  const fs::path file = dir / "jointAngles/data.log";
  ASSERT_EQ(rec.samples.size(), 373u);  // wc -l of the file
  const std::vector<double> first = numbersOfLine(file, 1);
  for (int line : {1, 2, 100, 373}) {
    const std::vector<double> v = numbersOfLine(file, line);
    ASSERT_EQ(v.size(), 68u);
    const HumanSample& s = rec.samples[static_cast<std::size_t>(line - 1)];
    EXPECT_NEAR(s.t, v[1] - first[1], 1e-9);
    EXPECT_TRUE(s.has_joint_angles);
    for (int j = 0; j < kNumJoints; ++j) {
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(s.joint_angles[static_cast<std::size_t>(j)][c],
                    v[static_cast<std::size_t>(2 + 3 * j + c)] * kDeg, 1e-12);
      }
    }
  }
  // The time base is the joint-angle stream: t from 0, rate = (n - 1) / duration.
  EXPECT_EQ(rec.samples.front().t, 0.0);
  EXPECT_NEAR(rec.joint_angles.rate_hz, 372.0 / (numbersOfLine(file, 373)[1] - first[1]), 1e-9);
  EXPECT_NEAR(rec.joint_angles.rate_hz, 89.6, 0.5);
  EXPECT_EQ(rec.joint_angles.samples, 373);
}

TEST(Recording, PoseAndComAreInterpolatedFromTheirOwnLines) {
  // T-N's three streams were dumped in one session: aligned by timestamp.
  const fs::path dir = recordingsDir() / "T-N";
  const Recording rec = readRecording(dir);
  ASSERT_EQ(rec.pose.alignment, StreamAlignment::kTimestamp);
  ASSERT_EQ(rec.com.alignment, StreamAlignment::kTimestamp);
  const auto joints = numbersOfFile(dir / "jointAngles/data.log");
  const auto pose = numbersOfFile(dir / "pos/data.log");
  const auto com = numbersOfFile(dir / "COM/data.log");
  const double scale = 180.0 / std::numbers::pi;
  for (std::size_t k : {std::size_t{5}, std::size_t{150}, std::size_t{300}}) {
    const double t = joints[k][1];
    // Independent bracketing search.
    std::size_t i = 0;
    while (pose[i + 1][1] < t) ++i;
    const double w = (t - pose[i][1]) / (pose[i + 1][1] - pose[i][1]);
    ASSERT_GE(w, 0.0);
    ASSERT_LE(w, 1.0);
    const HumanSample& s = rec.samples[k];
    ASSERT_TRUE(s.has_segment_poses);
    for (int sg = 0; sg < kNumSegments; ++sg) {
      const auto o = static_cast<std::size_t>(2 + 7 * sg);
      for (int c = 0; c < 3; ++c) {
        const double expected = (1 - w) * pose[i][o + static_cast<std::size_t>(c)] +
                                w * pose[i + 1][o + static_cast<std::size_t>(c)];
        EXPECT_NEAR(s.segment_position[static_cast<std::size_t>(sg)][c], expected, 1e-9);
      }
      // Orientation: between the two neighbours' (unit) quaternions, at the fraction w of the
      // angle.
      const Eigen::Quaterniond qa(pose[i][o + 3] / scale, pose[i][o + 4] / scale,
                                  pose[i][o + 5] / scale, pose[i][o + 6] / scale);
      const Eigen::Quaterniond qb(pose[i + 1][o + 3] / scale, pose[i + 1][o + 4] / scale,
                                  pose[i + 1][o + 5] / scale, pose[i + 1][o + 6] / scale);
      const Eigen::Quaterniond& q = s.segment_orientation[static_cast<std::size_t>(sg)];
      EXPECT_NEAR(q.norm(), 1.0, 1e-12);
      const double total = qa.normalized().angularDistance(qb.normalized());
      EXPECT_NEAR(qa.normalized().angularDistance(q), w * total, 1e-6);
      EXPECT_NEAR(q.angularDistance(qb.normalized()), (1 - w) * total, 1e-6);
    }
    std::size_t m = 0;
    while (com[m + 1][1] < t) ++m;
    const double wc = (t - com[m][1]) / (com[m + 1][1] - com[m][1]);
    ASSERT_TRUE(s.has_com);
    for (int c = 0; c < 3; ++c) {
      const auto uc = static_cast<std::size_t>(2 + c);
      EXPECT_NEAR(s.com[c], (1 - wc) * com[m][uc] + wc * com[m + 1][uc], 1e-9);
    }
  }
}

TEST(Recording, EveryShippedRecordingReadsWithUnitQuaternions) {
  const char* names[] = {"N-oneFoot",  "N-shift", "N-squat", "Ntorso",
                         "Nupperbody", "T-N",     "Tbottle"};
  for (const char* name : names) {
    SCOPED_TRACE(name);
    const Recording rec = readRecording(recordingsDir() / name);
    EXPECT_TRUE(rec.pose.present);
    EXPECT_TRUE(rec.com.present);
    EXPECT_GT(rec.duration(), 3.5);
    EXPECT_GT(rec.joint_angles.rate_hz, 80.0);
    EXPECT_LT(rec.joint_angles.rate_hz, 160.0);  // 89.6 (T-N) to 148 Hz (Ntorso)
    double worst = 0.0;
    for (const HumanSample& s : rec.samples) {
      for (const auto& q : s.segment_orientation) worst = std::max(worst, std::abs(q.norm() - 1.0));
      // The COM of a standing person is between 0.6 m and 1.2 m high, the feet below it.
      EXPECT_GT(s.com.z(), 0.6);
      EXPECT_LT(s.com.z(), 1.2);
      EXPECT_LT(s.segment_position[seg(Segment::kLeftFoot)].z(), s.com.z());
    }
    EXPECT_LT(worst, 1e-12);
  }
}

// In four recordings the streams were dumped in separate sessions: the reader aligns them by their
// starts. The check that this is right: the squat's lowest COM, lowest pelvis and deepest knee
// flexion coincide.
TEST(Recording, SeparatelyDumpedStreamsAlignByTheirStarts) {
  for (const char* name : {"N-squat", "Ntorso", "Nupperbody"}) {
    const Recording rec = readRecording(recordingsDir() / name);
    EXPECT_EQ(rec.pose.alignment, StreamAlignment::kStreamStart) << name;
    EXPECT_EQ(rec.com.alignment, StreamAlignment::kStreamStart) << name;
  }
  for (const char* name : {"N-oneFoot", "T-N", "Tbottle"}) {
    const Recording rec = readRecording(recordingsDir() / name);
    EXPECT_EQ(rec.pose.alignment, StreamAlignment::kTimestamp) << name;
  }
  const Recording rec = readRecording(recordingsDir() / "N-squat");
  auto argExtreme = [&](auto value, bool max) {
    std::size_t best = 0;
    for (std::size_t k = 0; k < rec.samples.size(); ++k) {
      if (max ? value(rec.samples[k]) > value(rec.samples[best])
              : value(rec.samples[k]) < value(rec.samples[best]))
        best = k;
    }
    return rec.samples[best].t;
  };
  const double t_knee = argExtreme(
      [](const HumanSample& s) { return s.joint_angles[jnt(Joint::kRightKnee)].z(); }, true);
  const double t_com = argExtreme([](const HumanSample& s) { return s.com.z(); }, false);
  const double t_pelvis = argExtreme(
      [](const HumanSample& s) { return s.segment_position[seg(Segment::kPelvis)].z(); }, false);
  EXPECT_NEAR(t_com, t_knee, 0.3);
  EXPECT_NEAR(t_pelvis, t_knee, 0.3);
  // Depth of the squat: the pelvis goes down by more than 0.3 m.
  const double z0 = rec.samples.front().segment_position[seg(Segment::kPelvis)].z();
  double zmin = z0;
  for (const auto& s : rec.samples)
    zmin = std::min(zmin, s.segment_position[seg(Segment::kPelvis)].z());
  EXPECT_GT(z0 - zmin, 0.3);
}

// What the data say about the MVN joint order (jointAngles/ stream), values in degrees:
// - N-squat: jRightKnee z and jLeftKnee z reach 114 and 111 (knee flexion); jRightHip z and
// jLeftHip z reach 68 and
//   70 (hip flexion); no other joint's z exceeds 50. So the knees are joints 15 and 19, the hips 14
//   and 18, and z is flexion.
// - T-N: jRightShoulder x and jLeftShoulder x are 79 and 78 in the T-pose at the start and 13 in
// the N-pose at the
//   end (abduction). So the shoulders are joints 7 and 11, and x is abduction.
// - jRightElbow y and jLeftElbow y stay near 90 in both poses (MVN's forearm pronation angle),
// jL4L3 and jL1T12
//   carry identical values (MVN spreads the lumbar motion evenly).
TEST(Recording, MvnJointOrderMatchesTheMotions) {
  const Recording squat = readRecording(recordingsDir() / "N-squat");
  std::array<double, kNumJoints> max_z{};
  max_z.fill(-1e9);
  for (const auto& s : squat.samples) {
    for (int j = 0; j < kNumJoints; ++j)
      max_z[static_cast<std::size_t>(j)] =
          std::max(max_z[static_cast<std::size_t>(j)],
                   s.joint_angles[static_cast<std::size_t>(j)].z() / kDeg);
  }
  EXPECT_GT(max_z[jnt(Joint::kRightKnee)], 100.0);
  EXPECT_GT(max_z[jnt(Joint::kLeftKnee)], 100.0);
  EXPECT_GT(max_z[jnt(Joint::kRightHip)], 60.0);
  EXPECT_GT(max_z[jnt(Joint::kLeftHip)], 60.0);
  for (int j = 0; j < kNumJoints; ++j) {
    const auto J = static_cast<Joint>(j);
    if (J == Joint::kRightKnee || J == Joint::kLeftKnee || J == Joint::kRightHip ||
        J == Joint::kLeftHip)
      continue;
    EXPECT_LT(max_z[static_cast<std::size_t>(j)], 50.0) << kJointNames[static_cast<std::size_t>(j)];
  }
  const Recording tn = readRecording(recordingsDir() / "T-N");
  const HumanSample& t_pose = tn.samples.front();
  const HumanSample& n_pose = tn.samples.back();
  EXPECT_NEAR(t_pose.joint_angles[jnt(Joint::kRightShoulder)].x() / kDeg, 90.0, 15.0);
  EXPECT_NEAR(t_pose.joint_angles[jnt(Joint::kLeftShoulder)].x() / kDeg, 90.0, 15.0);
  EXPECT_LT(n_pose.joint_angles[jnt(Joint::kRightShoulder)].x() / kDeg, 20.0);
  EXPECT_LT(n_pose.joint_angles[jnt(Joint::kLeftShoulder)].x() / kDeg, 20.0);
  EXPECT_EQ(t_pose.joint_angles[jnt(Joint::kL4L3)], t_pose.joint_angles[jnt(Joint::kL1T12)]);
}

// The MVN segment order (pos/ stream), checked on the T-N poses: in the T-pose the hands are far
// apart at shoulder height, in the N-pose they hang below the pelvis-to-shoulder midpoint; each
// hand is nearer its own upper arm.
TEST(Recording, MvnSegmentOrderMatchesThePoses) {
  const Recording tn = readRecording(recordingsDir() / "T-N");
  auto p = [](const HumanSample& s, Segment sg) { return s.segment_position[seg(sg)]; };
  const HumanSample& t_pose = tn.samples.front();
  const HumanSample& n_pose = tn.samples.back();
  EXPECT_GT((p(t_pose, Segment::kLeftHand) - p(t_pose, Segment::kRightHand)).norm(), 1.4);
  EXPECT_NEAR(p(t_pose, Segment::kRightHand).z(), p(t_pose, Segment::kRightUpperArm).z(), 0.15);
  EXPECT_LT((p(n_pose, Segment::kLeftHand) - p(n_pose, Segment::kRightHand)).norm(), 0.7);
  EXPECT_LT(p(n_pose, Segment::kRightHand).z(), p(n_pose, Segment::kT8).z() - 0.3);
  for (const HumanSample* s : {&t_pose, &n_pose}) {
    EXPECT_LT((p(*s, Segment::kLeftHand) - p(*s, Segment::kLeftUpperArm)).norm(),
              (p(*s, Segment::kLeftHand) - p(*s, Segment::kRightUpperArm)).norm());
    // Chain order up the body and down the legs.
    EXPECT_LT(p(*s, Segment::kPelvis).z(), p(*s, Segment::kT8).z());
    EXPECT_LT(p(*s, Segment::kT8).z(), p(*s, Segment::kHead).z());
    EXPECT_LT(p(*s, Segment::kRightLowerLeg).z(), p(*s, Segment::kRightUpperLeg).z());
    EXPECT_LT(p(*s, Segment::kRightFoot).z(), p(*s, Segment::kRightLowerLeg).z());
    EXPECT_LT(p(*s, Segment::kLeftFoot).z(), p(*s, Segment::kLeftLowerLeg).z());
    // Lower leg (knee to ankle) of the operator: about 0.4-0.5 m.
    EXPECT_NEAR((p(*s, Segment::kRightFoot) - p(*s, Segment::kRightLowerLeg)).norm(), 0.45, 0.08);
  }
}

// ---- synthetic recordings: takes and bad input ----

std::string jointLine(double t, double v = 1.0) {
  std::string s = "-1 " + std::to_string(t);
  for (int i = 0; i < kJointAnglesValues; ++i) s += " " + std::to_string(v);
  return s + "\n";
}
std::string poseLine(double t, double quat_scale = 180.0 / std::numbers::pi) {
  std::string s = "-1 " + std::to_string(t);
  for (int i = 0; i < kNumSegments; ++i)
    s += " 0.1 0.2 " + std::to_string(0.05 * i) + " " + std::to_string(quat_scale) + " 0 0 0";
  return s + "\n";
}

struct SyntheticRecording {
  testing::ScratchDir dir{"locoman_mocap_rec"};
  void write(const std::string& joints, const std::string& pose = "", const std::string& com = "",
             const std::string& suffix = "") const {
    testing::writeText(dir.path / ("jointAngles" + suffix) / "data.log", joints);
    if (!pose.empty()) testing::writeText(dir.path / ("pos" + suffix) / "data.log", pose);
    if (!com.empty()) testing::writeText(dir.path / ("COM" + suffix) / "data.log", com);
  }
};

TEST(Recording, SecondTakeAndOptionalStreams) {
  SyntheticRecording r;
  r.write(jointLine(100.0) + jointLine(100.01) + jointLine(100.02),
          poseLine(100.0) + poseLine(100.03), "-1 100.0 0 0 1\n-1 100.02 0 0 2\n");
  r.write(jointLine(200.0, 2.0) + jointLine(200.5, 3.0), "", "", "_00001");
  EXPECT_EQ(countTakes(r.dir.path), 2);
  const Recording t0 = readRecording(r.dir.path, 0);
  ASSERT_EQ(t0.samples.size(), 3u);
  EXPECT_NEAR(t0.samples[1].com.z(), 1.5, 1e-9);
  EXPECT_NEAR(t0.samples[2].com.z(), 2.0, 1e-9);
  EXPECT_NEAR(t0.samples[1].segment_position[22].z(), 0.05 * 22, 1e-9);
  const Recording t1 = readRecording(r.dir.path, 1);
  ASSERT_EQ(t1.samples.size(), 2u);
  EXPECT_NEAR(t1.samples[1].t, 0.5, 1e-9);
  EXPECT_NEAR(t1.samples[1].joint_angles[21].z(), 3.0 * kDeg, 1e-12);
  EXPECT_FALSE(t1.pose.present);
  EXPECT_FALSE(t1.samples[0].has_segment_poses);
  EXPECT_FALSE(t1.samples[0].has_com);
  EXPECT_THROW((void)readRecording(r.dir.path, 2), ParseError);
}

/// Expects a ParseError whose file ends with `file_end`, at `line`, whose message contains `text`.
void expectParseError(const fs::path& folder, const std::string& file_end, int line,
                      const std::string& text) {
  try {
    (void)readRecording(folder);
    ADD_FAILURE() << "no error; expected: " << text;
  } catch (const ParseError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(e.file().find(file_end), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
  }
}

TEST(Recording, BadInputGivesFileLineExpectedFound) {
  SyntheticRecording r;
  const std::string good = jointLine(1.0) + jointLine(1.01);
  // Wrong value count on line 2.
  r.write(jointLine(1.0) + "-1 1.01 1 2 3\n");
  expectParseError(r.dir.path, "jointAngles/data.log", 2, "expected 68");
  // Truncated last line (cut in the middle, no newline).
  const std::string line3 = jointLine(1.02);
  r.write(good + line3.substr(0, line3.size() / 2));
  expectParseError(r.dir.path, "jointAngles/data.log", 3, "truncated");
  // NaN and garbage values.
  std::string nan_line = jointLine(1.02);
  nan_line.replace(nan_line.rfind(' '), std::string::npos, " nan\n");
  r.write(good + nan_line);
  expectParseError(r.dir.path, "jointAngles/data.log", 3, "finite");
  std::string word_line = jointLine(1.02);
  word_line.replace(word_line.find(' ', 3), 1, " abc ");
  r.write(good + word_line.substr(0, word_line.size()));
  expectParseError(r.dir.path, "jointAngles/data.log", 3, "found 69");
  std::string bad_number = jointLine(1.02);
  bad_number.replace(bad_number.rfind(' '), std::string::npos, " 1.0x\n");
  r.write(good + bad_number);
  expectParseError(r.dir.path, "jointAngles/data.log", 3, "expected a number, found '1.0x'");
  // Timestamps that do not increase.
  r.write(good + jointLine(1.01));
  expectParseError(r.dir.path, "jointAngles/data.log", 3, "timestamp does not increase");
  // An empty line in the middle; a single sample.
  r.write(jointLine(1.0) + "\n" + jointLine(1.01));
  expectParseError(r.dir.path, "jointAngles/data.log", 2, "empty line");
  r.write(jointLine(1.0));
  expectParseError(r.dir.path, "jointAngles/data.log", 1, "at least 2 samples");
  // Quaternions not scaled by 180/pi.
  r.write(good, poseLine(1.0, 1.0) + poseLine(1.01, 1.0));
  expectParseError(r.dir.path, "pos/data.log", 1, "quaternion norm expected 57.2958");
  // A COM line with 2 values.
  r.write(good, poseLine(1.0) + poseLine(1.01), "-1 1.0 0 0 1\n-1 1.01 0 1\n");
  expectParseError(r.dir.path, "COM/data.log", 2, "expected 5");
  // No joint-angle stream; not a folder.
  testing::ScratchDir empty("locoman_mocap_empty");
  expectParseError(empty.path, "jointAngles/data.log", 0, "missing joint-angle stream");
  expectParseError(empty.path / "nope", "nope", 0, "not a recording folder");
}

}  // namespace
}  // namespace locoman::mocap

namespace locoman::mocap {
namespace {

TEST(Recording, DamagedLogsReadOrThrowParseError) {
  const fs::path src = recordingsDir() / "T-N";
  std::ifstream in(src / "jointAngles/data.log", std::ios::binary);
  const std::string joints((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  SyntheticRecording r;
  std::mt19937 rng(5);
  int errors = 0;
  for (int c = 0; c < 40; ++c) {
    std::string t = joints.substr(0, joints.find('\n', 20000) + 1);  // about 40 whole lines
    for (int k = 0; k < 2; ++k) {
      t[std::uniform_int_distribution<std::size_t>(0, t.size() - 1)(rng)] =
          "0 .-\nxn+e"[std::uniform_int_distribution<int>(0, 9)(rng)];
    }
    r.write(t);
    try {
      const Recording rec = readRecording(r.dir.path);
      for (const auto& s : rec.samples) ASSERT_TRUE(s.joint_angles[0].allFinite());
    } catch (const ParseError& e) {
      ++errors;
      EXPECT_GT(e.line(), 0) << e.what();
    }
  }
  EXPECT_GT(errors, 10);
}

}  // namespace
}  // namespace locoman::mocap
