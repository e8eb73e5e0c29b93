#pragma once
/// \file
/// \brief Reader of the Xsens MVN recordings made with YARP's data dumper (folders with the streams
/// `jointAngles/`, `pos/` and `COM/`, each a `data.log` of `<counter> <unix time s> <values...>`
/// lines).
///
/// The three streams are sampled independently. The reader puts them on the time base of the
/// joint-angle stream (its own samples, t from 0) and interpolates the other two at those times:
/// linearly for positions and the centre of mass, by slerp for orientations. Units out: s, m, rad.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/mocap/human_motion.hpp"

namespace locoman::mocap {

/// \brief Number of values after the counter and the timestamp on one line of each stream.
inline constexpr int kJointAnglesValues = 3 * kNumJoints;  ///< 66, degrees
inline constexpr int kPoseValues =
    7 * kNumSegments;                 ///< 161: per segment x y z (m), w x y z (x 180/pi)
inline constexpr int kComValues = 3;  ///< m

/// \brief How a secondary stream (pos, COM) was put on the joint-angle time base.
enum class StreamAlignment {
  kAbsent,       ///< the stream is not in the folder
  kTimestamp,    ///< by unix timestamp (the stream was dumped in the same session as the joint
                 ///< angles)
  kStreamStart,  ///< by time since the stream's own first sample (dumped in another session, see
                 ///< readRecording)
};

/// \brief What was found in one stream of a recording.
struct StreamInfo {
  std::string name;            ///< "jointAngles", "pos", "COM" (with "_00001" for the second take)
  std::filesystem::path file;  ///< its data.log
  bool present = false;
  int samples = 0;       ///< lines read
  double t_first = 0.0;  ///< unix s, first timestamp
  double t_last = 0.0;   ///< unix s, last timestamp
  double rate_hz = 0.0;  ///< (samples - 1) / (t_last - t_first)
  StreamAlignment alignment = StreamAlignment::kAbsent;
  int held_samples =
      0;  ///< output samples outside this stream's time span (its end value was held)
  [[nodiscard]] double duration() const noexcept { return t_last - t_first; }
};

/// \brief A recording on the joint-angle stream's time base.
struct Recording {
  std::filesystem::path folder;
  int take = 0;
  StreamInfo joint_angles;
  StreamInfo pose;
  StreamInfo com;
  /// One sample per joint-angle line; t = timestamp - first timestamp (s). has_joint_angles is
  /// always set, has_segment_poses / has_com when the pos / COM streams are present; no foot
  /// contacts in these logs.
  std::vector<HumanSample> samples;
  [[nodiscard]] double duration() const noexcept {
    return samples.empty() ? 0.0 : samples.back().t;
  }
};

/// \brief Number of takes in a recording folder: 1 if it holds `jointAngles/`, 2 if also
/// `jointAngles_00001/`, and so on; 0 if none.
[[nodiscard]] int countTakes(const std::filesystem::path& folder);

/// \brief Reads take `take` (0: the streams without suffix, k: the streams with suffix `_0000k`) of
/// a recording.
///
/// The joint-angle stream is required; pos and COM are optional. Joint angles are converted from
/// degrees to rad; the pose stream's quaternions, stored multiplied by 180/pi, are divided by it (a
/// norm off 180/pi by more than 1e-3 relative is an error) and normalised.
///
/// Alignment: a secondary stream whose time span overlaps the joint-angle stream's span by at least
/// half of the shorter one is aligned by timestamp; otherwise by time since its own first sample.
/// In four of the seven shared recordings (N-squat, N-shift take 0, Ntorso, Nupperbody) the three
/// streams were dumped minutes apart from replays of the same take (their first values are
/// identical to the other take's), so absolute timestamps do not overlap at all and only the
/// stream-start alignment is meaningful.
///
/// \throws ParseError (file, line, what was expected, what was found) on a missing or unreadable
/// stream, a line
///         with the wrong number of values, a value that is not a number or not finite, a timestamp
///         that does not increase, a quaternion of the wrong scale, or a stream with fewer than 2
///         samples.
[[nodiscard]] Recording readRecording(const std::filesystem::path& folder, int take = 0);

/// \brief One stream's raw content: unix timestamps and `values_per_line` values per line (as in
/// the file).
struct RawStream {
  std::vector<double> time;    ///< unix s
  std::vector<double> values;  ///< row-major, time.size() x values_per_line
  int values_per_line = 0;
};

/// \brief Reads one data.log, checking every line (see readRecording for the errors).
[[nodiscard]] RawStream readStreamLog(const std::filesystem::path& file, int values_per_line);

/// \brief Parses one data.log held in memory (readStreamLog after its size check; `file` names it in the errors).
[[nodiscard]] RawStream parseStreamLog(std::string_view text, const std::string& file, int values_per_line);

/// \brief The texts of one take's streams, held in memory: the joint angles, and the poses and the CoM if present.
struct RecordingTexts {
  std::string_view joint_angles;
  std::optional<std::string_view> pose;
  std::optional<std::string_view> com;
};

/// \brief What readRecording does once it has read the take's files (the fuzz target's entry point): the same
/// checks and errors, the files named as they would be in `folder`.
[[nodiscard]] Recording parseRecording(const RecordingTexts& texts, const std::filesystem::path& folder,
                                       int take = 0);

}  // namespace locoman::mocap

namespace locoman::mocap {

struct BvhConversion;

/// \brief The samples of any supported recording, t from 0: an Xsens YARP-log folder (its take), an `.mvnx` or a
/// `.bvh` file (by extension; `bvh` converts it, the defaults when null). Throws ParseError (unknown kind, no
/// samples, a take other than 0 for a file, or the reader's own errors).
[[nodiscard]] std::vector<HumanSample> readHumanMotion(const std::string& path, int take = 0,
                                                       const BvhConversion* bvh = nullptr);

}  // namespace locoman::mocap
