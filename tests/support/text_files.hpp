#pragma once
/// \file
/// \brief Test helpers for configuration-error tests: a file's text and the line a fragment is on.

#include <algorithm>
#include <cstddef>
#include <fstream>
#include <sstream>
#include <string>

namespace locoman::testing {

/// \brief The whole file (empty when it cannot be read).
inline std::string readFile(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// \brief 1-based line of the first occurrence of `fragment` in `text`; -1 when absent.
inline int lineOf(const std::string& text, const std::string& fragment) {
  const auto pos = text.find(fragment);
  if (pos == std::string::npos) return -1;
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
}

}  // namespace locoman::testing
