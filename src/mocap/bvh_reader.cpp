#include "locoman/mocap/bvh_reader.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <utility>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "mocap/text_parse.hpp"

namespace locoman::mocap {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Real skeletons have 20-100 joints nested up to about 15 deep; the parser recurses once per level. A joint takes
// 11-14 words of the hierarchy, so the tokens are bounded as well (their memory, before the joints are counted).
constexpr int kMaxBvhDepth = 256;
constexpr std::size_t kMaxBvhJoints = 10000;
constexpr std::size_t kMaxHierarchyTokens = 20 * kMaxBvhJoints;

/// Tokens of the hierarchy section with their line numbers.
class Tokens {
 public:
  Tokens(std::string file, std::string_view text) : file_(std::move(file)) {
    int line = 1;
    std::size_t i = 0;
    while (i < text.size()) {
      const char c = text[i];
      if (c == '\n') {
        ++line;
        ++i;
        continue;
      }
      if (detail::isSpace(c)) {
        ++i;
        continue;
      }
      const std::size_t b = i;
      while (i < text.size() && !detail::isSpace(text[i])) ++i;
      tokens_.emplace_back(text.substr(b, i - b), line);
      if (tokens_.back().first == "MOTION") break;
      if (tokens_.size() > kMaxHierarchyTokens) {
        throw ParseError(file_, line,
                         "the HIERARCHY section has more than " + std::to_string(kMaxHierarchyTokens) +
                             " words before MOTION (at most " + std::to_string(kMaxBvhJoints) + " joints are read)");
      }
    }
    end_offset_ = i;
    end_line_ = line;
  }
  [[nodiscard]] bool atEnd() const { return pos_ >= tokens_.size(); }
  [[nodiscard]] int line() const { return atEnd() ? end_line_ : tokens_[pos_].second; }
  [[nodiscard]] const std::string& peek() const {
    static const std::string kEmpty;
    return atEnd() ? kEmpty : tokens_[pos_].first;
  }
  std::string next(const std::string& what) {
    if (atEnd())
      throw ParseError(file_, end_line_, "expected " + what + ", found the end of the file");
    return tokens_[pos_++].first;
  }
  void expect(const std::string& word) {
    const int l = line();
    const std::string t = next("'" + word + "'");
    if (t != word) throw ParseError(file_, l, "expected '" + word + "', found '" + t + "'");
  }
  double number(const std::string& what) {
    const int l = line();
    const std::string t = next(what);
    detail::FieldReader r(t);
    double v = 0.0;
    detail::FieldError err;
    if (!r.next(v, err)) throw ParseError(file_, l, what + ": " + err.message);
    return v;
  }
  [[nodiscard]] std::size_t endOffset() const { return end_offset_; }
  [[nodiscard]] int endLine() const { return end_line_; }
  [[nodiscard]] const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<std::pair<std::string, int>> tokens_;
  std::size_t pos_ = 0;
  std::size_t end_offset_ = 0;
  int end_line_ = 1;
};

BvhChannel parseChannel(const std::string& t, const std::string& file, int line) {
  if (t == "Xposition") return BvhChannel::kXposition;
  if (t == "Yposition") return BvhChannel::kYposition;
  if (t == "Zposition") return BvhChannel::kZposition;
  if (t == "Xrotation") return BvhChannel::kXrotation;
  if (t == "Yrotation") return BvhChannel::kYrotation;
  if (t == "Zrotation") return BvhChannel::kZrotation;
  throw ParseError(file, line,
                   "expected a channel name (X/Y/Z position/rotation), found '" + t + "'");
}

void parseJoint(Tokens& tk, BvhMotion& m, int parent, bool end_site, std::string name, int line) {
  int depth = 0;
  for (int p = parent; p >= 0; p = m.joints[static_cast<std::size_t>(p)].parent) ++depth;
  if (depth >= kMaxBvhDepth) {
    throw ParseError(tk.file(), line,
                     "joint '" + name + "' is nested " + std::to_string(depth) + " levels deep; at most " +
                         std::to_string(kMaxBvhDepth) + " are read");
  }
  if (m.joints.size() >= kMaxBvhJoints) {
    throw ParseError(tk.file(), line,
                     "more than " + std::to_string(kMaxBvhJoints) + " joints in the hierarchy (at joint '" + name +
                         "')");
  }
  BvhJoint j;
  j.name = std::move(name);
  j.parent = parent;
  j.end_site = end_site;
  j.line = line;
  tk.expect("{");
  tk.expect("OFFSET");
  for (int k = 0; k < 3; ++k) j.offset[k] = tk.number("OFFSET of '" + j.name + "'");
  const int index = static_cast<int>(m.joints.size());
  if (!end_site) {
    const int l = tk.line();
    tk.expect("CHANNELS");
    const double n = tk.number("channel count of '" + j.name + "'");
    if (n != 3.0 && n != 6.0) {
      throw ParseError(
          tk.file(), l,
          "channel count of '" + j.name + "': expected 3 or 6, found " + std::to_string(n));
    }
    j.first_channel = m.num_channels;
    for (int k = 0; k < static_cast<int>(n); ++k) {
      const int lc = tk.line();
      j.channels.push_back(parseChannel(tk.next("a channel name"), tk.file(), lc));
    }
    int rotations = 0;
    for (BvhChannel c : j.channels) {
      if (c == BvhChannel::kXrotation || c == BvhChannel::kYrotation || c == BvhChannel::kZrotation)
        ++rotations;
    }
    if (rotations != 3) {
      throw ParseError(tk.file(), l,
                       "joint '" + j.name + "': expected 3 rotation channels, found " +
                           std::to_string(rotations));
    }
    m.num_channels += static_cast<int>(n);
  }
  m.joints.push_back(j);
  for (;;) {
    const int l = tk.line();
    const std::string t = tk.next("'JOINT', 'End' or '}'");
    if (t == "}") break;
    if (end_site)
      throw ParseError(tk.file(), l,
                       "End Site of '" + m.joints[static_cast<std::size_t>(parent)].name +
                           "': expected '}', found '" + t + "'");
    if (t == "JOINT") {
      const int lj = tk.line();
      std::string child = tk.next("a joint name");
      parseJoint(tk, m, index, false, std::move(child), lj);
    } else if (t == "End") {
      tk.expect("Site");
      parseJoint(tk, m, index, true, m.joints[static_cast<std::size_t>(index)].name + "_End", l);
    } else {
      throw ParseError(tk.file(), l,
                       "in joint '" + m.joints[static_cast<std::size_t>(index)].name +
                           "': expected 'JOINT', 'End Site' or '}', found '" + t + "'");
    }
  }
}

Eigen::Matrix3d axisRotation(BvhChannel c, double rad) {
  switch (c) {
    case BvhChannel::kXrotation:
      return Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
    case BvhChannel::kYrotation:
      return Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
    case BvhChannel::kZrotation:
      return Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    default:
      return Eigen::Matrix3d::Identity();
  }
}

struct NamePair {
  const char* bvh;
  Segment segment;
};

// Xsens MVN export, CMU MotionBuilder-style, Daz/Poser-style: BVH joint -> MVN segment whose frame
// it is.
constexpr NamePair kNameMap[] = {
    // Xsens MVN BVH export
    {"Hips", Segment::kPelvis},
    {"Chest", Segment::kL5},
    {"Chest2", Segment::kL3},
    {"Chest3", Segment::kT12},
    {"Chest4", Segment::kT8},
    {"Neck", Segment::kNeck},
    {"Head", Segment::kHead},
    {"RightCollar", Segment::kRightShoulder},
    {"RightShoulder", Segment::kRightUpperArm},
    {"RightElbow", Segment::kRightForeArm},
    {"RightWrist", Segment::kRightHand},
    {"LeftCollar", Segment::kLeftShoulder},
    {"LeftShoulder", Segment::kLeftUpperArm},
    {"LeftElbow", Segment::kLeftForeArm},
    {"LeftWrist", Segment::kLeftHand},
    {"RightHip", Segment::kRightUpperLeg},
    {"RightKnee", Segment::kRightLowerLeg},
    {"RightAnkle", Segment::kRightFoot},
    {"RightToe", Segment::kRightToe},
    {"LeftHip", Segment::kLeftUpperLeg},
    {"LeftKnee", Segment::kLeftLowerLeg},
    {"LeftAnkle", Segment::kLeftFoot},
    {"LeftToe", Segment::kLeftToe},
    // CMU, MotionBuilder-style (Hips, Neck, Head as above)
    {"LowerBack", Segment::kL5},
    {"Spine", Segment::kL3},
    {"Spine1", Segment::kT8},
    {"RightArm", Segment::kRightUpperArm},
    {"RightForeArm", Segment::kRightForeArm},
    {"RightHand", Segment::kRightHand},
    {"LeftArm", Segment::kLeftUpperArm},
    {"LeftForeArm", Segment::kLeftForeArm},
    {"LeftHand", Segment::kLeftHand},
    {"RightUpLeg", Segment::kRightUpperLeg},
    {"RightLeg", Segment::kRightLowerLeg},
    {"RightFoot", Segment::kRightFoot},
    {"RightToeBase", Segment::kRightToe},
    {"LeftUpLeg", Segment::kLeftUpperLeg},
    {"LeftLeg", Segment::kLeftLowerLeg},
    {"LeftFoot", Segment::kLeftFoot},
    {"LeftToeBase", Segment::kLeftToe},
    // Daz/Poser-style
    {"hip", Segment::kPelvis},
    {"abdomen", Segment::kL5},
    {"chest", Segment::kT8},
    {"neck", Segment::kNeck},
    {"head", Segment::kHead},
    {"rCollar", Segment::kRightShoulder},
    {"rShldr", Segment::kRightUpperArm},
    {"rForeArm", Segment::kRightForeArm},
    {"rHand", Segment::kRightHand},
    {"lCollar", Segment::kLeftShoulder},
    {"lShldr", Segment::kLeftUpperArm},
    {"lForeArm", Segment::kLeftForeArm},
    {"lHand", Segment::kLeftHand},
    {"rThigh", Segment::kRightUpperLeg},
    {"rShin", Segment::kRightLowerLeg},
    {"rFoot", Segment::kRightFoot},
    {"lThigh", Segment::kLeftUpperLeg},
    {"lShin", Segment::kLeftLowerLeg},
    {"lFoot", Segment::kLeftFoot},
};


}  // namespace

int BvhMotion::find(const std::string& name) const noexcept {
  for (std::size_t i = 0; i < joints.size(); ++i) {
    if (joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

BvhMotion readBvh(const std::filesystem::path& path) {
  const std::string file = path.string();
  checkFileSize(path, kMaxBvhBytes, "the BVH file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(file, 0, "cannot open the BVH file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parseBvh(buffer.str(), file);
}

BvhMotion parseBvh(std::string_view text, const std::string& file) {
  Tokens tk(file, text);
  BvhMotion m;
  tk.expect("HIERARCHY");
  {
    const int l = tk.line();
    tk.expect("ROOT");
    std::string name = tk.next("the root joint's name");
    parseJoint(tk, m, -1, false, std::move(name), l);
  }
  if (m.joints.front().channels.size() != 6) {
    throw ParseError(file, m.joints.front().line,
                     "root '" + m.joints.front().name +
                         "': expected 6 channels (position and rotation), found " +
                         std::to_string(m.joints.front().channels.size()));
  }
  tk.expect("MOTION");
  // The motion section, line by line.
  int line = tk.endLine();
  std::size_t pos = tk.endOffset();
  auto nextLine = [&](std::string_view& out) -> bool {
    while (pos < text.size()) {
      std::size_t e = text.find('\n', pos);
      if (e == std::string::npos) e = text.size();
      out = std::string_view(text.data() + pos, e - pos);
      pos = e + 1;
      if (out.find_first_not_of(" \t\r") == std::string_view::npos) {
        ++line;
        continue;
      }
      ++line;
      return true;
    }
    return false;
  };
  // The rest of the MOTION line itself (normally empty) is skipped by the first nextLine call when
  // blank.
  --line;
  std::string_view l;
  auto header = [&](std::string_view key) -> std::string_view {
    if (!nextLine(l))
      throw ParseError(file, line,
                       "expected '" + std::string(key) + "', found the end of the file");
    const auto b = l.find_first_not_of(" \t");
    if (l.substr(b).rfind(key, 0) != 0) {
      throw ParseError(file, line,
                       "expected '" + std::string(key) + "', found '" + std::string(l) + "'");
    }
    return l.substr(b + key.size());
  };
  const std::string_view frames_text = header("Frames:");
  double frames_d = 0.0;
  {
    detail::FieldReader r(frames_text);
    detail::FieldError err;
    if (r.count() != 1 || !r.next(frames_d, err) || frames_d < 1 ||
        frames_d != std::floor(frames_d)) {
      throw ParseError(
          file, line,
          "Frames: expected a positive integer, found '" + std::string(frames_text) + "'");
    }
  }
  const std::string_view dt_text = header("Frame Time:");
  {
    detail::FieldReader r(dt_text);
    detail::FieldError err;
    if (r.count() != 1 || !r.next(m.frame_time, err) || !(m.frame_time > 0.0)) {
      throw ParseError(
          file, line,
          "Frame Time: expected a positive number of s, found '" + std::string(dt_text) + "'");
    }
  }
  // Each frame is a line of at least one character and a separator per value: a frame count the rest of the file
  // cannot hold is an error before anything is allocated (and before the count is cast to int).
  const double room = static_cast<double>(text.size() - std::min(pos, text.size())) /
                          (2.0 * std::max(m.num_channels, 1)) + 1.0;
  if (frames_d > room) {
    throw ParseError(file, line,
                     "Frames: " + std::string(frames_text) + " frames of " + std::to_string(m.num_channels) +
                         " values cannot fit in the rest of the file (" +
                         std::to_string(text.size() - std::min(pos, text.size())) + " bytes)");
  }
  const int n = static_cast<int>(frames_d);
  m.frames.resize(n, m.num_channels);
  for (int f = 0; f < n; ++f) {
    if (!nextLine(l)) {
      throw ParseError(
          file, line,
          "expected " + std::to_string(n) + " frames (\"Frames:\"), found " + std::to_string(f));
    }
    detail::FieldReader r(l);
    const int found = r.count();
    if (found != m.num_channels) {
      throw ParseError(file, line,
                       "frame " + std::to_string(f) + ": expected " +
                           std::to_string(m.num_channels) + " values (one per channel), found " +
                           std::to_string(found));
    }
    detail::FieldError err;
    for (int c = 0; c < m.num_channels; ++c) {
      double v = 0.0;
      if (!r.next(v, err)) {
        throw ParseError(
            file, line,
            "frame " + std::to_string(f) + " value " + std::to_string(c + 1) + ": " + err.message);
      }
      m.frames(f, c) = v;
    }
  }
  if (nextLine(l)) {
    throw ParseError(file, line,
                     "expected " + std::to_string(n) + " frames (\"Frames:\"), found more");
  }
  return m;
}

void bvhForwardKinematics(const BvhMotion& m, int frame, BvhPose& out) {
  const std::size_t nj = m.joints.size();
  out.euler.resize(nj);
  out.position.resize(nj);
  out.rotation.resize(nj);
  out.local_rotation.resize(nj);
  const auto row = m.frames.row(frame);
  for (std::size_t i = 0; i < nj; ++i) {
    const BvhJoint& j = m.joints[i];
    Eigen::Vector3d t = j.offset;
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    int r = 0;
    for (std::size_t c = 0; c < j.channels.size(); ++c) {
      const double v = row(j.first_channel + static_cast<int>(c));
      switch (j.channels[c]) {
        case BvhChannel::kXposition:
          t.x() += v;
          break;
        case BvhChannel::kYposition:
          t.y() += v;
          break;
        case BvhChannel::kZposition:
          t.z() += v;
          break;
        default:
          R = R * axisRotation(j.channels[c], v * kDegToRad);
          e[r++] = v * kDegToRad;
          break;
      }
    }
    out.euler[i] = e;
    out.local_rotation[i] = R;
    if (j.parent < 0) {
      out.position[i] = t;
      out.rotation[i] = R;
    } else {
      const auto p = static_cast<std::size_t>(j.parent);
      out.position[i] = out.position[p] + out.rotation[p] * t;
      out.rotation[i] = out.rotation[p] * R;
    }
  }
}

int BvhMvnMap::segmentsMapped() const noexcept {
  int n = 0;
  for (int s : segment) n += s >= 0 ? 1 : 0;
  return n;
}

int BvhMvnMap::jointsMapped() const noexcept {
  int n = 0;
  for (int j : joint) n += j >= 0 ? 1 : 0;
  return n;
}

BvhMvnMap mapBvhToMvn(const BvhMotion& m) {
  BvhMvnMap map;
  map.segment.fill(-1);
  map.joint.fill(-1);
  for (const NamePair& p : kNameMap) {
    const int j = m.find(p.bvh);
    if (j >= 0 && !m.joints[static_cast<std::size_t>(j)].end_site) {
      auto& slot = map.segment[static_cast<std::size_t>(p.segment)];
      if (slot < 0) slot = j;
    }
  }
  for (int k = 0; k < kNumJoints; ++k) {
    const auto [parent, child] = kJointSegments[static_cast<std::size_t>(k)];
    const int bp = map.segment[static_cast<std::size_t>(parent)];
    const int bc = map.segment[static_cast<std::size_t>(child)];
    if (bp >= 0 && bc >= 0) map.joint[static_cast<std::size_t>(k)] = bc;
  }
  return map;
}

Eigen::Vector3d eulerZXY(const Eigen::Matrix3d& R) noexcept {
  // R = Rz(z) Rx(x) Ry(y): R(2,1) = sin x, R(2,0) = -cos x sin y, R(2,2) = cos x cos y,
  // R(0,1) = -sin z cos x, R(1,1) = cos z cos x.
  const double x = std::asin(std::clamp(R(2, 1), -1.0, 1.0));
  const double y = std::atan2(-R(2, 0), R(2, 2));
  const double z = std::atan2(-R(0, 1), R(1, 1));
  return {x, y, z};
}

std::vector<HumanSample> toHumanSamples(const BvhMotion& m, const BvhConversion& conv) {
  if (conv.first_frame < 0 || conv.first_frame >= m.numFrames()) {
    throw std::invalid_argument("toHumanSamples: first_frame must be in [0, " +
                                std::to_string(m.numFrames() - 1) + "], got " +
                                std::to_string(conv.first_frame));
  }
  if (!(conv.unit_to_m > 0.0)) {
    throw std::invalid_argument("toHumanSamples: unit_to_m must be > 0, got " +
                                std::to_string(conv.unit_to_m));
  }
  const BvhMvnMap map = mapBvhToMvn(m);
  Eigen::Matrix3d C = Eigen::Matrix3d::Identity();
  if (conv.y_up) C << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  // Joint-angle axes in the Z-up segment frame: x back, y up, z left (so that z is flexion,
  // positive forward).
  Eigen::Matrix3d P;
  P << -1, 0, 0, 0, 0, 1, 0, 1, 0;
  const bool all_segments = map.segmentsMapped() == kNumSegments;
  std::vector<HumanSample> out;
  out.reserve(static_cast<std::size_t>(m.numFrames() - conv.first_frame));
  BvhPose pose;
  for (int f = conv.first_frame; f < m.numFrames(); ++f) {
    bvhForwardKinematics(m, f, pose);
    HumanSample s;
    s.t = (f - conv.first_frame) * m.frame_time;
    for (int k = 0; k < kNumSegments; ++k) {
      const int b = map.segment[static_cast<std::size_t>(k)];
      if (b < 0) continue;
      const auto ub = static_cast<std::size_t>(b);
      s.segment_position[static_cast<std::size_t>(k)] = conv.unit_to_m * (C * pose.position[ub]);
      s.segment_orientation[static_cast<std::size_t>(k)] =
          Eigen::Quaterniond(Eigen::Matrix3d(C * pose.rotation[ub] * C.transpose())).normalized();
    }
    s.has_segment_poses = all_segments;
    for (int k = 0; k < kNumJoints; ++k) {
      if (map.joint[static_cast<std::size_t>(k)] < 0) continue;
      const auto [parent, child] = kJointSegments[static_cast<std::size_t>(k)];
      const auto bp = static_cast<std::size_t>(map.segment[static_cast<std::size_t>(parent)]);
      const auto bc = static_cast<std::size_t>(map.segment[static_cast<std::size_t>(child)]);
      const Eigen::Matrix3d rel = pose.rotation[bp].transpose() * pose.rotation[bc];
      s.joint_angles[static_cast<std::size_t>(k)] =
          eulerZXY(P * C * rel * C.transpose() * P.transpose());
    }
    s.has_joint_angles = false;  // not MVN's definition for every joint: see the header
    out.push_back(s);
  }
  return out;
}

}  // namespace locoman::mocap
