// The loaded iCub model against the independent numbers of ../shared/data/icub/SUMMARY.md (a separate Python FK
// script on the upstream URDF, cross-checked in DART), and locoman's kinematics against DART's full computation.
#include <gtest/gtest.h>

#include <cmath>

#include "icub_fixture.hpp"

namespace locoman::model {
namespace {

using testing::icub;

constexpr double kSummaryTol = 1e-4;  // SUMMARY.md prints 4 decimals

TEST(IcubModel, CountsAndMass) {
  const auto& m = *icub().model;
  EXPECT_EQ(m.nj(), 32);
  EXPECT_EQ(m.nq(), 39);
  EXPECT_EQ(m.nv(), 38);
  EXPECT_EQ(m.numFrames(), 213);
  EXPECT_EQ(m.tree().parent.size(), 33u);  // base + one segment per revolute joint
  EXPECT_NEAR(m.totalMass(), 33.0617, kSummaryTol);
  // DART's own total: the 174 massless frame links weigh 1e-9 kg each, not DART's default 1 kg.
  EXPECT_NEAR(m.impl().skeleton->getMass(), 33.0617, kSummaryTol);
  EXPECT_EQ(m.baseLink(), "root_link");
}

TEST(IcubModel, GeometryAtZeroMatchesSummary) {
  const auto& m = *icub().model;
  auto data = m.createData();
  data.update(m, m.zeroConfiguration(), Eigen::VectorXd::Zero(m.nv()));
  const Eigen::Vector3d l = data.framePose(m, m.frameId("l_sole")).translation();
  const Eigen::Vector3d r = data.framePose(m, m.frameId("r_sole")).translation();
  EXPECT_NEAR(l.x(), 0.0073, kSummaryTol);
  EXPECT_NEAR(l.y(), -0.0702, kSummaryTol);
  EXPECT_NEAR(l.z(), -0.6194, kSummaryTol);  // root-to-sole height
  EXPECT_NEAR(r.y(), 0.0701, kSummaryTol);
  EXPECT_NEAR((l - r).norm(), 0.1403, kSummaryTol);
  EXPECT_NEAR(data.com().z() - 0.5 * (l.z() + r.z()), 0.5427, kSummaryTol);
  EXPECT_NEAR(data.com().x(), 0.0121, kSummaryTol);
  EXPECT_NEAR(data.com().y(), 0.0000, kSummaryTol);
  const Eigen::Vector3d head = data.framePose(m, m.frameId("head")).translation();
  EXPECT_NEAR(head.z(), 0.2420, kSummaryTol);
  // Sole frames: x forward (root x points backward), z up.
  const Eigen::Matrix3d R = data.framePose(m, m.frameId("l_sole")).linear();
  EXPECT_NEAR(R.col(0).x(), -1.0, 1e-6);
  EXPECT_NEAR(R.col(2).z(), 1.0, 1e-6);
}

TEST(IcubModel, NeutralConfigurationPutsElbowsMidRange) {
  const auto& m = *icub().model;
  const Eigen::VectorXd q = m.neutralConfiguration();
  EXPECT_NEAR(q[7 + m.jointIndex("l_elbow")], 0.5 * (0.2618 + 1.85), 1e-4);
  EXPECT_DOUBLE_EQ(q[7 + m.jointIndex("l_knee")], 0.0);
}

TEST(IcubModel, JointOrderIsTheConfiguredOne) {
  const auto& m = *icub().model;
  EXPECT_EQ(m.jointNames().front(), "torso_pitch");
  // DART's traversal starts with the left leg; the configuration lists the torso first.
  EXPECT_EQ(m.impl().skeleton->getDof(6)->getName(), "l_hip_pitch");
  EXPECT_EQ(m.jointIndex("l_knee"), 23);
  // Moving configuration joint "l_knee" moves the left sole only.
  auto data = m.createData();
  Eigen::VectorXd q = m.zeroConfiguration();
  data.update(m, q, Eigen::VectorXd::Zero(m.nv()));
  const Eigen::Vector3d l0 = data.framePose(m, m.frameId("l_sole")).translation();
  const Eigen::Vector3d r0 = data.framePose(m, m.frameId("r_sole")).translation();
  q[7 + m.jointIndex("l_knee")] = -1.0;
  data.update(m, q, Eigen::VectorXd::Zero(m.nv()));
  EXPECT_GT((data.framePose(m, m.frameId("l_sole")).translation() - l0).norm(), 0.05);
  EXPECT_LT((data.framePose(m, m.frameId("r_sole")).translation() - r0).norm(), 1e-12);
}

TEST(IcubModel, LimitsReadPlaceholdersAsUnlimited) {
  const auto& m = *icub().model;
  const auto& lim = m.limits();
  const int hip = m.jointIndex("l_hip_pitch");
  EXPECT_NEAR(lim.velocity[hip], 5.1, 1e-12);
  EXPECT_NEAR(lim.effort[hip], 55.5, 1e-12);
  EXPECT_NEAR(lim.lower[hip], -0.7854, kSummaryTol);
  EXPECT_NEAR(lim.upper[hip], 2.3387, kSummaryTol);
  const int knee = m.jointIndex("r_knee");
  EXPECT_NEAR(lim.effort[knee], 37.0, 1e-12);
  EXPECT_NEAR(lim.lower[knee], -2.1642, kSummaryTol);
  const int torso = m.jointIndex("torso_pitch");
  EXPECT_TRUE(std::isinf(lim.velocity[torso]));  // URDF placeholder 50000 = no limit given
  EXPECT_TRUE(std::isinf(lim.effort[torso]));
  EXPECT_NEAR(lim.lower[m.jointIndex("l_elbow")], 0.2618, kSummaryTol);
}

TEST(IcubModel, LimitOverridesReplaceUrdfValues) {
  RobotModelSettings s = icub().description.model;
  s.limit_overrides["torso_pitch"] = JointLimitOverride{-0.1, 0.2, 1.5, 30.0};
  s.limit_overrides["l_knee"].velocity = 3.0;
  const RobotModel m(s);
  const int t = m.jointIndex("torso_pitch");
  EXPECT_DOUBLE_EQ(m.limits().lower[t], -0.1);
  EXPECT_DOUBLE_EQ(m.limits().upper[t], 0.2);
  EXPECT_DOUBLE_EQ(m.limits().velocity[t], 1.5);
  EXPECT_DOUBLE_EQ(m.limits().effort[t], 30.0);
  EXPECT_DOUBLE_EQ(m.limits().velocity[m.jointIndex("l_knee")], 3.0);
  EXPECT_DOUBLE_EQ(m.limits().effort[m.jointIndex("l_knee")], 37.0);
}

// Every frame pose, the CoM and the CoM velocity against DART's full computation over all 213 bodies.
TEST(IcubModel, KinematicsShortcutsMatchDartFullComputation) {
  const auto& m = *icub().model;
  auto skel = m.impl().skeleton->cloneSkeleton();
  auto data = m.createData();
  std::mt19937 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    const Eigen::VectorXd v = testing::randomVelocity(m, rng);
    testing::setDartState(m, *skel, q, v);
    data.update(m, q, v);
    for (int f = 0; f < m.numFrames(); ++f) {
      const auto* bn = skel->getBodyNode(m.frameName(f));
      const Eigen::Isometry3d ours = data.framePose(m, f);
      ASSERT_LT((ours.translation() - bn->getWorldTransform().translation()).norm(), 1e-12) << m.frameName(f);
      ASSERT_LT((ours.linear() - bn->getWorldTransform().linear()).norm(), 1e-12) << m.frameName(f);
    }
    // DART's CoM includes the 174 x 1e-9 kg of the frame links: 1e-8-level differences.
    EXPECT_LT((data.com() - skel->getCOM()).norm(), 1e-8);
    EXPECT_LT((data.comVelocity() - skel->getCOMLinearVelocity()).norm(), 1e-7);
  }
}

TEST(IcubModel, FrameJacobiansMatchDart) {
  const auto& m = *icub().model;
  auto skel = m.impl().skeleton->cloneSkeleton();
  auto data = m.createData();
  std::mt19937 rng(11);
  Eigen::MatrixXd J(6, m.nv());
  Eigen::MatrixXd Jc(3, m.nv());
  for (int trial = 0; trial < 10; ++trial) {
    const Eigen::VectorXd q = testing::randomConfiguration(m, rng);
    const Eigen::MatrixXd T = testing::setDartState(m, *skel, q, Eigen::VectorXd::Zero(m.nv()));
    data.update(m, q, Eigen::VectorXd::Zero(m.nv()));
    for (const char* name : {"l_sole", "r_sole", "l_hand_dh_frame", "r_hand_dh_frame", "head", "root_link", "chest"}) {
      data.frameJacobian(m, m.frameId(name), J);
      // DART's full-size world Jacobian: [angular; linear] in world coordinates, DART's generalised velocities.
      const Eigen::MatrixXd Jd = skel->getWorldJacobian(skel->getBodyNode(name));
      Eigen::MatrixXd ref(6, m.nv());
      ref.topRows<3>() = Jd.bottomRows<3>() * T;
      ref.bottomRows<3>() = Jd.topRows<3>() * T;
      EXPECT_LT((J - ref).norm(), 1e-10) << name;
    }
    data.comJacobian(m, Jc);
    const Eigen::MatrixXd Jcd = skel->getCOMLinearJacobian() * T;
    EXPECT_LT((Jc - Jcd).norm(), 1e-7);
  }
}

}  // namespace
}  // namespace locoman::model
