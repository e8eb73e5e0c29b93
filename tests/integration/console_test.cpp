// The web console's server and its control-loop side, on the paper's experiment configuration
// (problems/icub/pick_box.yaml) in DART: the snapshot is filled and handed over without allocating, its link poses
// are the simulator's (DART's own kinematics), its support polygon holds the soles' corners; the server streams
// every frame to a reading client while a client that never reads is held to its bounded queue (and, the control
// case, an unbounded queue grows with it); the page's events are validated and reach the runtime through the same
// OperatorInput as a gamepad's. The clients (tests/support/ws_client.hpp) are plain sockets, not Beast.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "alloc_counter.hpp"
#include "locoman/console/console.hpp"
#include "locoman/core/error.hpp"
#include "locoman/experiment/run_config.hpp"
#include "locoman/gait/gait_generator.hpp"
#include "locoman/sim/loop.hpp"
#include "test_paths.hpp"
#include "ws_client.hpp"

namespace locoman::console {
namespace {

using locoman::testing::WsClient;

const io::RunConfig& config() {
  static const io::RunConfig c = io::loadRunConfig(locoman::testing::sourcePath("problems/icub/pick_box.yaml"));
  return c;
}

SceneOptions sceneOptions(bool accepts_events) {
  const io::RunConfig& c = config();
  SceneOptions o;
  o.command = "console_test";
  o.frames = c.runtime.robot.frames;
  o.sole = c.runtime.robot.sole;
  o.objects = &c.loop.sim.objects;
  if (c.runtime.playback) {
    for (const auto& p : c.runtime.playback->primitives) o.primitives.push_back(p.name);
  }
  o.accepts_events = accepts_events;
  o.events_refused_reason = "no runtime in this test";
  return o;
}

double polygonArea(const Snapshot& s) {
  double a = 0.0;
  for (int i = 0; i < s.polygon_n; ++i) {
    const int j = (i + 1) % s.polygon_n;
    a += s.polygon[i][0] * s.polygon[j][1] - s.polygon[j][0] * s.polygon[i][1];
  }
  return 0.5 * a;
}

// Signed distance of p to the edges of a counter-clockwise convex polygon (positive inside).
double insideMargin(const Snapshot& s, const Eigen::Vector2d& p) {
  double m = 1e9;
  for (int i = 0; i < s.polygon_n; ++i) {
    const int j = (i + 1) % s.polygon_n;
    const Eigen::Vector2d a(s.polygon[i][0], s.polygon[i][1]), b(s.polygon[j][0], s.polygon[j][1]);
    const Eigen::Vector2d e = (b - a).normalized();
    m = std::min(m, e.x() * (p.y() - a.y()) - e.y() * (p.x() - a.x()));
  }
  return m;
}

TEST(Console, SceneHasEveryVisualShapeOfTheUrdf) {
  const model::RobotModel& model = *config().robot.model;
  const SceneInfo scene = buildScene(model, sceneOptions(true));
  // Independent count: the URDF's <visual> elements, counted in its text.
  std::ifstream f(model.urdfPath());
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  int visuals = 0;
  for (std::size_t at = text.find("<visual"); at != std::string::npos; at = text.find("<visual", at + 1)) ++visuals;
  const auto j = nlohmann::json::parse(scene.json);
  EXPECT_EQ(static_cast<int>(j["shapes"].size()), visuals);
  EXPECT_GT(visuals, 20);
  EXPECT_EQ(j["joints"].size(), static_cast<std::size_t>(model.nj()));
  EXPECT_EQ(j["objects"].size(), config().loop.sim.objects.size());
  ASSERT_GE(j["head_link"].get<int>(), 0);
  EXPECT_EQ(j["links"][j["head_link"].get<int>()], config().runtime.robot.frames.head);
}

TEST(Console, PublishIsAllocationFreeAndMatchesDart) {
  const io::RunConfig& c = config();
  const model::RobotModel& model = *c.robot.model;
  sim::ClosedLoop loop(model, c.runtime, c.loop);
  const SceneInfo scene = buildScene(model, sceneOptions(true));
  auto slot = std::make_unique<SnapshotSlot>();
  Publisher pub(model, scene, *slot);
  Eigen::VectorXd q(model.nq()), v(model.nv());
  control::OperatorInput in;
  std::size_t allocations = 0;
  std::vector<Eigen::Isometry3d> objects(c.loop.sim.objects.size());
  for (int k = 0; k < 30; ++k) {
    ASSERT_TRUE(loop.tick(in, nullptr));
    for (std::size_t i = 0; i < objects.size(); ++i) objects[i] = loop.simulator().objectPose(static_cast<int>(i));
    locoman::testing::ScopedAllocationCount count;
    pub.publishClosedLoop(loop, in, objects.data(), static_cast<int>(objects.size()));
    if (k > 0) allocations += count.count();
  }
  if (locoman::testing::allocationCountingAvailable()) {
    EXPECT_EQ(allocations, 0u);
  }
  const Snapshot* s = slot->take();
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->tick, 30u);
  EXPECT_EQ(slot->take(), nullptr);  // nothing new since
  EXPECT_NEAR(s->t, loop.time(), 1e-12);
  EXPECT_TRUE(s->has_runtime);
  EXPECT_EQ(s->mode, control::Mode::kStanding);
  // Link poses against DART's own kinematics of the simulated skeleton.
  const auto j = nlohmann::json::parse(scene.json);
  double worst = 0.0;
  for (int k = 0; k < s->links_n; ++k) {
    const Eigen::Isometry3d T = loop.simulator().framePose(j["links"][k].get<std::string>());
    const Pose& p = s->links[static_cast<std::size_t>(k)];
    const Eigen::Quaterniond qk(p.q[3], p.q[0], p.q[1], p.q[2]);
    worst = std::max(worst, (T.translation() - Eigen::Vector3d(p.p[0], p.p[1], p.p[2])).norm());
    worst = std::max(worst, Eigen::AngleAxisd(Eigen::Quaterniond(T.linear()).inverse() * qk).angle());
  }
  EXPECT_LT(worst, 1e-6) << "links' poses against DART";
  EXPECT_GT(s->links_n, 20);
  // Standing in double support: the polygon holds every corner of both soles (from DART's sole frames) and its
  // area is at least the two footprints'.
  ASSERT_TRUE(s->contact[0] && s->contact[1]);
  const model::SoleGeometry& sole = c.runtime.robot.sole;
  for (int side = 0; side < 2; ++side) {
    const Eigen::Isometry3d T =
        loop.simulator().framePose(side == 0 ? c.runtime.robot.frames.left_sole : c.runtime.robot.frames.right_sole);
    const Eigen::Vector2d ctr = sole.centreFor(side == 0);
    for (double sx : {-0.5, 0.5}) {
      for (double sy : {-0.5, 0.5}) {
        const Eigen::Vector3d p = T * Eigen::Vector3d(ctr.x() + sx * sole.length, ctr.y() + sy * sole.width, 0.0);
        EXPECT_GT(insideMargin(*s, p.head<2>()), -1e-6);
      }
    }
  }
  EXPECT_GT(polygonArea(*s), 2.0 * sole.length * sole.width - 1e-6);
  EXPECT_EQ(s->objects_n, static_cast<int>(c.loop.sim.objects.size()));
  // Control case: one foot in contact is its footprint alone.
  Snapshot& back = pub.snapshot();
  back.contact[1] = false;
  loop.state(q, v);
  pub.setConfiguration(q);
  EXPECT_NEAR(polygonArea(back), sole.length * sole.width, 1e-9);
  EXPECT_EQ(back.polygon_n, 4);
}

TEST(Console, MessagesAreValidated) {
  const SceneInfo scene = buildScene(*config().robot.model, sceneOptions(true));
  control::Event e;
  std::string err;
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":"mode:walking"})", scene, e, err), MessageKind::kEvent);
  EXPECT_EQ(e.type, control::EventType::kSwitchMode);
  EXPECT_EQ(e.mode, control::Mode::kWalking);
  ASSERT_FALSE(scene.primitives.empty());
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":"primitive:)" + scene.primitives[0] + "\"}", scene, e, err),
            MessageKind::kEvent);
  EXPECT_EQ(e.type, control::EventType::kPlayPrimitive);
  EXPECT_EQ(e.primitive, 0);
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":"stop"})", scene, e, err), MessageKind::kEvent);
  EXPECT_EQ(e.type, control::EventType::kStop);
  EXPECT_EQ(parseClientMessage("{", scene, e, err), MessageKind::kBadJson);
  EXPECT_EQ(parseClientMessage(R"([1,2])", scene, e, err), MessageKind::kBadJson);
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":7})", scene, e, err), MessageKind::kBadJson);
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":"mode:flying"})", scene, e, err),
            MessageKind::kUnknownEvent);
  EXPECT_NE(err.find("flying"), std::string::npos) << err;
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":"primitive:moonwalk"})", scene, e, err),
            MessageKind::kUnknownEvent);
  EXPECT_NE(err.find("moonwalk"), std::string::npos) << err;
  const SceneInfo view_only = buildScene(*config().robot.model, sceneOptions(false));
  EXPECT_EQ(parseClientMessage(R"({"type":"event","event":"stop"})", view_only, e, err), MessageKind::kNotAccepted);
  EXPECT_NE(err.find("no runtime"), std::string::npos) << err;
}

TEST(Console, EndpointParsing) {
  EXPECT_EQ(parseConsoleEndpoint("127.0.0.1:9000").port, 9000);
  EXPECT_EQ(parseConsoleEndpoint(":0").address, "127.0.0.1");
  EXPECT_EQ(parseConsoleEndpoint("0.0.0.0").port, 8080);
  EXPECT_THROW((void)parseConsoleEndpoint("localhost:80"), ConfigError);
  EXPECT_THROW((void)parseConsoleEndpoint("127.0.0.1:99999"), ConfigError);
  EXPECT_THROW((void)parseConsoleEndpoint("127.0.0.1:"), ConfigError);
}

TEST(Console, ServesThePageAndRefusesOtherPaths) {
  const SceneInfo scene = buildScene(*config().robot.model, sceneOptions(true));
  auto slot = std::make_unique<SnapshotSlot>();
  EventInbox inbox;
  ServerSettings ss;
  ss.port = 0;
  Server server(ss, scene, *slot, inbox);
  const std::string index = locoman::testing::httpGet(server.port(), "/");
  EXPECT_EQ(index.rfind("HTTP/1.1 200", 0), 0u) << index.substr(0, 200);
  EXPECT_NE(index.find("text/html"), std::string::npos);
  const std::string three = locoman::testing::httpGet(server.port(), "/vendor/three/three.module.js");
  EXPECT_EQ(three.rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_NE(three.find("Content-Type: text/javascript"), std::string::npos);
  EXPECT_EQ(locoman::testing::httpGet(server.port(), "/../CMakeLists.txt").rfind("HTTP/1.1 404", 0), 0u);
  EXPECT_EQ(locoman::testing::httpGet(server.port(), "/no_such_file.js").rfind("HTTP/1.1 404", 0), 0u);
  EXPECT_EQ(server.statistics().http_not_found, 2u);
}

// A synthetic snapshot the size of iCub's (39 link poses, 32 joints, footsteps): about 8 kB of JSON.
void fillSynthetic(Snapshot& s, double t, std::uint64_t tick) {
  s.t = t;
  s.tick = tick;
  s.has_runtime = true;
  s.nj = 32;
  s.links_n = 40;
  s.steps_n = 20;
  for (int i = 0; i < s.links_n; ++i) s.links[static_cast<std::size_t>(i)].p[0] = 0.001 * i + t;
}

struct StallResult {
  ServerStatistics stats;
  std::uint64_t first_seq = 0, last_seq = 0, received = 0, gaps = 0;
  std::uint64_t last_fresh_tick = 0, repeat_tick = 0;  // the newest new state's tick; the tick a repeat carried
  std::uint64_t published = 0;
};

// A reading client and a client that never reads, while a producer publishes at 1 kHz for `seconds`.
StallResult runWithStalledClient(std::size_t client_queue, double seconds) {
  const SceneInfo scene = buildScene(*config().robot.model, sceneOptions(true));
  auto slot = std::make_unique<SnapshotSlot>();
  EventInbox inbox;
  ServerSettings ss;
  ss.port = 0;
  ss.client_queue = client_queue;
  ss.socket_send_buffer = 8192;  // so that the stalled client's socket fills within a few frames
  StallResult r;
  {
    Server server(ss, scene, *slot, inbox);
    WsClient stalled(server.port(), 4096);  // handshakes, then never reads
    WsClient reader(server.port());
    const auto first = reader.read();
    EXPECT_TRUE(first && first->find("\"type\":\"scene\"") != std::string::npos);
    std::atomic<bool> done{false};
    std::thread producer([&] {
      const auto start = std::chrono::steady_clock::now();
      double t = 0.0;
      while (std::chrono::steady_clock::now() - start < std::chrono::duration<double>(seconds)) {
        fillSynthetic(slot->back(), t, ++r.published);
        slot->publish();
        t += 0.001;
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      done = true;
    });
    while (true) {
      const auto m = reader.read(5000);
      if (!m) break;
      const auto j = nlohmann::json::parse(*m);
      if (j["type"] != "state") continue;
      const std::uint64_t seq = j["seq"].get<std::uint64_t>();
      // After the producer stopped, the stream goes on at its rate repeating the newest state.
      if (j["repeat"].get<bool>()) {
        if (done && r.received > 0) {
          r.repeat_tick = j["tick"].get<std::uint64_t>();
          break;
        }
      } else {
        r.last_fresh_tick = j["tick"].get<std::uint64_t>();
      }
      if (r.received == 0) {
        r.first_seq = seq;
      } else if (seq != r.last_seq + 1) {
        ++r.gaps;
      }
      r.last_seq = seq;
      ++r.received;
    }
    producer.join();
    r.stats = server.statistics();
  }
  return r;
}

TEST(Console, StalledClientIsDroppedNotWaitedFor) {
  const StallResult r = runWithStalledClient(8, 2.0);
  EXPECT_GT(r.received, 50u);  // the stream runs at 100 Hz: about 200 frames in 2 s
  EXPECT_EQ(r.gaps, 0u) << "the reading client lost frames";
  EXPECT_EQ(r.received, r.last_seq - r.first_seq + 1);
  // Once the producer stopped, the frames repeat its last snapshot.
  EXPECT_EQ(r.last_fresh_tick, r.published);
  EXPECT_EQ(r.repeat_tick, r.published);
  // The stalled client: its queue stayed at its bound and it lost the rest.
  EXPECT_LE(r.stats.max_queue, 8u);
  EXPECT_GT(r.stats.frames_dropped, r.received / 2);
  std::printf("stalled client: %llu frames, reader got %llu without gaps, %llu dropped for the stalled one, "
              "longest queue %zu\n",
              static_cast<unsigned long long>(r.stats.frames), static_cast<unsigned long long>(r.received),
              static_cast<unsigned long long>(r.stats.frames_dropped), r.stats.max_queue);
}

TEST(Console, ControlCaseUnboundedQueueGrowsWithTheStalledClient) {
  const StallResult r = runWithStalledClient(1000000, 1.0);
  EXPECT_EQ(r.stats.frames_dropped, 0u);
  EXPECT_GT(r.stats.max_queue, r.stats.frames / 2) << "without the bound the stalled client's frames pile up";
}

TEST(Console, PageEventsReachTheRuntimeThroughOperatorInput) {
  const io::RunConfig& c = config();
  const model::RobotModel& model = *c.robot.model;
  sim::ClosedLoop loop(model, c.runtime, c.loop);
  Console console(model, sceneOptions(true), [] {
    ServerSettings s;
    s.port = 0;
    return s;
  }());
  WsClient client(console.server().port());
  ASSERT_TRUE(client.read());  // the scene
  client.send("{");
  client.send(R"({"type":"event","event":"mode:flying"})");
  client.send(R"({"type":"event","event":"mode:walking"})");
  int acks = 0, ok = 0;
  while (acks < 3) {
    const auto m = client.read();
    ASSERT_TRUE(m);
    const auto j = nlohmann::json::parse(*m);
    if (j["type"] != "ack") continue;
    ++acks;
    ok += j["ok"].get<bool>() ? 1 : 0;
  }
  EXPECT_EQ(ok, 1);
  const ServerStatistics st = console.server().statistics();
  EXPECT_EQ(st.bad_json, 1u);
  EXPECT_EQ(st.unknown_events, 1u);
  EXPECT_EQ(st.events_accepted, 1u);
  // The control loop drains the inbox into its operator input, like a gamepad's events.
  control::OperatorInput in;
  EXPECT_EQ(loop.runtime().mode(), control::Mode::kStanding);
  for (int k = 0; k < 20; ++k) {
    in.clearEvents();
    console.inbox().drainInto(in);
    ASSERT_TRUE(loop.tick(in, nullptr));
  }
  EXPECT_EQ(loop.runtime().mode(), control::Mode::kWalking);
  EXPECT_TRUE(loop.runtime().lastSwitch().accepted);
  // Walking forward, the snapshot carries the gait's planned footsteps, numbered after the placed ones (the page
  // draws them dashed), and the state message lists them.
  in.clearEvents();
  in.velocity = Eigen::Vector3d(0.1, 0.0, 0.0);
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(loop.tick(in, nullptr));
  const gait::GaitGenerator* gait = loop.runtime().gait();
  ASSERT_NE(gait, nullptr);
  gait::PlannedFootstep plan[kMaxPlanned];
  const int n = gait->plannedFootsteps(plan, kMaxPlanned);
  ASSERT_GT(n, 0);
  {
    auto slot = std::make_unique<SnapshotSlot>();
    Publisher pub(model, console.scene(), *slot);
    pub.setFootsteps(gait);
    const Snapshot& s = pub.snapshot();
    ASSERT_EQ(s.planned_n, n);
    for (int j = 0; j < n; ++j) {
      const Footstep& f = s.planned[static_cast<std::size_t>(j)];
      EXPECT_EQ(f.index, static_cast<int>(gait->footsteps().size()) + j);
      EXPECT_EQ(f.left, plan[j].side == gait::Side::kLeft);
      EXPECT_EQ(f.x, plan[j].position.x());
      EXPECT_EQ(f.y, plan[j].position.y());
      EXPECT_EQ(f.theta, plan[j].theta);
    }
    std::string json;
    encodeSnapshot(s, 1, false, json);
    EXPECT_EQ(nlohmann::json::parse(json)["planned_footsteps"].size(), static_cast<std::size_t>(n));
  }
  // Control case: an event that is not drained does not switch.
  client.send(R"({"type":"event","event":"mode:standing"})");
  for (int k = 0; k < 20; ++k) ASSERT_TRUE(loop.tick(control::OperatorInput{}, nullptr));
  EXPECT_EQ(loop.runtime().mode(), control::Mode::kWalking);
}

}  // namespace
}  // namespace locoman::console
