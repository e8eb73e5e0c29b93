// The gait's velocity-command CSVs (declared in locoman/io/gait_config.hpp). A file of its own, depending only on
// the gait module's CommandSchedule, so that the fuzz target links it without the rest of io (DART, Ceres).
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "locoman/core/error.hpp"
#include "locoman/core/file_limits.hpp"
#include "locoman/io/gait_config.hpp"
#include "io/commands.hpp"

namespace locoman::io {

gait::CommandSchedule readCommands(const std::string& path) {
  checkFileSize(path, kMaxTableBytes, "the command file");
  std::ifstream file(path);
  if (!file) throw ParseError(path, 0, "cannot open the command file");
  return parseCommands(file, path);
}

gait::CommandSchedule parseCommands(std::istream& f, const std::string& path) {
  std::string line;
  if (!std::getline(f, line)) throw ParseError(path, 1, "empty file; expected the header 't,vx,vy,omega'");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line != "t,vx,vy,omega") throw ParseError(path, 1, "expected the header 't,vx,vy,omega', got '" + line + "'");
  std::vector<gait::VelocityCommand> out;
  int n = 1;
  while (std::getline(f, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    double v[4];
    std::stringstream ss(line);
    std::string cell;
    int k = 0;
    while (std::getline(ss, cell, ',')) {
      if (k >= 4) throw ParseError(path, n, "expected 4 values (t,vx,vy,omega), got more: '" + line + "'");
      char* end = nullptr;
      v[k] = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end == cell.c_str() || *end != '\0') {
        throw ParseError(path, n, "column " + std::to_string(k + 1) + ": expected a number, got '" + cell + "'");
      }
      if (!std::isfinite(v[k])) throw ParseError(path, n, "column " + std::to_string(k + 1) + ": not finite: '" + cell + "'");
      ++k;
    }
    if (k != 4) throw ParseError(path, n, "expected 4 values (t,vx,vy,omega), got " + std::to_string(k));
    if (out.empty() && v[0] != 0.0) throw ParseError(path, n, "the first command must start at t = 0, got " + std::to_string(v[0]));
    if (!out.empty() && !(v[0] > out.back().t)) {
      throw ParseError(path, n, "t must increase strictly: " + std::to_string(v[0]) + " after " + std::to_string(out.back().t));
    }
    out.push_back({v[0], v[1], v[2], v[3]});
  }
  if (out.empty()) throw ParseError(path, n, "no command rows");
  return gait::CommandSchedule(std::move(out));
}

}  // namespace locoman::io
