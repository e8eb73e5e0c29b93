// Bad robot files give clear errors (what, where, expected, actual), never a crash.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "icub_fixture.hpp"
#include "locoman/core/error.hpp"

namespace locoman::model {
namespace {

std::string writeTemp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "locoman_bad_urdf";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path) << text;
  return path;
}

RobotModelSettings settingsFor(const std::string& path, std::vector<std::string> joints = {"j1"}) {
  RobotModelSettings s;
  s.urdf_path = path;
  s.joints = std::move(joints);
  return s;
}

std::string messageOf(const RobotModelSettings& s) {
  try {
    RobotModel m(s);
  } catch (const ModelError& e) {
    return e.what();
  } catch (const UnknownNameError& e) {
    return std::string("unknown name: ") + e.what();
  }
  return "no error";
}

const char* kTwoLinks = R"(<robot name="two">
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"><inertial><mass value="2"/><inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" velocity="2" effort="3"/></joint>
</robot>
)";

TEST(BadUrdf, MissingFile) {
  const std::string msg = messageOf(settingsFor("/nonexistent/robot.urdf"));
  EXPECT_NE(msg.find("'/nonexistent/robot.urdf' does not exist"), std::string::npos) << msg;
}

TEST(BadUrdf, MalformedXmlNamesTheLine) {
  const std::string path = writeTemp("malformed.urdf", "<robot name=\"x\">\n  <link name=\"a\">\n</robot>\n");
  const std::string msg = messageOf(settingsFor(path));
  EXPECT_NE(msg.find(path + ":"), std::string::npos) << msg;
  EXPECT_NE(msg.find("malformed XML"), std::string::npos) << msg;
}

TEST(BadUrdf, MissingParentLink) {
  std::string text = kTwoLinks;
  text.replace(text.find("<parent link=\"a\"/>"), 18, "<parent link=\"ghost\"/>");
  const std::string path = writeTemp("missing_parent.urdf", text);
  const std::string msg = messageOf(settingsFor(path));
  EXPECT_NE(msg.find(path + ":4: joint 'j1': parent link 'ghost' is not defined in the file"), std::string::npos)
      << msg;
}

TEST(BadUrdf, UnsupportedJointTypeAndDuplicateLink) {
  std::string text = kTwoLinks;
  text.replace(text.find("type=\"revolute\""), 15, "type=\"prismatic\"");
  EXPECT_NE(messageOf(settingsFor(writeTemp("prismatic.urdf", text))).find("type 'prismatic'; supported"),
            std::string::npos);
  std::string dup = kTwoLinks;
  dup.replace(dup.find("<link name=\"b\">"), 15, "<link name=\"a\">");
  EXPECT_NE(messageOf(settingsFor(writeTemp("dup.urdf", dup))).find("link 'a' is defined twice"), std::string::npos);
}

TEST(BadUrdf, NotARobotAndNoRoot) {
  EXPECT_NE(messageOf(settingsFor(writeTemp("nr.urdf", "<world/>\n"))).find("expected a <robot> root element, found <world>"),
            std::string::npos);
}

TEST(BadUrdf, JointListMustMatchTheUrdf) {
  const std::string path = writeTemp("two.urdf", kTwoLinks);
  EXPECT_EQ(messageOf(settingsFor(path)), "no error");
  const std::string typo = messageOf(settingsFor(path, {"j2"}));
  EXPECT_NE(typo.find("no joint 'j2'"), std::string::npos) << typo;
  EXPECT_NE(typo.find("closest: 'j1'"), std::string::npos) << typo;
  const std::string twice = messageOf(settingsFor(path, {"j1", "j1"}));
  EXPECT_NE(twice.find("listed twice"), std::string::npos) << twice;
  const std::string missing = messageOf(settingsFor(path, {}));
  EXPECT_NE(missing.find("movable joint 'j1'"), std::string::npos) << missing;
}

TEST(BadUrdf, SmallModelKinematicsAndMass) {
  // A closed form: b (2 kg) at the origin of a, joint at the origin: CoM at the origin, mass 3 kg.
  const RobotModel m(settingsFor(writeTemp("two2.urdf", kTwoLinks)));
  EXPECT_DOUBLE_EQ(m.totalMass(), 3.0);
  EXPECT_EQ(m.nj(), 1);
  EXPECT_DOUBLE_EQ(m.limits().velocity[0], 2.0);
  EXPECT_DOUBLE_EQ(m.limits().effort[0], 3.0);
}

TEST(BadUrdf, UnknownFrameNamesTheClosestMatch) {
  const auto& m = *testing::icub().model;
  try {
    (void)m.frameId("l_sol");
    FAIL() << "expected UnknownNameError";
  } catch (const UnknownNameError& e) {
    EXPECT_EQ(e.kind(), "frame");
    EXPECT_NE(std::string(e.what()).find("no frame (link) 'l_sol'"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("closest: 'l_sole'"), std::string::npos);
  }
  EXPECT_THROW((void)m.jointIndex("l_kne"), UnknownNameError);
}

}  // namespace
}  // namespace locoman::model
