#include "locoman/mocap/recording.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <sstream>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "mocap/text_parse.hpp"

namespace locoman::mocap {

namespace {

namespace fs = std::filesystem;

std::string suffix(int take) {
  if (take == 0) return "";
  char buf[16];
  std::snprintf(buf, sizeof buf, "_%05d", take);
  return buf;
}

double rateOf(const RawStream& s) {
  const auto n = s.time.size();
  return n > 1 ? static_cast<double>(n - 1) / (s.time.back() - s.time.front()) : 0.0;
}

StreamInfo infoOf(const std::string& name, const fs::path& file, const RawStream& s) {
  StreamInfo info;
  info.name = name;
  info.file = file;
  info.present = true;
  info.samples = static_cast<int>(s.time.size());
  info.t_first = s.time.front();
  info.t_last = s.time.back();
  info.rate_hz = rateOf(s);
  return info;
}

/// Decides the alignment of a secondary stream against the joint-angle stream.
StreamAlignment chooseAlignment(const StreamInfo& base, const StreamInfo& other) {
  const double overlap =
      std::min(base.t_last, other.t_last) - std::max(base.t_first, other.t_first);
  const double shorter = std::min(base.duration(), other.duration());
  return overlap >= 0.5 * shorter ? StreamAlignment::kTimestamp : StreamAlignment::kStreamStart;
}

/// Walks a stream's samples at increasing query times: returns the bracketing index i (time[i] <= t
/// < time[i+1]) and the interpolation weight in [0, 1]; clamps outside the span and counts it.
class Cursor {
 public:
  explicit Cursor(const RawStream& s) : s_(s) {}
  void locate(double t, int& i, double& w, int& held) {
    const auto& time = s_.time;
    const int n = static_cast<int>(time.size());
    if (t <= time.front()) {
      if (t < time.front()) ++held;
      i = 0;
      w = 0.0;
      return;
    }
    if (t >= time.back()) {
      if (t > time.back()) ++held;
      i = n - 2;
      w = 1.0;
      return;
    }
    while (k_ + 1 < n - 1 && time[k_ + 1] <= t) ++k_;
    i = k_;
    w = (t - time[k_]) / (time[k_ + 1] - time[k_]);
  }

 private:
  const RawStream& s_;
  int k_ = 0;
};

}  // namespace

namespace {

std::string readStreamText(const fs::path& file) {
  checkFileSize(file, kMaxRecordingStreamBytes, "the stream log");
  std::ifstream in(file, std::ios::binary);
  if (!in)
    throw ParseError(file.string(), 0,
                     "cannot open the stream log (expected a YARP data-dumper data.log)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void checkTake(const fs::path& folder, int take) {
  if (take < 0 || take > 99999) {
    throw ParseError(folder.string(), 0, "take must be in [0, 99999], got " + std::to_string(take));
  }
}

}  // namespace

RawStream readStreamLog(const fs::path& file, int values_per_line) {
  return parseStreamLog(readStreamText(file), file.string(), values_per_line);
}

RawStream parseStreamLog(std::string_view text, const std::string& fname, int values_per_line) {
  RawStream s;
  s.values_per_line = values_per_line;
  int line_no = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    const bool has_newline = end != std::string::npos;
    if (!has_newline) end = text.size();
    std::string_view line(text.data() + pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (detail::isBlank(line)) {
      if (pos >= text.size()) break;  // a blank last line is fine
      throw ParseError(fname, line_no,
                       "empty line (expected '<counter> <timestamp> " +
                           std::to_string(values_per_line) + " values')");
    }
    detail::FieldReader fields(line);
    const int found = fields.count();
    if (found != values_per_line + 2) {
      throw ParseError(fname, line_no,
                       "wrong number of fields: expected " + std::to_string(values_per_line + 2) +
                           " (counter, timestamp, " + std::to_string(values_per_line) +
                           " values), found " + std::to_string(found) +
                           (has_newline ? "" : " (truncated last line?)"));
    }
    double counter = 0.0;
    double t = 0.0;
    detail::FieldError err;
    if (!fields.next(counter, err) || !fields.next(t, err)) {
      throw ParseError(fname, line_no,
                       "field " + std::to_string(err.index + 1) + ": " + err.message);
    }
    if (!s.time.empty() && !(t > s.time.back())) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "timestamp does not increase: expected > %.6f, found %.6f",
                    s.time.back(), t);
      throw ParseError(fname, line_no, buf);
    }
    s.time.push_back(t);
    for (int k = 0; k < values_per_line; ++k) {
      double v = 0.0;
      if (!fields.next(v, err)) {
        throw ParseError(fname, line_no,
                         "field " + std::to_string(err.index + 1) + " (value " +
                             std::to_string(k + 1) + " of " + std::to_string(values_per_line) +
                             "): " + err.message);
      }
      s.values.push_back(v);
    }
  }
  if (s.time.size() < 2) {
    throw ParseError(fname, line_no,
                     "expected at least 2 samples, found " + std::to_string(s.time.size()));
  }
  return s;
}

int countTakes(const fs::path& folder) {
  int n = 0;
  while (fs::is_regular_file(folder / ("jointAngles" + suffix(n)) / "data.log")) ++n;
  return n;
}

Recording readRecording(const fs::path& folder, int take) {
  checkTake(folder, take);
  if (!fs::is_directory(folder)) {
    throw ParseError(folder.string(), 0,
                     "not a recording folder (expected a directory with jointAngles/, pos/, COM/)");
  }
  const std::string sfx = suffix(take);
  const fs::path joints_file = folder / ("jointAngles" + sfx) / "data.log";
  if (!fs::is_regular_file(joints_file)) {
    throw ParseError(joints_file.string(), 0,
                     "missing joint-angle stream of take " + std::to_string(take) +
                         " (the folder has " + std::to_string(countTakes(folder)) + " take(s))");
  }
  const std::string joints_text = readStreamText(joints_file);
  RecordingTexts texts;
  texts.joint_angles = joints_text;
  std::string pose_text, com_text;
  if (const fs::path f = folder / ("pos" + sfx) / "data.log"; fs::is_regular_file(f)) {
    pose_text = readStreamText(f);
    texts.pose = pose_text;
  }
  if (const fs::path f = folder / ("COM" + sfx) / "data.log"; fs::is_regular_file(f)) {
    com_text = readStreamText(f);
    texts.com = com_text;
  }
  return parseRecording(texts, folder, take);
}

Recording parseRecording(const RecordingTexts& texts, const fs::path& folder, int take) {
  checkTake(folder, take);
  const std::string sfx = suffix(take);
  const fs::path joints_file = folder / ("jointAngles" + sfx) / "data.log";
  Recording rec;
  rec.folder = folder;
  rec.take = take;
  const RawStream joints = parseStreamLog(texts.joint_angles, joints_file.string(), kJointAnglesValues);
  rec.joint_angles = infoOf("jointAngles" + sfx, joints_file, joints);
  rec.joint_angles.alignment = StreamAlignment::kTimestamp;

  RawStream pose;
  const fs::path pose_file = folder / ("pos" + sfx) / "data.log";
  if (texts.pose) {
    pose = parseStreamLog(*texts.pose, pose_file.string(), kPoseValues);
    rec.pose = infoOf("pos" + sfx, pose_file, pose);
    rec.pose.alignment = chooseAlignment(rec.joint_angles, rec.pose);
    // The quaternions are stored multiplied by 180/pi: check the scale, then divide and normalise.
    constexpr double kScale = 180.0 / std::numbers::pi;
    const int n = static_cast<int>(pose.time.size());
    for (int r = 0; r < n; ++r) {
      for (int seg = 0; seg < kNumSegments; ++seg) {
        double* q = pose.values.data() + static_cast<std::ptrdiff_t>(r) * kPoseValues + 7 * seg + 3;
        const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
        if (std::abs(norm / kScale - 1.0) > 1e-3) {
          char buf[200];
          std::snprintf(
              buf, sizeof buf,
              "segment %s: quaternion norm expected 57.2958 (unit quaternion x 180/pi), found %.6g",
              std::string(kSegmentNames[static_cast<std::size_t>(seg)]).c_str(), norm);
          throw ParseError(pose_file.string(), r + 1, buf);
        }
        for (int c = 0; c < 4; ++c) q[c] /= norm;
      }
    }
  }
  RawStream com;
  const fs::path com_file = folder / ("COM" + sfx) / "data.log";
  if (texts.com) {
    com = parseStreamLog(*texts.com, com_file.string(), kComValues);
    rec.com = infoOf("COM" + sfx, com_file, com);
    rec.com.alignment = chooseAlignment(rec.joint_angles, rec.com);
  }

  constexpr double kDegToRad = std::numbers::pi / 180.0;
  const int n = static_cast<int>(joints.time.size());
  rec.samples.resize(static_cast<std::size_t>(n));
  Cursor pose_cursor(pose);
  Cursor com_cursor(com);
  const double t0 = joints.time.front();
  for (int k = 0; k < n; ++k) {
    HumanSample& s = rec.samples[static_cast<std::size_t>(k)];
    const double tj = joints.time[static_cast<std::size_t>(k)];
    s.t = tj - t0;
    s.has_joint_angles = true;
    const double* ja = joints.values.data() + static_cast<std::ptrdiff_t>(k) * kJointAnglesValues;
    for (int j = 0; j < kNumJoints; ++j) {
      s.joint_angles[static_cast<std::size_t>(j)] =
          kDegToRad * Eigen::Vector3d(ja[3 * j], ja[3 * j + 1], ja[3 * j + 2]);
    }
    if (rec.pose.present) {
      const double tq =
          rec.pose.alignment == StreamAlignment::kTimestamp ? tj : s.t + pose.time.front();
      int i = 0;
      double w = 0.0;
      pose_cursor.locate(tq, i, w, rec.pose.held_samples);
      const double* a = pose.values.data() + static_cast<std::ptrdiff_t>(i) * kPoseValues;
      const double* b = a + kPoseValues;
      for (int seg = 0; seg < kNumSegments; ++seg) {
        const double* pa = a + 7 * seg;
        const double* pb = b + 7 * seg;
        const auto us = static_cast<std::size_t>(seg);
        s.segment_position[us] = (1.0 - w) * Eigen::Vector3d(pa[0], pa[1], pa[2]) +
                                 w * Eigen::Vector3d(pb[0], pb[1], pb[2]);
        const Eigen::Quaterniond qa(pa[3], pa[4], pa[5], pa[6]);
        const Eigen::Quaterniond qb(pb[3], pb[4], pb[5], pb[6]);
        s.segment_orientation[us] = qa.slerp(w, qb).normalized();
      }
      s.has_segment_poses = true;
    }
    if (rec.com.present) {
      const double tc =
          rec.com.alignment == StreamAlignment::kTimestamp ? tj : s.t + com.time.front();
      int i = 0;
      double w = 0.0;
      com_cursor.locate(tc, i, w, rec.com.held_samples);
      const double* a = com.values.data() + static_cast<std::ptrdiff_t>(i) * kComValues;
      const double* b = a + kComValues;
      s.com = (1.0 - w) * Eigen::Vector3d(a[0], a[1], a[2]) + w * Eigen::Vector3d(b[0], b[1], b[2]);
      s.has_com = true;
    }
  }
  return rec;
}

}  // namespace locoman::mocap
