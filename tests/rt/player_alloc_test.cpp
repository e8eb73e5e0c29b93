// TrajectoryPlayer::start(), step() and sample() allocate nothing after load() (malloc interposed and counted),
// through the ramp-in, the whole trajectory with its alignment, and past its end.
#include <gtest/gtest.h>

#include <cmath>

#include "alloc_counter.hpp"
#include "locoman/trajectory/player.hpp"
#include "test_paths.hpp"

namespace locoman::trajectory {
namespace {

TEST(RealTime, PlayerStepDoesNotAllocate) {
  if (!testing::allocationCountingAvailable()) GTEST_SKIP() << "malloc counting unavailable under ASan";
  for (const char* motion : {"foot_spread_left", "sit_to_stand"}) {
    TrajectoryPlayer player;
    PlayerSettings s;
    s.dt = 0.01;
    player.load(std::string(LOCOMAN_SOURCE_DIR) + "/trajectories/icub/" + motion, s);
    Reference out = player.makeReference();
    RampIn ramp;
    ramp.q = player.trajectory().q.col(0);
    ramp.q[10] += 0.1;
    ramp.com = player.trajectory().com.col(0);
    ramp.world_T_left.translation() << 0.3, 0.5, 0.0105;
    ramp.world_T_right.translation() << 0.3, 0.36, 0.0105;
    ramp.duration = 1.0;
    ramp.align = true;
    double sink = 0.0;
    std::size_t allocations = 0;
    {
      testing::ScopedAllocationCount count;
      const bool ok = player.start(ramp);
      for (int tick = 0; tick < 600; ++tick) {
        const Reference& r = player.step();
        sink += r.q[7] + r.com.x() + r.world_T_sole[0].translation().y() + r.forces[2] + (r.contact[1] ? 1.0 : 0.0);
      }
      player.sample(2.345, out);
      sink += out.v[0] + (ok ? 0.0 : 1.0);
      allocations = count.count();
    }
    EXPECT_EQ(allocations, 0u) << motion;
    EXPECT_TRUE(std::isfinite(sink));
  }
}

}  // namespace
}  // namespace locoman::trajectory
