#pragma once
// Test-only reader of the Xsens recordings in ../shared/data/xsens_recordings (YARP data-dumper logs, see its
// SOURCE.md): jointAngles/data.log `-1 <t> <66 values, degrees>`, pos/data.log `-1 <t> <23 x (x y z, quaternion
// w x y z scaled by 180/pi)>`, COM/data.log `-1 <t> <x y z>`. One HumanSample per jointAngles line, with the
// latest pos and COM lines at or before its time. The three streams' clocks do NOT agree (their first
// timestamps differ by 140-420 s in N-squat and N-shift, for streams of the same length): each stream's time is
// taken from its own first line.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "locoman/mocap/human_motion.hpp"
#include "test_paths.hpp"

namespace locoman::testing {

/// \brief data/xsens_recordings when shipped in the tree, else the shared copy beside the worktree.
inline std::string recordingsDir() {
  const std::string in_tree = sourcePath("data/xsens_recordings");
  if (std::filesystem::exists(in_tree + "/T-N")) return in_tree;
  return sourcePath("../shared/data/xsens_recordings");
}

struct LogLine {
  double t = 0.0;
  std::vector<double> values;
};

inline std::vector<LogLine> readLog(const std::string& path, size_t values) {
  std::vector<LogLine> out;
  std::ifstream f(path);
  std::string line;
  while (std::getline(f, line)) {
    std::istringstream ss(line);
    double counter = 0.0;
    LogLine l;
    if (!(ss >> counter >> l.t)) continue;
    double v = 0.0;
    while (ss >> v) l.values.push_back(v);
    if (l.values.size() == values) out.push_back(std::move(l));
  }
  return out;
}

/// \brief The samples of one recording folder (e.g. "N-squat"); t from the first joint-angle line.
inline std::vector<mocap::HumanSample> readRecording(const std::string& name) {
  const std::string dir = recordingsDir() + "/" + name;
  const auto joints = readLog(dir + "/jointAngles/data.log", 66);
  const auto pos = readLog(dir + "/pos/data.log", 161);
  const auto com = readLog(dir + "/COM/data.log", 3);
  std::vector<mocap::HumanSample> out;
  if (joints.empty()) return out;
  size_t ip = 0;
  size_t ic = 0;
  const double kDeg = M_PI / 180.0;
  for (const LogLine& j : joints) {
    mocap::HumanSample s;
    s.t = j.t - joints.front().t;
    s.has_joint_angles = true;
    for (int k = 0; k < mocap::kNumJoints; ++k) {
      s.joint_angles[static_cast<size_t>(k)] =
          Eigen::Vector3d(j.values[static_cast<size_t>(3 * k)], j.values[static_cast<size_t>(3 * k + 1)],
                          j.values[static_cast<size_t>(3 * k + 2)]) *
          kDeg;
    }
    while (ip + 1 < pos.size() && pos[ip + 1].t - pos.front().t <= s.t) ++ip;
    while (ic + 1 < com.size() && com[ic + 1].t - com.front().t <= s.t) ++ic;
    if (!pos.empty()) {
      s.has_segment_poses = true;
      const auto& v = pos[ip].values;
      for (int k = 0; k < mocap::kNumSegments; ++k) {
        const auto b = static_cast<size_t>(7 * k);
        s.segment_position[static_cast<size_t>(k)] = Eigen::Vector3d(v[b], v[b + 1], v[b + 2]);
        s.segment_orientation[static_cast<size_t>(k)] =
            Eigen::Quaterniond(v[b + 3], v[b + 4], v[b + 5], v[b + 6]).normalized();
      }
    }
    if (!com.empty()) {
      s.has_com = true;
      s.com = Eigen::Vector3d(com[ic].values[0], com[ic].values[1], com[ic].values[2]);
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace locoman::testing
