// The stored home posture re-checked from the output: locoman's kinematics and DART's independently.
#include <gtest/gtest.h>

#include "icub_fixture.hpp"
#include "locoman/model/home_posture.hpp"

namespace locoman::model {
namespace {

using testing::icub;

TEST(HomePosture, StoredPostureSatisfiesItsProblem) {
  const auto& robot = icub();
  ASSERT_TRUE(robot.description.home.has_value()) << "run `locoman model home` to create " << robot.description.home_posture_file;
  const auto& m = *robot.model;
  const auto& prob = robot.description.home_problem;
  const Eigen::VectorXd& q = robot.description.home->q;
  EXPECT_LT(homePostureResiduals(m, prob, q).cwiseAbs().maxCoeff(), 1e-7);
  const auto& lim = m.limits();
  for (int j = 0; j < m.nj(); ++j) {
    EXPECT_GE(q[7 + j], lim.lower[j] + prob.limit_margin - 1e-9) << m.jointNames()[j];
    EXPECT_LE(q[7 + j], lim.upper[j] - prob.limit_margin + 1e-9) << m.jointNames()[j];
  }
  // Independent check in DART: CoM height above the soles, flat and parallel soles.
  auto skel = m.impl().skeleton->cloneSkeleton();
  testing::setDartState(m, *skel, q, Eigen::VectorXd::Zero(m.nv()));
  const Eigen::Isometry3d l = skel->getBodyNode("l_sole")->getWorldTransform();
  const Eigen::Isometry3d r = skel->getBodyNode("r_sole")->getWorldTransform();
  EXPECT_NEAR(skel->getCOM().z() - l.translation().z(), prob.com_height, 1e-6);
  EXPECT_NEAR(l.translation().z(), r.translation().z(), 1e-7);
  EXPECT_NEAR((l.translation() - r.translation()).norm(), prob.sole_distance, 1e-6);
  EXPECT_LT((l.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-6);
  EXPECT_LT((r.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-6);
  EXPECT_NEAR(skel->getCOM().x(), 0.5 * (l.translation().x() + r.translation().x()) + prob.com_forward_offset, 1e-6);
  EXPECT_NEAR(skel->getCOM().y(), 0.5 * (l.translation().y() + r.translation().y()), 1e-6);
  // A walking posture: bent knees, arms away from the body.
  EXPECT_LT(q[7 + m.jointIndex("l_knee")], -0.2);
  EXPECT_LT(q[7 + m.jointIndex("r_knee")], -0.2);
  EXPECT_GT(q[7 + m.jointIndex("l_shoulder_roll")], 0.2);
  EXPECT_GT(q[7 + m.jointIndex("r_shoulder_roll")], 0.2);
  EXPECT_FALSE(robot.description.home->provenance.at("command").empty());
}

TEST(HomePosture, SolvingAgainReproducesTheStoredPosture) {
  const auto& robot = icub();
  ASSERT_TRUE(robot.description.home.has_value());
  const auto& m = *robot.model;
  const HomePostureResult res = solveHomePosture(m, robot.description.home_problem);
  ASSERT_TRUE(res.success) << res.status;
  EXPECT_LT(res.max_constraint_violation, 1e-7);
  EXPECT_LT((res.q - robot.description.home->q).cwiseAbs().maxCoeff(), 1e-6)
      << "the stored home posture is stale: run `locoman model home --robot problems/icub/robot.yaml`";
}

TEST(HomePosture, SymmetricProblemGivesASymmetricPosture) {
  const auto& robot = icub();
  const auto& m = *robot.model;
  const Eigen::VectorXd& q = robot.description.home->q;
  // The problem is left-right symmetric; the iCub legs mirror each other (hip roll/yaw and ankle roll axes flip).
  for (const char* j : {"hip_pitch", "knee", "ankle_pitch", "hip_roll", "ankle_roll", "hip_yaw"}) {
    EXPECT_NEAR(q[7 + m.jointIndex(std::string("l_") + j)], q[7 + m.jointIndex(std::string("r_") + j)], 2e-3) << j;
  }
}

}  // namespace
}  // namespace locoman::model
