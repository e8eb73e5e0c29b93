// Joint-map expressions: parsing, errors with a close name, evaluation.
#include <gtest/gtest.h>

#include "locoman/retarget/joint_map.hpp"

namespace locoman::retarget {
namespace {

TEST(JointMap, ParsesSignedSumsWithStreamIndices) {
  std::vector<JointTerm> t;
  std::string err;
  ASSERT_TRUE(parseJointExpression("+jL4L3.z +jL1T12.z  -jT9T8.x", t, err)) << err;
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t[0].streamIndex(), 5);   // jL4L3 is joint 1: 3 + 2
  EXPECT_EQ(t[1].streamIndex(), 8);   // jL1T12 is joint 2
  EXPECT_EQ(t[2].streamIndex(), 9);   // jT9T8 is joint 3, x
  EXPECT_EQ(t[2].sign, -1.0);
  EXPECT_EQ(toExpression(t), "+jL4L3.z +jL1T12.z -jT9T8.x");
  ASSERT_TRUE(parseJointExpression("jRightKnee.z", t, err));  // no sign: +
  EXPECT_EQ(t[0].sign, 1.0);
  EXPECT_EQ(t[0].streamIndex(), 47);
  EXPECT_EQ(humanJointIndex("jLeftBallFoot"), 21);
  EXPECT_EQ(humanJointIndex("LeftBallFoot"), -1);
}

TEST(JointMap, ErrorsSayWhatAndSuggestANearName) {
  std::vector<JointTerm> t;
  std::string err;
  EXPECT_FALSE(parseJointExpression("+jL4L4.z", t, err));
  EXPECT_NE(err.find("unknown MVN joint 'jL4L4'; did you mean 'jL4L3'?"), std::string::npos) << err;
  EXPECT_FALSE(parseJointExpression("+jL4L3.z -jRightKnee.w", t, err));
  EXPECT_NE(err.find("term 2 '-jRightKnee.w'"), std::string::npos) << err;
  EXPECT_NE(err.find("x, y or z"), std::string::npos) << err;
  EXPECT_FALSE(parseJointExpression("+jL4L3", t, err));
  EXPECT_NE(err.find("expected [+|-]<MVN joint>.<x|y|z>"), std::string::npos) << err;
  EXPECT_FALSE(parseJointExpression("   ", t, err));
  EXPECT_NE(err.find("empty expression"), std::string::npos) << err;
  EXPECT_FALSE(parseJointExpression("+-jL4L3.z", t, err));
  EXPECT_FALSE(parseJointExpression("+", t, err));
}

TEST(JointMap, EvaluatesTheSignedSum) {
  mocap::HumanSample s;
  s.has_joint_angles = true;
  for (int j = 0; j < mocap::kNumJoints; ++j) {
    s.joint_angles[static_cast<size_t>(j)] = Eigen::Vector3d(0.01 * j, 0.1 + 0.01 * j, 0.2 + 0.01 * j);
  }
  std::vector<JointTerm> t;
  std::string err;
  ASSERT_TRUE(parseJointExpression("-jL5S1.y -jL4L3.y -jL1T12.y -jT9T8.y", t, err));
  EXPECT_NEAR(evaluate(t, s), -(0.10 + 0.11 + 0.12 + 0.13), 1e-15);
}

}  // namespace
}  // namespace locoman::retarget
