#pragma once
// Helpers of the mocap tests: an independent, deliberately naive reader of single lines of the data
// files, and a scratch folder.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "test_paths.hpp"

namespace locoman::testing {

inline std::filesystem::path recordingsDir() { return sourcePath("data/xsens_recordings"); }
inline std::filesystem::path mocapDataDir() { return sourcePath("data/mocap"); }

/// Line `line_no` (1-based) of a text file, split at whitespace, as doubles (istream parsing).
inline std::vector<double> numbersOfLine(const std::filesystem::path& file, int line_no) {
  std::ifstream in(file);
  std::string line;
  for (int i = 0; i < line_no; ++i) std::getline(in, line);
  std::istringstream ss(line);
  std::vector<double> v;
  double x;
  while (ss >> x) v.push_back(x);
  return v;
}

/// All lines of a file as numbers.
inline std::vector<std::vector<double>> numbersOfFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::vector<double> v;
    double x;
    while (ss >> x) v.push_back(x);
    if (!v.empty()) rows.push_back(v);
  }
  return rows;
}

/// A fresh scratch folder, removed at destruction.
struct ScratchDir {
  std::filesystem::path path;
  explicit ScratchDir(const std::string& name)
      : path(std::filesystem::temp_directory_path() / (name + "_" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
};

inline void writeText(const std::filesystem::path& file, const std::string& text) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream(file, std::ios::binary) << text;
}

}  // namespace locoman::testing
