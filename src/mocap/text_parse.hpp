#pragma once
// Strict whitespace-separated number parsing shared by the mocap readers (no locale, no silent
// garbage).
#include <charconv>
#include <cmath>
#include <string>
#include <string_view>

namespace locoman::mocap::detail {

inline bool isSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

inline bool isBlank(std::string_view s) {
  for (char c : s) {
    if (!isSpace(c)) return false;
  }
  return true;
}

/// What went wrong with one field: its 0-based index and a message with the text found.
struct FieldError {
  int index = 0;
  std::string message;
};

/// Reads whitespace-separated finite numbers from a string view.
class FieldReader {
 public:
  explicit FieldReader(std::string_view s) : s_(s) {}

  /// Number of fields left (does not consume).
  [[nodiscard]] int count() const {
    int n = 0;
    bool in = false;
    for (std::size_t i = pos_; i < s_.size(); ++i) {
      const bool sp = isSpace(s_[i]);
      if (!sp && !in) ++n;
      in = !sp;
    }
    return n;
  }

  /// Next field as a string view (empty at the end).
  std::string_view token() {
    while (pos_ < s_.size() && isSpace(s_[pos_])) ++pos_;
    const std::size_t b = pos_;
    while (pos_ < s_.size() && !isSpace(s_[pos_])) ++pos_;
    ++index_;
    return s_.substr(b, pos_ - b);
  }

  /// Next field as a finite double; false (and err) if absent, not a number or not finite.
  bool next(double& v, FieldError& err) {
    const std::string_view t = token();
    err.index = index_ - 1;
    if (t.empty()) {
      err.message = "expected a number, found the end of the line";
      return false;
    }
    const char* b = t.data();
    const char* e = t.data() + t.size();
    if (*b == '+') ++b;  // from_chars does not take a leading '+'
    const auto r = std::from_chars(b, e, v);
    if (r.ec != std::errc() || r.ptr != e) {
      err.message = "expected a number, found '" + std::string(t) + "'";
      return false;
    }
    if (!std::isfinite(v)) {
      err.message = "expected a finite number, found '" + std::string(t) + "'";
      return false;
    }
    return true;
  }

  [[nodiscard]] bool atEnd() const { return count() == 0; }

 private:
  std::string_view s_;
  std::size_t pos_ = 0;
  int index_ = 0;
};

}  // namespace locoman::mocap::detail
