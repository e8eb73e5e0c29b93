// The MVNX reader (versions 3 and 4) against an independent text search of the files, and bad
// input.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/mocap/mvnx_reader.hpp"
#include "mocap_test_util.hpp"

namespace locoman::mocap {
namespace {

namespace fs = std::filesystem;
constexpr double kDeg = std::numbers::pi / 180.0;

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Independent: the numbers inside the first <tag>...</tag> after the n-th occurrence of `anchor`.
std::vector<double> elementAfter(const std::string& text, const std::string& anchor, int n,
                                 const std::string& tag) {
  std::size_t pos = 0;
  for (int i = 0; i <= n; ++i) {
    pos = text.find(anchor, i == 0 ? 0 : pos + 1);
    if (pos == std::string::npos) return {};
  }
  const std::size_t b = text.find("<" + tag + ">", pos);
  const std::size_t e = text.find("</" + tag + ">", b);
  std::istringstream ss(text.substr(b + tag.size() + 2, e - b - tag.size() - 2));
  std::vector<double> v;
  double x;
  while (ss >> x) v.push_back(x);
  return v;
}

TEST(Mvnx, Version3FileMatchesItsText) {
  const fs::path path = testing::mocapDataDir() / "xsens_Meri-020.mvnx";
  const MvnxFile f = readMvnx(path);
  const std::string text = readText(path);
  EXPECT_EQ(f.version, 3);
  EXPECT_EQ(f.mvn_version, "4.2.4");
  EXPECT_EQ(f.frame_rate, 240.0);
  ASSERT_EQ(f.frames.size(), 4u);
  ASSERT_EQ(f.reference_types.size(), 2u);
  EXPECT_EQ(f.reference_types[0], "npose");
  EXPECT_EQ(f.reference_types[1], "tpose");
  for (int k = 0; k < 4; ++k) {
    const HumanSample& s = f.frames[static_cast<std::size_t>(k)];
    EXPECT_NEAR(s.t, 0.004 * k, 1e-12);  // time="0", "4", "8", "12" ms
    EXPECT_EQ(f.frame_index[static_cast<std::size_t>(k)], k);
    const std::vector<double> ja = elementAfter(text, "type=\"normal\"", k, "jointAngle");
    const std::vector<double> q = elementAfter(text, "type=\"normal\"", k, "orientation");
    const std::vector<double> p = elementAfter(text, "type=\"normal\"", k, "position");
    const std::vector<double> com = elementAfter(text, "type=\"normal\"", k, "centerOfMass");
    ASSERT_EQ(ja.size(), 66u);
    ASSERT_EQ(q.size(), 92u);
    ASSERT_EQ(p.size(), 69u);
    ASSERT_EQ(com.size(), 3u);
    ASSERT_TRUE(s.has_joint_angles && s.has_segment_poses && s.has_com);
    EXPECT_FALSE(s.has_foot_contacts);  // MVNX 3 has no footContacts
    for (std::size_t j = 0; j < 22; ++j) {
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(s.joint_angles[j][c], ja[3 * j + static_cast<std::size_t>(c)] * kDeg, 1e-12);
    }
    for (std::size_t g = 0; g < 23; ++g) {
      const Eigen::Quaterniond qf(q[4 * g], q[4 * g + 1], q[4 * g + 2], q[4 * g + 3]);
      EXPECT_NEAR(s.segment_orientation[g].norm(), 1.0, 1e-12);
      EXPECT_NEAR(std::abs(s.segment_orientation[g].dot(qf.normalized())), 1.0, 1e-12);
      EXPECT_NEAR(qf.norm(), 1.0, 1e-5);  // the file's own quaternions are unit to its 6 decimals
      for (int c = 0; c < 3; ++c)
        EXPECT_EQ(s.segment_position[g][c], p[3 * g + static_cast<std::size_t>(c)]);
    }
    for (int c = 0; c < 3; ++c) EXPECT_EQ(s.com[c], com[static_cast<std::size_t>(c)]);
  }
  // v3 names the shoulder joints jRightC7Shoulder / jLeftC7Shoulder: they land in
  // jRight/LeftT4Shoulder (6, 10).
  const std::vector<double> ja0 = elementAfter(text, "type=\"normal\"", 0, "jointAngle");
  EXPECT_NEAR(f.frames[0].joint_angles[6].z(), ja0[3 * 6 + 2] * kDeg, 1e-12);
  EXPECT_NEAR(f.frames[0].joint_angles[10].x(), ja0[3 * 10] * kDeg, 1e-12);
}

TEST(Mvnx, Version4FileWithFootContactsAndReferenceFrames) {
  const fs::path path = testing::mocapDataDir() / "xsens_test_mocap.mvnx";
  const MvnxFile f = readMvnx(path);
  const std::string text = readText(path);
  EXPECT_EQ(f.version, 4);
  EXPECT_EQ(f.frame_rate, 60.0);
  EXPECT_EQ(f.configuration, "UpperBody");
  ASSERT_EQ(f.frames.size(), 112u);
  ASSERT_EQ(f.reference_types.size(), 3u);
  EXPECT_EQ(f.reference_types[2], "tpose-isb");
  ASSERT_EQ(f.foot_contact_labels.size(), 4u);
  EXPECT_EQ(f.foot_contact_labels[0], "LeftFoot_Heel");
  // Frames are 1/60 s apart (time in whole ms: 0, 17, 33, ...).
  EXPECT_NEAR(f.frames.back().t - f.frames.front().t, 111.0 / 60.0, 1.5e-3);
  int contacts_checked = 0;
  for (int k : {0, 50, 111}) {
    const HumanSample& s = f.frames[static_cast<std::size_t>(k)];
    const std::vector<double> fc = elementAfter(text, "type=\"normal\"", k, "footContacts");
    const std::vector<double> ja = elementAfter(text, "type=\"normal\"", k, "jointAngle");
    ASSERT_EQ(fc.size(), 4u);
    ASSERT_TRUE(s.has_foot_contacts);
    EXPECT_EQ(s.left_foot_contact, fc[0] == 1 || fc[1] == 1);
    EXPECT_EQ(s.right_foot_contact, fc[2] == 1 || fc[3] == 1);
    ++contacts_checked;
    for (std::size_t j = 0; j < 22; ++j)
      EXPECT_NEAR(s.joint_angles[j].z(), ja[3 * j + 2] * kDeg, 1e-12);
  }
  EXPECT_EQ(contacts_checked, 3);
  // The identity reference frame: all orientations identity; the T-pose: the hands far apart.
  for (const auto& q : f.reference_frames[0].segment_orientation) EXPECT_NEAR(q.w(), 1.0, 1e-9);
  const auto& tpose = f.reference_frames[1];
  EXPECT_GT((tpose.segment_position[14] - tpose.segment_position[10]).norm(), 1.2);
}

void expectMvnxError(const std::string& xml, int line, const std::string& text) {
  testing::ScratchDir dir("locoman_mvnx_bad");
  const fs::path file = dir.path / "bad.mvnx";
  testing::writeText(file, xml);
  try {
    (void)readMvnx(file);
    ADD_FAILURE() << "no error; expected: " << text;
  } catch (const ParseError& e) {
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    EXPECT_NE(e.file().find("bad.mvnx"), std::string::npos);
  }
}

/// A minimal valid v4 document with one frame; `frame` replaces the frame's content.
std::string minimalMvnx(const std::string& frame, const std::string& version = "4") {
  std::string s = "<?xml version=\"1.0\"?>\n<mvnx version=\"" + version +
                  "\">\n<subject frameRate=\"60\">\n<segments>\n";
  for (auto n : kSegmentNames) s += "<segment label=\"" + std::string(n) + "\"/>\n";
  s += "</segments>\n<joints>\n";
  for (auto n : kJointNames) s += "<joint label=\"" + std::string(n) + "\"/>\n";
  s += "</joints>\n<frames>\n<frame time=\"0\" index=\"0\" ms=\"0\" type=\"normal\">\n" + frame +
       "</frame>\n</frames>\n</subject>\n</mvnx>\n";
  return s;
}

std::string repeat(const std::string& v, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s += (i ? " " : "") + v;
  return s;
}

TEST(Mvnx, BadInputGivesFileLineExpectedFound) {
  const std::string pose = "<orientation>" + repeat("1 0 0 0", 23) + "</orientation>\n<position>" +
                           repeat("0 0 1", 23) + "</position>\n";
  // The minimal document is valid.
  {
    testing::ScratchDir dir("locoman_mvnx_ok");
    testing::writeText(dir.path / "ok.mvnx",
                       minimalMvnx(pose + "<centerOfMass>0 0 1</centerOfMass>\n"));
    const MvnxFile f = readMvnx(dir.path / "ok.mvnx");
    ASSERT_EQ(f.frames.size(), 1u);
    EXPECT_TRUE(f.frames[0].has_com);
    EXPECT_FALSE(f.frames[0].has_joint_angles);
  }
  // Lines: 1 <?xml>, 2 <mvnx>, 3 <subject>, 4 <segments>, 5-27 segments, 28, 29 <joints>, 30-51
  // joints, 52, 53 <frames>, 54 <frame>, then its children one per line.
  const int frame_line = 54;
  expectMvnxError(minimalMvnx("<orientation>" + repeat("1 0 0 0", 22) +
                              "</orientation>\n<position>" + repeat("0 0 1", 23) + "</position>\n"),
                  frame_line + 1, "<orientation>: expected 92 values, found 88");
  expectMvnxError(minimalMvnx(pose + "<jointAngle>" + repeat("1", 65) + " nan</jointAngle>\n"),
                  frame_line + 3, "value 66: expected a finite number, found 'nan'");
  expectMvnxError(minimalMvnx("<orientation>" + repeat("0 0 0 0", 23) +
                              "</orientation>\n<position>" + repeat("0 0 1", 23) + "</position>\n"),
                  frame_line + 1, "expected a unit quaternion");
  expectMvnxError(minimalMvnx(pose, "5"), 2, "version: expected 3 or 4, found 5");
  expectMvnxError(minimalMvnx(pose + "<centerOfMass>0 0 one</centerOfMass>\n"), frame_line + 3,
                  "expected a number, found 'one'");
  expectMvnxError(minimalMvnx(pose + "<footContacts>1 1 1 1</footContacts>\n"), frame_line + 3,
                  "without a <footContactDefinition>");
  std::string renamed = minimalMvnx(pose);
  renamed.replace(renamed.find("\"RightToe\""), 10, "\"RightToes\"");
  expectMvnxError(renamed, 23,
                  "expected one of the 23 MVN segment names (once each), found 'RightToes'");
  std::string broken = minimalMvnx(pose);
  broken.replace(broken.find("</frames>"), 9, "</frame>");
  testing::ScratchDir dir("locoman_mvnx_xml");
  testing::writeText(dir.path / "x.mvnx", broken);
  EXPECT_THROW((void)readMvnx(dir.path / "x.mvnx"), ParseError);
  EXPECT_THROW((void)readMvnx(dir.path / "missing.mvnx"), ParseError);
}

}  // namespace
}  // namespace locoman::mocap
