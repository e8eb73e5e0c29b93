#include "locoman/qp/qps_reader.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>
#include <unordered_map>
#include <utility>
#include <vector>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "locoman/core/strings.hpp"

namespace locoman::qp {
namespace {

enum class Section {
  kNone,
  kName,
  kRows,
  kColumns,
  kRhs,
  kRanges,
  kBounds,
  kQuadObj,
  kQMatrix,
  kEnd
};

const char* sectionName(Section s) {
  switch (s) {
    case Section::kNone:
      return "(none)";
    case Section::kName:
      return "NAME";
    case Section::kRows:
      return "ROWS";
    case Section::kColumns:
      return "COLUMNS";
    case Section::kRhs:
      return "RHS";
    case Section::kRanges:
      return "RANGES";
    case Section::kBounds:
      return "BOUNDS";
    case Section::kQuadObj:
      return "QUADOBJ";
    case Section::kQMatrix:
      return "QMATRIX";
    case Section::kEnd:
      return "ENDATA";
  }
  return "?";
}

// QSECTION is read like QUADOBJ (the parser keeps the keyword's spelling for messages).
bool sectionFromKeyword(std::string_view keyword, Section& section) {
  static constexpr std::array<std::pair<std::string_view, Section>, 10> kKeywords{{
      {"NAME", Section::kName},
      {"ROWS", Section::kRows},
      {"COLUMNS", Section::kColumns},
      {"RHS", Section::kRhs},
      {"RANGES", Section::kRanges},
      {"BOUNDS", Section::kBounds},
      {"QUADOBJ", Section::kQuadObj},
      {"QSECTION", Section::kQuadObj},
      {"QMATRIX", Section::kQMatrix},
      {"ENDATA", Section::kEnd},
  }};
  for (const auto& [word, s] : kKeywords) {
    if (word == keyword) {
      section = s;
      return true;
    }
  }
  return false;
}

enum class RowType : char { kN = 'N', kE = 'E', kL = 'L', kG = 'G' };

enum class BoundKind { kLo, kUp, kFx, kFr, kMi, kPl, kInteger, kSemiContinuous, kUnknown };

BoundKind boundKind(std::string_view type) {
  if (type == "LO") return BoundKind::kLo;
  if (type == "UP") return BoundKind::kUp;
  if (type == "FX") return BoundKind::kFx;
  if (type == "FR") return BoundKind::kFr;
  if (type == "MI") return BoundKind::kMi;
  if (type == "PL") return BoundKind::kPl;
  if (type == "BV" || type == "LI" || type == "UI") return BoundKind::kInteger;
  if (type == "SC") return BoundKind::kSemiContinuous;
  return BoundKind::kUnknown;
}

bool boundNeedsValue(BoundKind kind) {
  return kind == BoundKind::kLo || kind == BoundKind::kUp || kind == BoundKind::kFx ||
         kind == BoundKind::kInteger || kind == BoundKind::kSemiContinuous;
}

bool isBlank(char ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\f' || ch == '\v'; }

std::string_view trim(std::string_view s) {
  while (!s.empty() && isBlank(s.front())) s.remove_prefix(1);
  while (!s.empty() && isBlank(s.back())) s.remove_suffix(1);
  return s;
}

// Whitespace tokens of a line; returns the count (up to kMaxTokens kept, the count keeps going).
constexpr int kMaxTokens = 8;
int tokenize(std::string_view line, std::array<std::string_view, kMaxTokens>& tokens) {
  int count = 0;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && isBlank(line[i])) ++i;
    if (i >= line.size()) break;
    const std::size_t start = i;
    while (i < line.size() && !isBlank(line[i])) ++i;
    if (count < kMaxTokens) tokens[static_cast<std::size_t>(count)] = line.substr(start, i - start);
    ++count;
  }
  return count;
}

bool looksNumeric(std::string_view token) {
  if (token.empty()) return false;
  const char ch = token.front();
  return (ch >= '0' && ch <= '9') || ch == '-' || ch == '+' || ch == '.';
}

// Fixed MPS fields: columns 2-3, 5-12, 15-22, 25-36, 40-47, 50-61 (1-based, inclusive).
constexpr std::array<std::pair<std::size_t, std::size_t>, 6> kFixedFields{
    {{1, 3}, {4, 12}, {14, 22}, {24, 36}, {39, 47}, {49, 61}}};

// Which of the first 61 columns (0-based) belong to a fixed field.
constexpr std::array<bool, 61> kInsideField = [] {
  std::array<bool, 61> inside{};
  for (const auto& [b, e] : kFixedFields) {
    for (std::size_t col = b; col < e; ++col) inside[col] = true;
  }
  return inside;
}();

// True when every non-blank character of the line lies inside a fixed field (and no tab is used).
bool fitsFixedColumns(std::string_view line) {
  for (std::size_t col = 0; col < line.size(); ++col) {
    const char ch = line[col];
    if (ch == '\t') return false;
    if (isBlank(ch)) continue;
    if (col >= kInsideField.size() || !kInsideField[col]) return false;
  }
  return true;
}

// The six fixed-format fields of a data line, trimmed; empty when absent.
using Fields = std::array<std::string_view, 6>;

Fields fixedFields(std::string_view line) {
  Fields f{};
  for (std::size_t k = 0; k < kFixedFields.size(); ++k) {
    const auto [b, e] = kFixedFields[k];
    if (b < line.size()) f[k] = trim(line.substr(b, std::min(e, line.size()) - b));
  }
  return f;
}

std::string quote(std::string_view s) { return "'" + std::string(s) + "'"; }

struct Row {
  RowType type;
  int index;  // constraint row index, -1 for N rows
  int line;
};

struct Column {
  int line;  // where the column first appears
};

class QpsParser {
 public:
  QpsParser(std::string path, std::string text) : path_(std::move(path)), text_(std::move(text)) {}

  Problem parse() {
    splitLines();
    fixed_ = detectFixedFormat();
    Section section = Section::kNone;
    std::array<int, 10> seen_at{};  // header line of each section, 0 = not seen
    for (std::size_t k = 0; k < lines_.size(); ++k) {
      line_no_ = static_cast<int>(k) + 1;
      const std::string_view line = lines_[k];
      if (trim(line).empty() || line.front() == '*') continue;
      if (!isBlank(line.front())) {
        section = header(line, section, seen_at);
        if (section == Section::kEnd) return finish();
        continue;
      }
      dataLine(line, section);
    }
    line_no_ = static_cast<int>(lines_.size());
    fail("unexpected end of file in section " + std::string(sectionName(section)) +
         ": expected ENDATA (the file is truncated?)");
  }

 private:
  [[noreturn]] void fail(const std::string& message) const {
    throw ParseError(path_, line_no_, message);
  }

  void splitLines() {
    const std::string_view all(text_);
    lines_.reserve(static_cast<std::size_t>(std::count(all.begin(), all.end(), '\n')) + 1);
    std::size_t start = 0;
    while (start < all.size()) {
      std::size_t end = all.find('\n', start);
      if (end == std::string_view::npos) end = all.size();
      std::string_view line = all.substr(start, end - start);
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      lines_.push_back(line);
      start = end + 1;
    }
  }

  // Free format unless some data line does not fit it while every data line fits the fixed columns.
  bool detectFixedFormat() const {
    Section section = Section::kNone;
    bool all_fixed = true;
    bool all_free = true;
    std::array<std::string_view, kMaxTokens> t{};
    for (const std::string_view line : lines_) {
      if (trim(line).empty() || line.front() == '*') continue;
      const int count = tokenize(line, t);
      if (!isBlank(line.front())) {
        if (!sectionFromKeyword(t[0], section)) section = Section::kNone;
        if (section == Section::kEnd) break;  // the main pass ignores what follows ENDATA
        continue;
      }
      all_fixed = all_fixed && fitsFixedColumns(line);
      all_free = all_free && fitsFreeFormat(section, t, count);
    }
    return !all_free && all_fixed;
  }

  static bool fitsFreeFormat(Section section, const std::array<std::string_view, kMaxTokens>& t,
                             int count) {
    switch (section) {
      case Section::kRows:
        return count == 2;
      case Section::kColumns:
        if (count == 3 && t[1] == "'MARKER'") return true;
        return (count == 3 && looksNumeric(t[2])) ||
               (count == 5 && looksNumeric(t[2]) && looksNumeric(t[4]));
      case Section::kRhs:
      case Section::kRanges:
        switch (count) {
          case 2:
            return looksNumeric(t[1]);
          case 3:
            return looksNumeric(t[2]);
          case 4:
            return looksNumeric(t[1]) && looksNumeric(t[3]);
          case 5:
            return looksNumeric(t[2]) && looksNumeric(t[4]);
          default:
            return false;
        }
      case Section::kBounds: {
        if (count < 2 || count > 4) return false;
        const BoundKind kind = boundKind(t[0]);
        if (boundNeedsValue(kind))
          return count >= 3 && looksNumeric(t[static_cast<std::size_t>(count - 1)]);
        return count < 4 || looksNumeric(t[3]);
      }
      case Section::kQuadObj:
      case Section::kQMatrix:
        return count == 3 && looksNumeric(t[2]);
      default:
        return true;  // errors there are reported by the main pass
    }
  }

  Section header(std::string_view line, Section current, std::array<int, 10>& seen_at) {
    std::array<std::string_view, kMaxTokens> t{};
    const int count = tokenize(line, t);
    Section next = Section::kNone;
    if (!sectionFromKeyword(t[0], next)) {
      fail("unknown section " + quote(t[0]) +
           ": expected NAME, ROWS, COLUMNS, RHS, RANGES, BOUNDS, QUADOBJ, QSECTION, QMATRIX or "
           "ENDATA");
    }
    const auto slot = static_cast<std::size_t>(next);
    if (seen_at[slot] != 0) {
      fail("section " + std::string(t[0]) + " appears twice (first at line " +
           std::to_string(seen_at[slot]) + ")");
    }
    if (next == Section::kQuadObj || next == Section::kQMatrix) {
      const auto other = static_cast<std::size_t>(next == Section::kQuadObj ? Section::kQMatrix
                                                                            : Section::kQuadObj);
      if (seen_at[other] != 0) {
        fail("a second quadratic section " + std::string(t[0]) + " (the first at line " +
             std::to_string(seen_at[other]) + ")");
      }
    }
    seen_at[slot] = line_no_;
    if (next == Section::kName) {
      if (current != Section::kNone)
        fail("NAME must be the first section, found it after " + std::string(sectionName(current)));
      name_ = std::string(trim(line.substr(4)));
      return next;
    }
    if (count > 1)
      fail("unexpected text " + quote(t[1]) + " after section name " + std::string(t[0]));
    if (current == Section::kNone)
      fail("expected the NAME section first, found " + std::string(t[0]));
    if (next == Section::kRows) {
      if (current != Section::kName)
        fail("ROWS must follow NAME, found it after " + std::string(sectionName(current)));
      rows_line_ = line_no_;
      return next;
    }
    if (seen_at[static_cast<std::size_t>(Section::kRows)] == 0) {
      fail("section " + std::string(t[0]) + " before ROWS: expected ROWS after NAME");
    }
    if (current == Section::kRows) endRows();
    if (next == Section::kColumns) return next;
    if (seen_at[static_cast<std::size_t>(Section::kColumns)] == 0 && next != Section::kEnd) {
      fail("section " + std::string(t[0]) + " before COLUMNS: expected COLUMNS after ROWS");
    }
    if (next == Section::kQuadObj || next == Section::kQMatrix) quad_keyword_ = std::string(t[0]);
    return next;
  }

  void endRows() {
    if (objective_row_ < 0) {
      line_no_ = rows_line_;
      fail("no objective: ROWS has no N row (expected at least one row of type N)");
    }
  }

  // Splits a data line into the six fixed fields, from columns or from whitespace tokens.
  Fields fields(std::string_view line, Section section) const {
    if (fixed_) return fixedFields(line);
    std::array<std::string_view, kMaxTokens> t{};
    const int count = tokenize(line, t);
    Fields f{};
    auto put = [&](std::size_t first_field) {
      for (int k = 0; k < count; ++k)
        f[first_field + static_cast<std::size_t>(k)] = t[static_cast<std::size_t>(k)];
    };
    auto wrongCount = [&](const char* expected) {
      fail(std::string(sectionName(section)) + ": expected " + expected + ", found " +
           std::to_string(count) + " fields");
    };
    switch (section) {
      case Section::kRows:
        if (count != 2) wrongCount("2 fields (type, name)");
        put(0);
        break;
      case Section::kColumns:
        if (count != 3 && count != 5)
          wrongCount("3 or 5 fields (column, row, value[, row, value])");
        put(1);
        break;
      case Section::kRhs:
      case Section::kRanges:
        if (count < 2 || count > 5) wrongCount("2 to 5 fields ([set,] row, value[, row, value])");
        put(count % 2 == 1 ? 1 : 2);
        break;
      case Section::kBounds: {
        if (count < 2 || count > 4) wrongCount("2 to 4 fields (type, [set,] column[, value])");
        f[0] = t[0];
        if (count == 4) {
          f[1] = t[1];
          f[2] = t[2];
          f[3] = t[3];
        } else if (count == 3 && boundNeedsValue(boundKind(t[0]))) {
          f[2] = t[1];
          f[3] = t[2];
        } else if (count == 3) {
          f[1] = t[1];
          f[2] = t[2];
        } else {
          f[2] = t[1];
        }
        break;
      }
      case Section::kQuadObj:
      case Section::kQMatrix:
        if (count != 3) wrongCount("3 fields (column, column, value)");
        put(1);
        break;
      default:
        break;
    }
    return f;
  }

  void dataLine(std::string_view line, Section section) {
    switch (section) {
      case Section::kNone:
        fail("data line before any section: expected the NAME section first, found " +
             quote(trim(line)));
      case Section::kName:
        fail("data line in the NAME section: expected ROWS, found " + quote(trim(line)));
      case Section::kEnd:
        return;
      default:
        break;
    }
    const Fields f = fields(line, section);
    switch (section) {
      case Section::kRows:
        rowLine(f);
        break;
      case Section::kColumns:
        columnLine(f);
        break;
      case Section::kRhs:
        rhsLine(f);
        break;
      case Section::kRanges:
        rangeLine(f);
        break;
      case Section::kBounds:
        boundLine(f);
        break;
      case Section::kQuadObj:
      case Section::kQMatrix:
        quadLine(f, section == Section::kQMatrix);
        break;
      default:
        break;
    }
  }

  // `what` is a callable giving the context of an error message; it only runs on error.
  template <typename What>
  double number(std::string_view token, const What& what) const {
    if (token.empty()) fail(what() + ": expected a number, found nothing");
    std::array<char, 64> buf{};
    if (token.size() >= buf.size()) fail(what() + ": expected a number, found " + quote(token));
    std::size_t len = 0;
    std::size_t start =
        (token.front() == '+' && token.size() > 1) ? 1 : 0;  // from_chars rejects '+'
    for (std::size_t k = start; k < token.size(); ++k) {
      const char ch = token[k];
      buf[len++] = (ch == 'D' || ch == 'd') ? 'e' : ch;  // Fortran exponent
    }
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(buf.data(), buf.data() + len, value);
    if (ec == std::errc::result_out_of_range && ptr == buf.data() + len) {
      errno = 0;
      value = std::strtod(buf.data(),
                          nullptr);  // overflow gives HUGE_VAL, underflow a tiny or zero value
      if (std::isinf(value)) fail(what() + ": number " + quote(token) + " overflows a double");
      return value;
    }
    if (ec != std::errc() || ptr != buf.data() + len)
      fail(what() + ": expected a number, found " + quote(token));
    if (!std::isfinite(value)) fail(what() + ": expected a finite number, found " + quote(token));
    return value;
  }

  template <typename Map>
  [[noreturn]] void unknownName(const char* kind, std::string_view name, const Map& map,
                                const std::string& where) const {
    std::vector<std::string> candidates;
    candidates.reserve(map.size());
    for (const auto& [key, value] : map) candidates.emplace_back(key);
    std::sort(candidates.begin(),
              candidates.end());  // deterministic suggestion among equally close names
    const std::string closest = closestName(name, candidates);
    fail("unknown " + std::string(kind) + " " + quote(name) + " in " + where +
         (closest.empty() ? std::string() : " (did you mean " + quote(closest) + "?)"));
  }

  // The slot of a row in rows_ (N rows included).
  template <typename Where>
  int rowNamed(std::string_view name, const Where& where) const {
    if (name.empty()) fail(where() + ": expected a row name, found nothing");
    const auto it = row_index_.find(name);
    if (it == row_index_.end()) unknownName("row", name, row_index_, where());
    return it->second;
  }

  template <typename Where>
  int columnNamed(std::string_view name, const Where& where) const {
    if (name.empty()) fail(where() + ": expected a column name, found nothing");
    const auto it = column_index_.find(name);
    if (it == column_index_.end()) unknownName("column", name, column_index_, where());
    return it->second;
  }

  void rowLine(const Fields& f) {
    if (f[0].size() != 1 || std::string_view("NELG").find(f[0].front()) == std::string_view::npos) {
      fail("ROWS: unknown row type " + quote(f[0]) + " (expected N, E, L or G)");
    }
    if (f[1].empty()) fail("ROWS: expected a row name after the type, found nothing");
    const auto type = static_cast<RowType>(f[0].front());
    const auto [it, inserted] = row_index_.emplace(f[1], static_cast<int>(rows_.size()));
    if (!inserted) {
      fail("ROWS: duplicate row name " + quote(f[1]) + " (first at line " +
           std::to_string(rows_[static_cast<std::size_t>(it->second)].line) + ")");
    }
    int index = -1;
    if (type == RowType::kN) {
      if (objective_row_ < 0) objective_row_ = static_cast<int>(rows_.size());
    } else {
      index = m_++;
      row_types_.push_back(type);
    }
    rows_.push_back({type, index, line_no_});
  }

  void columnLine(const Fields& f) {
    if (f[2] == "'MARKER'") fail("COLUMNS: integer variables (MARKER lines) are not supported");
    if (f[1].empty()) fail("COLUMNS: expected a column name, found nothing");
    if (f[1] != current_column_name_) {
      const auto [it, inserted] = column_index_.emplace(f[1], static_cast<int>(columns_.size()));
      if (!inserted) {
        fail("COLUMNS: column " + quote(f[1]) +
             " appears again after other columns (first at line " +
             std::to_string(columns_[static_cast<std::size_t>(it->second)].line) +
             "): expected each column's entries together");
      }
      current_column_name_ = f[1];
      current_column_ = static_cast<int>(columns_.size());
      columns_.push_back({line_no_});
      q_.push_back(0.0);
    }
    if (row_last_column_.size() != rows_.size()) row_last_column_.assign(rows_.size(), -1);
    for (std::size_t pair = 0; pair < 2; ++pair) {
      const std::string_view row_name = f[2 + 2 * pair];
      const std::string_view value_text = f[3 + 2 * pair];
      if (pair == 1 && row_name.empty() && value_text.empty()) break;
      const auto where = [&] { return "COLUMNS (column " + quote(f[1]) + ")"; };
      const int slot = rowNamed(row_name, where);
      const Row& row = rows_[static_cast<std::size_t>(slot)];
      const double value = number(value_text, [&] { return where() + ", row " + quote(row_name); });
      int& last = row_last_column_[static_cast<std::size_t>(slot)];
      if (last == current_column_) {
        fail("COLUMNS: duplicate entry for column " + quote(f[1]) + ", row " + quote(row_name));
      }
      last = current_column_;
      if (slot == objective_row_) {
        q_[static_cast<std::size_t>(current_column_)] = value;
      } else if (row.index >= 0 && value != 0.0) {
        a_triplets_.emplace_back(row.index, current_column_, value);
      }
    }
  }

  // The set name filter of RHS, RANGES and BOUNDS: only the first set is used.
  static bool firstSet(std::string_view set, bool& have, std::string_view& first) {
    if (!have) {
      have = true;
      first = set;
    }
    return set == first;
  }

  void rhsLine(const Fields& f) {
    if (!firstSet(f[1], have_rhs_set_, rhs_set_)) return;
    if (rhs_.empty()) {
      rhs_.assign(static_cast<std::size_t>(m_), 0.0);
      rhs_line_.assign(static_cast<std::size_t>(m_), 0);
    }
    for (std::size_t pair = 0; pair < 2; ++pair) {
      const std::string_view row_name = f[2 + 2 * pair];
      const std::string_view value_text = f[3 + 2 * pair];
      if (pair == 1 && row_name.empty() && value_text.empty()) break;
      const int slot = rowNamed(row_name, [] { return std::string("RHS"); });
      const Row& row = rows_[static_cast<std::size_t>(slot)];
      const double value = number(value_text, [&] { return "RHS, row " + quote(row_name); });
      if (slot == objective_row_) {
        if (objective_rhs_line_ != 0) {
          fail("RHS: duplicate entry for the objective row " + quote(row_name) +
               " (first at line " + std::to_string(objective_rhs_line_) + ")");
        }
        objective_rhs_line_ = line_no_;
        c_ = -value;  // the RHS of the objective row is minus the constant
      } else if (row.index >= 0) {
        int& first = rhs_line_[static_cast<std::size_t>(row.index)];
        if (first != 0) {
          fail("RHS: duplicate entry for row " + quote(row_name) + " (first at line " +
               std::to_string(first) + ")");
        }
        first = line_no_;
        rhs_[static_cast<std::size_t>(row.index)] = value;
      }
    }
  }

  void rangeLine(const Fields& f) {
    if (!firstSet(f[1], have_range_set_, range_set_)) return;
    if (range_line_.empty()) {
      range_.assign(static_cast<std::size_t>(m_), 0.0);
      range_line_.assign(static_cast<std::size_t>(m_), 0);
    }
    for (std::size_t pair = 0; pair < 2; ++pair) {
      const std::string_view row_name = f[2 + 2 * pair];
      const std::string_view value_text = f[3 + 2 * pair];
      if (pair == 1 && row_name.empty() && value_text.empty()) break;
      const Row& row =
          rows_[static_cast<std::size_t>(rowNamed(row_name, [] { return std::string("RANGES"); }))];
      const double value = number(value_text, [&] { return "RANGES, row " + quote(row_name); });
      if (row.index < 0) continue;  // ranges on N rows mean nothing
      int& first = range_line_[static_cast<std::size_t>(row.index)];
      if (first != 0) {
        fail("RANGES: duplicate entry for row " + quote(row_name) + " (first at line " +
             std::to_string(first) + ")");
      }
      first = line_no_;
      range_[static_cast<std::size_t>(row.index)] = value;
    }
  }

  void ensureBounds() {
    if (xl_.size() == columns_.size()) return;
    xl_.assign(columns_.size(), 0.0);
    xu_.assign(columns_.size(), kInf);
    lower_given_.assign(columns_.size(), 0);
  }

  void boundLine(const Fields& f) {
    const BoundKind kind = boundKind(f[0]);
    if (kind == BoundKind::kInteger)
      fail("BOUNDS: integer bounds are not supported (type " + quote(f[0]) + ")");
    if (kind == BoundKind::kSemiContinuous)
      fail("BOUNDS: semi-continuous bounds (SC) are not supported");
    if (kind == BoundKind::kUnknown) {
      fail("BOUNDS: unknown bound type " + quote(f[0]) + " (expected LO, UP, FX, FR, MI or PL)");
    }
    if (!firstSet(f[1], have_bound_set_, bound_set_)) return;
    ensureBounds();
    const auto j =
        static_cast<std::size_t>(columnNamed(f[2], [] { return std::string("BOUNDS"); }));
    const auto what = [&] { return "BOUNDS " + std::string(f[0]) + ", column " + quote(f[2]); };
    switch (kind) {
      case BoundKind::kLo:
        xl_[j] = number(f[3], what);
        lower_given_[j] = 1;
        break;
      case BoundKind::kUp: {
        const double v = number(f[3], what);
        xu_[j] = v;
        if (v < 0.0 && lower_given_[j] == 0) xl_[j] = -kInf;  // classic MPS rule
        break;
      }
      case BoundKind::kFx: {
        const double v = number(f[3], what);
        xl_[j] = v;
        xu_[j] = v;
        lower_given_[j] = 1;
        break;
      }
      case BoundKind::kFr:
        xl_[j] = -kInf;
        xu_[j] = kInf;
        lower_given_[j] = 1;
        break;
      case BoundKind::kMi:
        xl_[j] = -kInf;
        lower_given_[j] = 1;
        break;
      case BoundKind::kPl:
        xu_[j] = kInf;
        break;
      default:
        break;
    }
  }

  void quadLine(const Fields& f, bool full_matrix) {
    const std::string& where = quad_keyword_;
    const auto section = [&] { return where; };
    const int i = columnNamed(f[1], section);
    const int j = columnNamed(f[2], section);
    const double value =
        number(f[3], [&] { return where + ", entry (" + quote(f[1]) + ", " + quote(f[2]) + ")"; });
    const int lo = std::min(i, j);
    const int hi = std::max(i, j);
    const auto n = static_cast<std::uint64_t>(columns_.size());
    // QUADOBJ holds one triangle: (i, j) and (j, i) are the same entry. QMATRIX holds both.
    const std::uint64_t key =
        full_matrix ? static_cast<std::uint64_t>(i) * n + static_cast<std::uint64_t>(j)
                    : static_cast<std::uint64_t>(lo) * n + static_cast<std::uint64_t>(hi);
    const auto [it, inserted] = quad_seen_.emplace(key, line_no_);
    if (!inserted) {
      fail(where + ": duplicate entry (" + quote(f[1]) + ", " + quote(f[2]) + ") (first at line " +
           std::to_string(it->second) + ")" +
           (full_matrix ? "" : "; this section holds one triangle of Q"));
    }
    if (value == 0.0) return;
    const double entry = (full_matrix && i != j) ? 0.5 * value : value;
    p_triplets_.emplace_back(lo, hi, entry);
  }

  Problem finish() {
    Problem p;
    p.name = name_;
    p.n = static_cast<int>(columns_.size());
    p.m = m_;
    p.q = Eigen::Map<const Eigen::VectorXd>(q_.data(), p.n);
    p.c = c_;
    p.A.resize(p.m, p.n);
    p.A.setFromTriplets(a_triplets_.begin(), a_triplets_.end());
    p.A.makeCompressed();
    p.P.resize(p.n, p.n);
    p.P.setFromTriplets(p_triplets_.begin(), p_triplets_.end());
    p.P.prune(0.0);  // QMATRIX halves that cancel
    p.P.makeCompressed();
    p.l.resize(p.m);
    p.u.resize(p.m);
    for (int i = 0; i < p.m; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const double b = rhs_.empty() ? 0.0 : rhs_[k];
      const bool ranged = !range_line_.empty() && range_line_[k] != 0;
      const double r = ranged ? range_[k] : 0.0;
      switch (row_types_[k]) {
        case RowType::kE:
          p.l[i] = r < 0.0 ? b - std::abs(r) : b;
          p.u[i] = r > 0.0 ? b + std::abs(r) : b;
          break;
        case RowType::kL:
          p.l[i] = ranged ? b - std::abs(r) : -kInf;
          p.u[i] = b;
          break;
        case RowType::kG:
          p.l[i] = b;
          p.u[i] = ranged ? b + std::abs(r) : kInf;
          break;
        case RowType::kN:
          break;
      }
    }
    ensureBounds();
    p.xl = Eigen::Map<const Eigen::VectorXd>(xl_.data(), p.n);
    p.xu = Eigen::Map<const Eigen::VectorXd>(xu_.data(), p.n);
    return p;
  }

  std::string path_;
  std::string text_;
  std::vector<std::string_view> lines_;
  bool fixed_ = false;
  int line_no_ = 0;

  std::string name_;
  std::string quad_keyword_;
  int rows_line_ = 0;
  std::vector<Row> rows_;  // every row of ROWS, N rows included
  std::unordered_map<std::string_view, int> row_index_;
  std::vector<RowType> row_types_;  // constraint rows only
  int objective_row_ = -1;
  int m_ = 0;

  std::vector<Column> columns_;
  std::unordered_map<std::string_view, int> column_index_;
  std::string_view current_column_name_;
  int current_column_ = -1;
  std::vector<int>
      row_last_column_;  // per row of rows_: the last column with an entry there (duplicates)
  std::vector<double> q_;
  std::vector<Eigen::Triplet<double, int>> a_triplets_;

  bool have_rhs_set_ = false;
  std::string_view rhs_set_;
  std::vector<double> rhs_;
  std::vector<int> rhs_line_;
  double c_ = 0.0;
  int objective_rhs_line_ = 0;

  bool have_range_set_ = false;
  std::string_view range_set_;
  std::vector<double> range_;
  std::vector<int> range_line_;

  bool have_bound_set_ = false;
  std::string_view bound_set_;
  std::vector<double> xl_;
  std::vector<double> xu_;
  std::vector<char> lower_given_;

  std::unordered_map<std::uint64_t, int> quad_seen_;
  std::vector<Eigen::Triplet<double, int>> p_triplets_;
};

}  // namespace

Problem readQps(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec))
    throw ParseError(path, 0, "cannot read QPS file: the file does not exist");
  if (std::filesystem::is_directory(path, ec))
    throw ParseError(path, 0, "cannot read QPS file: it is a directory");
  checkFileSize(path, kMaxQpsBytes, "the QPS file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ParseError(path, 0, std::string("cannot open QPS file: ") + std::strerror(errno));
  const auto size = std::filesystem::file_size(path, ec);
  if (ec) throw ParseError(path, 0, "cannot read QPS file: " + ec.message());
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  if (in.bad() || in.gcount() != static_cast<std::streamsize>(size)) {
    throw ParseError(path, 0, "error while reading the QPS file");
  }
  return parseQps(std::move(text), path);
}

Problem parseQps(std::string text, const std::string& path) {
  QpsParser parser(path, std::move(text));
  return parser.parse();
}

}  // namespace locoman::qp
