#include "wbc/tasks/task_support.hpp"

#include <algorithm>
#include <stdexcept>

#include "locoman/core/strings.hpp"

namespace locoman::wbc::detail {

model::FrameId resolveFrame(const model::RobotModel& model, const std::string& name, const std::string& what) {
  if (model.hasFrame(name)) return model.frameId(name);
  std::vector<std::string> names;
  for (int f = 0; f < model.numFrames(); ++f) names.push_back(model.frameName(f));
  const std::string close = closestName(name, names);
  throw std::invalid_argument(what + ": unknown frame '" + name + "'" +
                              (close.empty() ? std::string() : " (did you mean '" + close + "'?)"));
}

std::vector<int> chainJoints(const model::RobotModel& model, model::FrameId frame) {
  const auto& tree = model.tree();
  std::vector<int> joints;
  for (int s = tree.frame_segment[frame]; s > 0; s = tree.parent[s]) joints.push_back(tree.joint[s]);
  std::sort(joints.begin(), joints.end());
  return joints;
}

std::vector<int> patternColumns(std::initializer_list<int> base, const std::vector<int>& joints) {
  std::vector<int> columns(base);
  for (const int j : joints) columns.push_back(6 + j);
  std::sort(columns.begin(), columns.end());
  columns.erase(std::unique(columns.begin(), columns.end()), columns.end());
  return columns;
}

}  // namespace locoman::wbc::detail
