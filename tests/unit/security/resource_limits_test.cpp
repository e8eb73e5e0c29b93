// Issue 20, resource limits on files: a recording, QPS, BVH, MVNX, trajectory, timeline, command, YAML or URDF file
// of several GB is refused before it is loaded (sparse files: no disk is used), with an error that names the file,
// its size and the limit; YAML nested a hundred thousand levels deep and a "billion laughs" of anchors are clear
// errors; a BVH with a million joints (nested, or siblings) is a clear error. The peak resident memory of the
// process is the independent check that nothing was loaded.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "locoman/input/timeline.hpp"
#include "locoman/io/calibration_config.hpp"
#include "locoman/io/gait_config.hpp"
#include "locoman/io/gamepad_config.hpp"
#include "locoman/io/motion_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/mocap/bvh_reader.hpp"
#include "locoman/mocap/mvnx_reader.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/model/robot_model.hpp"
#include "locoman/qp/qps_reader.hpp"
#include "locoman/trajectory/trajectory.hpp"
#include "test_paths.hpp"

namespace locoman {
namespace {

namespace fs = std::filesystem;

fs::path scratch() {
  static const fs::path dir = [] {
    fs::path d = fs::temp_directory_path() / ("locoman_limits_" + std::to_string(::getpid()));
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

/// Peak resident set of this process (bytes).
long long peakRss() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<long long>(u.ru_maxrss) * 1024;
}

fs::path sparse(const std::string& name, std::uintmax_t bytes, const std::string& head = {}) {
  const fs::path p = scratch() / name;
  fs::create_directories(p.parent_path());
  {
    std::ofstream out(p, std::ios::binary | std::ios::trunc);
    out << head;
  }
  fs::resize_file(p, bytes);
  return p;
}

constexpr std::uintmax_t kFiveGiB = std::uintmax_t{5} << 30;

void expectRefused(const std::function<void()>& read, const fs::path& file) {
  const long long before = peakRss();
  try {
    read();
    ADD_FAILURE() << file << ": read without error";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(file.string()), std::string::npos) << m;
    EXPECT_NE(m.find(std::to_string(kFiveGiB) + " bytes"), std::string::npos) << m;
    EXPECT_NE(m.find("more than the limit"), std::string::npos) << m;
  }
  EXPECT_LT(peakRss() - before, 64ll << 20) << file;
}

TEST(FileLimits, MultiGigabyteFilesAreRefusedBeforeLoading) {
  const fs::path rec = scratch() / "recording";
  const fs::path joints = sparse("recording/jointAngles/data.log", kFiveGiB, "-1 1530612862.1 0 0 0\n");
  expectRefused([&] { (void)mocap::readRecording(rec); }, joints);
  expectRefused([&] { (void)mocap::readStreamLog(joints, 66); }, joints);
  const fs::path qps = sparse("big.qps", kFiveGiB, "NAME BIG\nROWS\n");
  expectRefused([&] { (void)qp::readQps(qps.string()); }, qps);
  const fs::path bvh = sparse("big.bvh", kFiveGiB, "HIERARCHY\nROOT Hips\n");
  expectRefused([&] { (void)mocap::readBvh(bvh); }, bvh);
  const fs::path mvnx = sparse("big.mvnx", kFiveGiB, "<?xml version=\"1.0\"?>\n<mvnx version=\"4\">\n");
  expectRefused([&] { (void)mocap::readMvnx(mvnx); }, mvnx);
  const fs::path traj = sparse("big_trajectory.csv", kFiveGiB, "# locoman_trajectory: 1\n");
  expectRefused([&] { (void)trajectory::readTrajectoryCsv(traj.string()); }, traj);
  const fs::path timeline = sparse("big_timeline.csv", kFiveGiB, "t,vx,vy,omega,event\n");
  expectRefused([&] { (void)input::readTimeline(timeline.string()); }, timeline);
  expectRefused([&] { (void)io::readCommands(timeline.string()); }, timeline);
  const fs::path yaml = sparse("big.yaml", kFiveGiB, "schema_version: 1\n");
  expectRefused([&] { (void)io::loadGaitConfig(yaml.string()); }, yaml);
  const fs::path urdf = sparse("big.urdf", kFiveGiB, "<robot name=\"r\">\n");
  expectRefused(
      [&] {
        model::RobotModelSettings s;
        s.urdf_path = urdf.string();
        const model::RobotModel m(s);
      },
      urdf);
}

TEST(FileLimits, TheLimitIsExact) {
  // One byte over the configuration limit is refused, the limit itself is read (and then fails as YAML would).
  const fs::path over = sparse("over.yaml", kMaxConfigBytes + 1, "schema_version: 1\n");
  EXPECT_THROW((void)io::loadGaitConfig(over.string()), ConfigError);
  try {
    (void)io::loadGaitConfig(over.string());
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("more than the limit of 67108864 bytes"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(checkFileSize(over, kMaxConfigBytes + 1, "x"));
  EXPECT_THROW(checkFileSize(over, kMaxConfigBytes, "x"), ParseError);
  EXPECT_NO_THROW(checkFileSize(scratch() / "does_not_exist", 0, "x"));  // the reader's open reports it
}

fs::path writeText(const std::string& name, const std::string& text) {
  const fs::path p = scratch() / name;
  std::ofstream(p, std::ios::binary | std::ios::trunc) << text;
  return p;
}

// yaml-cpp 0.7 bounds its recursion (DeepRecursion, a ParserException): the readers report it at its line.
TEST(FileLimits, DeeplyNestedYamlIsAClearError) {
  for (const std::string& open : {std::string("["), std::string("{a: "), std::string("- ")}) {
    std::string text = "schema_version: 1\nx: ";
    for (int i = 0; i < 100000; ++i) text += open;
    const fs::path p = writeText("deep.yaml", text);
    try {
      (void)io::loadGaitConfig(p.string());
      ADD_FAILURE() << "read without error";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string() + ":2"), std::string::npos) << e.what();
    }
  }
}

// Anchors and aliases: yaml-cpp shares an aliased node instead of copying it, and the readers never walk a node
// they do not expect, so 10^9 leaves by expansion are an error about the first unexpected key or value.
TEST(FileLimits, BillionLaughsIsAClearError) {
  std::string laughs = "l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]\n";
  for (int i = 1; i <= 9; ++i) {
    laughs += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) laughs += (k ? ", *l" : "*l") + std::to_string(i - 1);
    laughs += "]\n";
  }
  const long long before = peakRss();
  // As unknown keys of every reader that stands alone, and as values of known keys.
  const fs::path p = writeText("laughs.yaml", "schema_version: 1\n" + laughs);
  EXPECT_THROW((void)io::loadGaitConfig(p.string()), ConfigError);
  EXPECT_THROW((void)io::loadGamepadConfig(p.string()), ConfigError);
  EXPECT_THROW((void)io::loadCalibrationConfig(p.string()), ConfigError);
  EXPECT_THROW((void)io::loadMotionConfig(p.string()), ConfigError);
  EXPECT_THROW((void)io::parseRobotDescription(p.string()), ConfigError);
  const fs::path q = writeText("laughs_values.yaml", laughs + "schema_version: *l9\nrobot: *l9\njoints: *l9\n");
  EXPECT_THROW((void)io::loadGaitConfig(q.string()), ConfigError);
  EXPECT_THROW((void)io::parseRobotDescription(q.string()), ConfigError);
  EXPECT_THROW((void)io::loadMotionConfig(q.string()), ConfigError);
  EXPECT_LT(peakRss() - before, 64ll << 20);
}

std::string bvhText(std::size_t joints, bool nested, const std::string& frames = "1") {
  const std::string root = "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
                           "Zrotation Xrotation Yrotation\n";
  const std::string joint = "JOINT j\n{\nOFFSET 0 1 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  std::string text = root;
  text.reserve(root.size() + joints * (joint.size() + 2) + 64);
  for (std::size_t i = 0; i < joints; ++i) {
    text += joint;
    if (!nested) text += "}\n";
  }
  for (std::size_t i = 0; i <= (nested ? joints : 0); ++i) text += "}\n";
  text += "MOTION\nFrames: " + frames + "\nFrame Time: 0.01\n";
  for (std::size_t i = 0; i < 6 + 3 * joints; ++i) text += "0 ";
  return text + "\n";
}

std::string bvhError(const std::string& text, int* line = nullptr) {
  const fs::path p = writeText("limits.bvh", text);
  try {
    (void)mocap::readBvh(p);
  } catch (const ParseError& e) {
    if (line != nullptr) *line = e.line();
    return e.what();
  }
  return "read without error";
}

// A million joints, nested or siblings (70 MB): refused at the 200000th word of the hierarchy, before the joints
// are built; the recursion is bounded at 256 levels (without the bound, a million levels overflow the stack).
TEST(FileLimits, ABvhWithAMillionJointsIsAClearError) {
  const long long before = peakRss();
  for (const bool nested : {true, false}) {
    const std::string m = bvhError(bvhText(1000000, nested));
    EXPECT_NE(m.find("more than 200000 words before MOTION (at most 10000 joints are read)"), std::string::npos) << m;
  }
  EXPECT_LT(peakRss() - before, 512ll << 20);  // the file's text, twice, and 200000 words
  int line = 0;
  const std::string deep = bvhError(bvhText(1000, true), &line);
  EXPECT_NE(deep.find("nested 256 levels deep; at most 256 are read"), std::string::npos) << deep;
  EXPECT_EQ(line, 6 + 255 * 4);  // the line of the 256th JOINT
  const std::string wide = bvhError(bvhText(10001, false));
  EXPECT_NE(wide.find("more than 10000 joints in the hierarchy"), std::string::npos) << wide;
  // The control case: 10000 sibling joints and 255 levels are read, with their frame.
  EXPECT_EQ(bvhError(bvhText(9999, false)), "read without error");
  EXPECT_EQ(bvhError(bvhText(254, true)), "read without error");
  // A frame count the file cannot hold is refused before its matrix is allocated (2e9 x 9 doubles: 144 GB).
  const std::string frames = bvhError(bvhText(1, false, "2000000000"));
  EXPECT_NE(frames.find("cannot fit in the rest of the file"), std::string::npos) << frames;
  const std::string huge = bvhError(bvhText(1, false, "1e300"));  // (was a float-to-int overflow)
  EXPECT_NE(huge.find("cannot fit in the rest of the file"), std::string::npos) << huge;
}

TEST(FileLimits, ShippedInputsAreFarBelowTheLimits) {
  // The control case: every real input of each kind is read (the limits refuse nothing real).
  const fs::path src = LOCOMAN_SOURCE_DIR;
  EXPECT_NO_THROW((void)mocap::readBvh(src / "data/mocap/cmu_12_01_walk.bvh"));
  EXPECT_NO_THROW((void)mocap::readMvnx(src / "data/mocap/xsens_test_mocap.mvnx"));
  EXPECT_NO_THROW((void)mocap::readRecording(src / "data/xsens_recordings/N-squat"));
  EXPECT_NO_THROW((void)qp::readQps((src / "data/maros_meszaros/QFORPLAN.SIF").string()));
  EXPECT_NO_THROW((void)io::loadGaitConfig((src / "problems/icub/ismpc.yaml").string()));
}

}  // namespace
}  // namespace locoman
