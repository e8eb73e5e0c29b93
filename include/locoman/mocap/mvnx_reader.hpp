#pragma once
/// \file
/// \brief Reader of Xsens MVNX files (XML, versions 3 and 4): per frame the 23 segment orientations
/// and positions, the 22 joint angles, the centre of mass and the foot contacts, where the file has
/// them.

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "locoman/mocap/human_motion.hpp"

namespace locoman::mocap {

/// \brief An MVNX file, mapped to the MVN segment and joint order of human_motion.hpp.
struct MvnxFile {
  int version = 0;          ///< the mvnx element's version attribute (3 or 4)
  std::string mvn_version;  ///< the mvn element's version ("4.2.4", "2019.0.0")
  double frame_rate = 0.0;  ///< Hz, the subject's frameRate
  std::string
      configuration;  ///< the subject's configuration ("FullBody", "UpperBody"; may be empty)
  /// Normal frames (type="normal") in file order: t = time attribute (ms since the start) / 1000,
  /// so t starts at the first frame's time (0 in both sample files). Orientation (w x y z,
  /// normalised), position (m), jointAngle (degrees in the file, rad here; the ZXY jointAngle
  /// element, not jointAngleXZY), centerOfMass (m) and footContacts (v4 only: left = heel or toe of
  /// the left foot, likewise right) where present.
  std::vector<HumanSample> frames;
  std::vector<int> frame_index;        ///< the index attribute of each normal frame
  std::vector<std::int64_t> frame_ms;  ///< the ms attribute (wall clock, ms) of each normal frame
  /// Reference frames (type "identity", "tpose", "tpose-isb", "npose"): orientations and positions
  /// only.
  std::vector<std::string> reference_types;
  std::vector<HumanSample> reference_frames;
  std::vector<std::string> foot_contact_labels;  ///< v4 footContactDefinition labels, in file order
};

/// \brief Reads an MVNX file.
///
/// Segments and joints are matched by label (v3's jRightC7Shoulder / jLeftC7Shoulder are MVN's
/// jRightT4Shoulder / jLeftT4Shoulder); a file without exactly the 23 MVN segments and 22 joints is
/// an error. \throws ParseError (file, line, what was expected, what was found) on XML errors, a
/// missing element or attribute, a value list of the wrong length, a non-numeric or non-finite
/// value, or a zero quaternion.
[[nodiscard]] MvnxFile readMvnx(const std::filesystem::path& file);

/// \brief Parses an MVNX document held in memory (readMvnx after its size check; the fuzz target's entry point).
/// `file` names the source in the errors.
[[nodiscard]] MvnxFile parseMvnx(std::string_view text, const std::string& file);

}  // namespace locoman::mocap
