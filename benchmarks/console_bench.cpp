// The control loop's tick with the web console and two connected clients against without it, in the same run:
// the closed loop of the paper's experiment (problems/icub/pick_box.yaml, standing; the control half and the physics
// half of each tick, i.e. what the loop's thread does), in alternating blocks of ticks without a console and with a
// console (server thread, two clients reading every frame) whose publish runs in the tick (state, forward kinematics
// of the links, footsteps, switch log, the boxes, the handover). Reported: median / p99 per tick (wall and the
// thread's CPU time) of each, and the ratio of the medians (goal: within 5 %).
#include <benchmark/benchmark.h>

#include <atomic>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bench_stats.hpp"
#include "locoman/console/console.hpp"
#include "locoman/experiment/run_config.hpp"
#include "locoman/sim/loop.hpp"
#include "ws_client.hpp"

namespace locoman {
namespace {

void BM_ConsoleTick(benchmark::State& state) {
  const io::RunConfig config = io::loadRunConfig(std::string(LOCOMAN_SOURCE_DIR) + "/problems/icub/pick_box.yaml");
  const model::RobotModel& model = *config.robot.model;
  console::SceneOptions scene;
  scene.command = "console_bench";
  scene.frames = config.runtime.robot.frames;
  scene.sole = config.runtime.robot.sole;
  scene.objects = &config.loop.sim.objects;
  scene.accepts_events = true;
  const int blocks = static_cast<int>(state.range(0)), per_block = 150;
  for (auto _ : state) {
    sim::ClosedLoop loop(model, config.runtime, config.loop);
    control::OperatorInput in;
    std::vector<Eigen::Isometry3d> objects(config.loop.sim.objects.size());
    bench::LatencyRecorder without, with;
    std::uint64_t frames = 0, received[2] = {0, 0};
    for (int b = 0; b < 2 * blocks; ++b) {
      const bool on = b % 2 == 1;
      std::unique_ptr<console::Console> web;
      std::atomic<bool> stop{false};
      std::vector<std::thread> clients;
      if (on) {
        console::ServerSettings ss;
        ss.port = 0;
        web = std::make_unique<console::Console>(model, scene, ss);
        for (int c = 0; c < 2; ++c) {
          clients.emplace_back([&, c, port = web->server().port()] {
            testing::WsClient client(port);
            while (!stop) {
              if (client.read(100)) ++received[c];
            }
          });
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // both connected
      }
      for (int k = 0; k < per_block; ++k) {
        bench::LatencyRecorder& rec = on ? with : without;
        rec.start();
        in.clearEvents();
        if (on) web->inbox().drainInto(in);
        loop.tick(in, nullptr);
        if (on) {
          for (std::size_t i = 0; i < objects.size(); ++i) objects[i] = loop.simulator().objectPose(static_cast<int>(i));
          web->publisher().publishClosedLoop(loop, in, objects.data(), static_cast<int>(objects.size()));
        }
        rec.stop();
      }
      if (on) {
        stop = true;
        for (auto& t : clients) t.join();
        frames += web->server().statistics().frames;
      }
    }
    const double wall_ratio = with.median() / without.median();
    without.report(state, "without_");  // sorts the samples: the medians are taken above
    with.report(state, "with_");
    state.counters["ratio_with_to_without"] = wall_ratio;
    state.counters["cpu_ratio_with_to_without"] = state.counters["with_cpu_median_us"] / state.counters["without_cpu_median_us"];
    state.counters["frames"] = static_cast<double>(frames);
    state.counters["client0_received"] = static_cast<double>(received[0]);
    state.counters["client1_received"] = static_cast<double>(received[1]);
  }
}
BENCHMARK(BM_ConsoleTick)->Arg(10)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
}  // namespace locoman

BENCHMARK_MAIN();
