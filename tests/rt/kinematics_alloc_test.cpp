// The per-tick kinematics update allocates nothing after setup (malloc interposed and counted).
#include <gtest/gtest.h>

#include "alloc_counter.hpp"
#include "locoman/io/robot_config.hpp"
#include "test_paths.hpp"

namespace locoman::model {
namespace {

TEST(RealTime, KinematicsUpdateAndJacobiansDoNotAllocate) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  const auto robot = io::loadRobot(testing::icubRobotYaml());
  const auto& m = *robot.model;
  auto data = m.createData();
  Eigen::VectorXd q = robot.description.home->q;
  Eigen::VectorXd v = Eigen::VectorXd::Constant(m.nv(), 0.1);
  Eigen::MatrixXd J(6, m.nv()), Jc(3, m.nv());
  const FrameId frames[] = {m.frameId("l_sole"), m.frameId("r_sole"), m.frameId("l_hand_dh_frame"),
                            m.frameId("r_hand_dh_frame"), m.frameId("head")};
  double sink = 0.0;
  std::size_t allocations = 0;
  {
    testing::ScopedAllocationCount count;
    for (int tick = 0; tick < 100; ++tick) {
      q[7] += 1e-3;
      data.update(m, q, v);
      data.comJacobian(m, Jc);
      for (FrameId f : frames) {
        data.frameJacobian(m, f, J);
        sink += J(0, 0) + data.framePose(m, f).translation().x();
      }
      sink += data.com().x() + data.comVelocity().y();
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(RealTime, TheCounterSeesAllocations) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  std::size_t n = 0;
  {
    testing::ScopedAllocationCount count;
    Eigen::VectorXd v(1000);  // one heap allocation
    v.setZero();
    std::vector<int> w(10);
    n = count.count();
    EXPECT_EQ(v.sum(), 0.0);
  }
  EXPECT_GE(n, 2u);
}

}  // namespace
}  // namespace locoman::model
