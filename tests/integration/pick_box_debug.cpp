#include <gtest/gtest.h>
#include <cstdio>
#include <cstdlib>
#include "locoman/experiment/run.hpp"
#include "test_paths.hpp"
namespace locoman {
TEST(PickBoxDebug, DISABLED_Joints) {
  io::RunConfig c = io::loadRunConfig(locoman::testing::sourcePath(std::getenv("SPEC") ? std::getenv("SPEC") : "problems/icub/pick_box.yaml"));
  if (std::getenv("DUR")) c.duration = std::atof(std::getenv("DUR"));
  experiment::Run run(c);
  const auto& m = *c.robot.model;
  Eigen::VectorXd q(m.nq()), v(m.nv());
  const double t0 = std::getenv("T0") ? std::atof(std::getenv("T0")) : 0.0;
  run.run([&](const experiment::RunSample& s) {
    const int k = static_cast<int>(std::lround(s.loop.walk.t * 100));
    if (s.loop.walk.t < t0 || k % 50 != 0) return;
    run.loop().state(q, v);
    const auto& qd = run.loop().runtime().referenceConfiguration();
    const auto& eff = run.loop().simulator().jointEfforts();
    const auto& lim = run.loop().simulator().effortLimit();
    std::printf("t %.2f mode %s com_z %.3f ref %.3f\n", s.loop.walk.t, control::toString(s.loop.mode), s.loop.walk.com.z(), s.loop.walk.com_ref.z());
    for (int j = 0; j < m.nj(); ++j) {
      const std::string& n = m.jointNames()[j];
      if (n.find("hip") == std::string::npos && n.find("knee") == std::string::npos && n.find("ankle") == std::string::npos) continue;
      std::printf("   %-16s q %+.3f qdes %+.3f lim [%+.3f %+.3f] eff %+.1f/%.0f\n", n.c_str(), q[7 + j], qd[7 + j], m.limits().lower[j], m.limits().upper[j], eff[j], lim[j]);
    }
  });
}
}  // namespace locoman
