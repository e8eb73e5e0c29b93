#include "locoman/retarget/joint_map.hpp"

#include <cctype>

#include "locoman/core/strings.hpp"

namespace locoman::retarget {

int humanJointIndex(std::string_view name) noexcept {
  for (size_t i = 0; i < mocap::kJointNames.size(); ++i) {
    if (mocap::kJointNames[i] == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<std::string> humanJointNames() {
  return {mocap::kJointNames.begin(), mocap::kJointNames.end()};
}

bool parseJointExpression(std::string_view expression, std::vector<JointTerm>& terms, std::string& error) {
  terms.clear();
  size_t i = 0;
  const size_t n = expression.size();
  auto space = [&](size_t k) { return std::isspace(static_cast<unsigned char>(expression[k])) != 0; };
  while (true) {
    while (i < n && space(i)) ++i;
    if (i >= n) break;
    const size_t start = i;
    while (i < n && !space(i)) ++i;
    std::string_view token = expression.substr(start, i - start);
    const std::string where = "term " + std::to_string(terms.size() + 1) + " '" + std::string(token) + "'";
    JointTerm t;
    if (token.front() == '+' || token.front() == '-') {
      t.sign = token.front() == '-' ? -1.0 : 1.0;
      token.remove_prefix(1);
    }
    const size_t dot = token.rfind('.');
    if (token.empty() || dot == std::string_view::npos || dot + 2 != token.size()) {
      error = where + ": expected [+|-]<MVN joint>.<x|y|z>, e.g. '+jL4L3.z'";
      return false;
    }
    const std::string_view name = token.substr(0, dot);
    const char c = token.back();
    if (c != 'x' && c != 'y' && c != 'z') {
      error = where + ": expected the component x, y or z after the '.', got '" + std::string(1, c) + "'";
      return false;
    }
    t.component = c - 'x';
    t.joint = humanJointIndex(name);
    if (t.joint < 0) {
      error = where + ": unknown MVN joint '" + std::string(name) + "'; did you mean '" +
              closestName(name, humanJointNames()) + "'?";
      return false;
    }
    terms.push_back(t);
  }
  if (terms.empty()) {
    error = "empty expression: expected at least one term [+|-]<MVN joint>.<x|y|z>";
    return false;
  }
  return true;
}

std::string toExpression(const std::vector<JointTerm>& terms) {
  std::string out;
  for (const JointTerm& t : terms) {
    if (!out.empty()) out += ' ';
    out += t.sign < 0.0 ? '-' : '+';
    out += mocap::kJointNames[static_cast<size_t>(t.joint)];
    out += '.';
    out += static_cast<char>('x' + t.component);
  }
  return out;
}

}  // namespace locoman::retarget
