#include <gtest/gtest.h>

#include "locoman/core/error.hpp"
#include "locoman/core/strings.hpp"

namespace locoman {
namespace {

TEST(ConfigError, FormatsFileLineAndKeyPath) {
  const ConfigError e("robot.yaml", 12, "sole.width", "expected a number, got 'x'");
  EXPECT_STREQ(e.what(), "robot.yaml:12: sole.width: expected a number, got 'x'");
  EXPECT_EQ(e.line(), 12);
  EXPECT_EQ(e.keyPath(), "sole.width");
  EXPECT_STREQ(ConfigError("f.yaml", 0, "", "file does not exist").what(), "f.yaml: file does not exist");
}

TEST(Strings, EditDistanceAndClosest) {
  EXPECT_EQ(editDistance("kitten", "sitting"), 3);
  EXPECT_EQ(editDistance("", "abc"), 3);
  EXPECT_EQ(closestName("l_sol", {"r_sole", "l_sole", "head"}), "l_sole");
  EXPECT_EQ(closestName("x", {}), "");
}

}  // namespace
}  // namespace locoman
