#pragma once
/// \file
/// \brief The source and build trees of the test run. For the tests the paths are compiled into one file of
/// locoman_testing (test_paths.cpp), not into every test's command line: a -D with the clone's path made every test
/// object miss ccache in another clone or worktree (CCACHE_BASEDIR rewrites include paths, not macro values).
/// Targets that define LOCOMAN_SOURCE_DIR and LOCOMAN_BINARY_DIR themselves (the benchmarks) get them inline.
#include <string>

namespace locoman::testing {
#if defined(LOCOMAN_SOURCE_DIR) && defined(LOCOMAN_BINARY_DIR)
[[nodiscard]] inline const char* sourceDir() noexcept { return LOCOMAN_SOURCE_DIR; }
[[nodiscard]] inline const char* binaryDir() noexcept { return LOCOMAN_BINARY_DIR; }
#else
[[nodiscard]] const char* sourceDir() noexcept;
[[nodiscard]] const char* binaryDir() noexcept;
// The names the tests used when the paths were compile definitions.
#define LOCOMAN_SOURCE_DIR (::locoman::testing::sourceDir())
#define LOCOMAN_BINARY_DIR (::locoman::testing::binaryDir())
#endif
inline std::string sourcePath(const std::string& relative) { return std::string(sourceDir()) + "/" + relative; }
inline std::string binaryPath(const std::string& relative) { return std::string(binaryDir()) + "/" + relative; }
inline std::string icubRobotYaml() { return sourcePath("problems/icub/robot.yaml"); }
}  // namespace locoman::testing
