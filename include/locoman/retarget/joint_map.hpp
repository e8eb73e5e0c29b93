#pragma once
/// \file
/// \brief The map from robot joints to signed sums of human (MVN) joint-angle components, e.g.
/// `torso_pitch: "+jL4L3.z +jL1T12.z +jT9T8.z"`. Components: x = abduction / lateral bending, y = axial
/// rotation, z = flexion (MVN's Euler components). In the 66-vector of the MVN stream, index = 3 joint + c with
/// c = 0 (x), 1 (y), 2 (z).

#include <string>
#include <string_view>
#include <vector>

#include "locoman/mocap/human_motion.hpp"

namespace locoman::retarget {

/// \brief sign * (human joint `joint`, component `component`).
struct JointTerm {
  int joint = 0;      ///< MVN joint, 0..mocap::kNumJoints - 1
  int component = 0;  ///< 0 x, 1 y, 2 z
  double sign = 1.0;  ///< +1 or -1
  /// \brief Index in the 66-vector of the MVN stream.
  [[nodiscard]] int streamIndex() const noexcept { return 3 * joint + component; }
};

/// \brief One robot joint and the human components it sums.
struct JointMapEntry {
  std::string robot_joint;
  std::vector<JointTerm> terms;
};

/// \brief Entries in any order; robot joints without an entry keep the home posture.
struct JointMap {
  std::vector<JointMapEntry> entries;
};

/// \brief Index of an MVN joint name ("jL5S1", ...), -1 if unknown.
[[nodiscard]] int humanJointIndex(std::string_view name) noexcept;
/// \brief The MVN joint names, for "did you mean" messages.
[[nodiscard]] std::vector<std::string> humanJointNames();

/// \brief Parses "+jL4L3.z -jL1T12.x jT9T8.z" (a missing sign means +). Returns false with a message
/// (what, where in the expression, expected, and a close human joint name) for anything else; an empty
/// expression is an error.
[[nodiscard]] bool parseJointExpression(std::string_view expression, std::vector<JointTerm>& terms,
                                        std::string& error);

/// \brief The expression of a list of terms, in the parse format.
[[nodiscard]] std::string toExpression(const std::vector<JointTerm>& terms);

/// \brief sum of sign * angle (rad) over the terms.
[[nodiscard]] inline double evaluate(const std::vector<JointTerm>& terms, const mocap::HumanSample& sample) noexcept {
  double v = 0.0;
  for (const JointTerm& t : terms) v += t.sign * sample.joint_angles[static_cast<size_t>(t.joint)][t.component];
  return v;
}

}  // namespace locoman::retarget
