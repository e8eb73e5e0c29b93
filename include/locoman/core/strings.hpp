#pragma once
/// \file
/// \brief Small string helpers for error messages.
#include <string>
#include <string_view>
#include <vector>

namespace locoman {

/// \brief Levenshtein distance between two strings.
[[nodiscard]] int editDistance(std::string_view a, std::string_view b);
/// \brief The candidate closest to `name` by edit distance ("" when there are no candidates).
[[nodiscard]] std::string closestName(std::string_view name, const std::vector<std::string>& candidates);

}  // namespace locoman
