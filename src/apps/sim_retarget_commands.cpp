// `locoman sim retarget`: a recording replayed through retargeting, the LIP stabiliser and the whole-body controller
// in the DART simulation; `locoman teleop`: the same pipeline fed by the live Xsens MVN network stream. Both write
// sim.csv and summary.txt.
#include <atomic>
#include <csignal>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "apps/commands.hpp"
#include "apps/console_option.hpp"
#include "apps/plant_options.hpp"
#include "apps/sim_csv.hpp"
#include "locoman/core/error.hpp"
#include "locoman/experiment/retarget_sim_config.hpp"
#include "locoman/mocap/bvh_reader.hpp"
#include "locoman/mocap/mvnx_reader.hpp"
#include "locoman/mocap/mxtp_network.hpp"
#include "locoman/mocap/recording.hpp"
#include "locoman/sim/retargeting.hpp"

namespace locoman::apps {

namespace {

namespace fs = std::filesystem;

struct RetargetOptions {
  std::string config = "problems/icub/retarget.yaml";
  std::string recording;
  int take = 0;
  double duration = 0.0;  // 0: settle + recording + hold_after
  std::string out = "out/retarget";
  std::string listen = "127.0.0.1:9763";
  bool real_time = true;
  PlantOptions plant;
  ConsoleOptions console;
};

// The console's scene and publish of a retargeting loop (view only: no multi-mode runtime).
std::unique_ptr<console::Console> startRetargetConsole(const ConsoleOptions& o, const io::RetargetSimConfig& config,
                                                       const std::string& command) {
  console::SceneOptions scene;
  scene.command = command;
  scene.frames = config.settings.frames;
  scene.sole = config.settings.sole;
  scene.objects = &config.settings.sim.objects;
  scene.events_refused_reason =
      "the low-level mode runs alone here, driven by the recording or the stream; `locoman run` has the multi-mode "
      "runtime";
  return startConsole(o, *config.robot.model, scene);
}

struct RetargetPublish {
  Eigen::VectorXd q, v;
  std::vector<Eigen::Isometry3d> objects;
  void operator()(console::Publisher& p, const sim::RetargetingSimulation& loop) {
    loop.simulator().state(q, v);
    for (std::size_t i = 0; i < objects.size(); ++i) objects[i] = loop.simulator().objectPose(static_cast<int>(i));
    p.setSample(loop.sample().walk);
    p.setConfiguration(q);
    p.setObjects(objects.data(), static_cast<int>(objects.size()));
    p.publish();
  }
};

std::vector<mocap::HumanSample> loadSamples(const std::string& recording, int take) {
  return mocap::readHumanMotion(recording, take);
}

const char* kExtraHeader = ",com_retarget_x,com_retarget_y,zmp_unstabilised_x,zmp_unstabilised_y\n";

void writeRow(std::FILE* f, const sim::RetargetSample& r) {
  writeSimCsvCommon(f, r.walk);
  std::fprintf(f, ",%.6f,%.6f,%.6f,%.6f\n", r.com_retarget.x(), r.com_retarget.y(), r.zmp_unstabilised.x(),
               r.zmp_unstabilised.y());
}

// support.csv: what the stabiliser constrained the ZMP to, per tick (the bounds of Fig. 9) and the support phase.
const char* kSupportHeader =
    "t,support_min_x,support_max_x,support_min_y,support_max_y,left_support,right_support,stabilizer_saturated,"
    "state\n";

void writeSupportRow(std::FILE* f, const sim::RetargetSample& r) {
  std::fprintf(f, "%.3f,%.6f,%.6f,%.6f,%.6f,%d,%d,%d,%s\n", r.walk.t, r.support_lower.x(), r.support_upper.x(),
               r.support_lower.y(), r.support_upper.y(), r.support[0] ? 1 : 0, r.support[1] ? 1 : 0,
               r.stabilizer_saturated ? 1 : 0, retarget::toString(r.state));
}

struct CsvFile {
  std::FILE* f = nullptr;
  std::FILE* support = nullptr;
  explicit CsvFile(const std::string& dir)
      : f(std::fopen((dir + "/sim.csv").c_str(), "w")), support(std::fopen((dir + "/support.csv").c_str(), "w")) {
    if (f == nullptr || support == nullptr) {
      if (f != nullptr) std::fclose(f);
      if (support != nullptr) std::fclose(support);
      throw Error("cannot write '" + dir + "/sim.csv' and '" + dir + "/support.csv'");
    }
    std::fputs(kSimCsvCommonHeader, f);
    std::fputs(kExtraHeader, f);
    std::fputs(kSupportHeader, support);
  }
  void write(const sim::RetargetSample& r) const {
    writeRow(f, r);
    writeSupportRow(support, r);
  }
  ~CsvFile() {
    if (f != nullptr) std::fclose(f);
    if (support != nullptr) std::fclose(support);
  }
  CsvFile(const CsvFile&) = delete;
  CsvFile& operator=(const CsvFile&) = delete;
};

void writeSummary(const std::string& dir, const std::string& header, const sim::RetargetSummary& sum) {
  std::ofstream f(dir + "/summary.txt");
  if (!f) throw Error("cannot write '" + dir + "/summary.txt'");
  f << header << sum.text();
}

int runSimRetarget(const RetargetOptions& o) {
  io::RetargetSimConfig config = io::loadRetargetSimConfig(o.config);
  applyPlantOptions(o.plant, config.settings.sim);
  const std::vector<mocap::HumanSample> samples = loadSamples(o.recording, o.take);
  if (o.duration < 0.0) throw ConfigError("--duration", 0, "", "expected a duration >= 0 s");
  fs::create_directories(o.out);
  sim::RetargetingSimulation loop(*config.robot.model, config.settings);
  sim::SamplePlayer player(samples, config.settings.settle_time);
  const double duration = o.duration > 0.0 ? o.duration : player.end() + config.settings.hold_after;
  const double dt = config.settings.wbc.dt;
  std::unique_ptr<console::Console> web =
      startRetargetConsole(o.console, config, "sim retarget --recording " + o.recording);
  RetargetPublish publish{Eigen::VectorXd(config.robot.model->nq()), Eigen::VectorXd(config.robot.model->nv()),
                          std::vector<Eigen::Isometry3d>(config.settings.sim.objects.size())};
  const Pacer pacer(web ? o.console.pace : 0.0);
  {
    CsvFile csv(o.out);
    while (loop.time() + 0.5 * dt < duration) {
      const bool ok = loop.tick(player.next(loop.time()));
      csv.write(loop.sample());
      if (web) {
        publish(web->publisher(), loop);
        pacer.wait(loop.time());
      }
      if (!ok) break;
    }
  }
  printConsoleSummary(web.get());
  const sim::RetargetSummary sum = loop.summary();
  writeSummary(o.out,
               "# locoman sim retarget --config " + o.config + " --recording " + o.recording + " (take " +
                   std::to_string(o.take) + ", " + std::to_string(samples.size()) + " samples, " +
                   std::to_string(samples.back().t) + " s)\n",
               sum);
  std::printf("%s", sum.text().c_str());
  std::printf("wrote %s/{sim.csv,support.csv,summary.txt}\n", o.out.c_str());
  return sum.fell ? kExitFailed : kExitOk;
}

std::atomic<bool> g_stop{false};
extern "C" void onSignal(int) { g_stop.store(true); }

int runTeleop(const RetargetOptions& o) {
  io::RetargetSimConfig config = io::loadRetargetSimConfig(o.config);
  applyPlantOptions(o.plant, config.settings.sim);
  if (o.duration < 0.0) throw ConfigError("--duration", 0, "", "expected a duration >= 0 s");
  mocap::mxtp::ReceiverSettings rs;
  rs.bind = mocap::mxtp::parseEndpoint(o.listen);
  rs.skip_to_latest = true;
  mocap::mxtp::Receiver receiver(rs);
  sim::RetargetingSimulation loop(*config.robot.model, config.settings);
  std::printf("listening on %s:%u; simulating %s\n", rs.bind.address.c_str(), static_cast<unsigned>(receiver.port()),
              o.duration > 0.0 ? (std::to_string(o.duration) + " s").c_str()
                               : "until the stream stops and the robot is back home (Ctrl-C ends)");
  std::fflush(stdout);
  std::unique_ptr<CsvFile> csv;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    csv = std::make_unique<CsvFile>(o.out);
  }
  g_stop.store(false);
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::unique_ptr<console::Console> web = startRetargetConsole(o.console, config, "teleop --listen " + o.listen);
  RetargetPublish publish{Eigen::VectorXd(config.robot.model->nq()), Eigen::VectorXd(config.robot.model->nv()),
                          std::vector<Eigen::Isometry3d>(config.settings.sim.objects.size())};
  sim::TeleopOptions to;
  to.duration = o.duration;
  to.real_time = o.real_time;
  const sim::TeleopResult r = sim::runTeleop(
      loop, receiver, to,
      [&](const sim::RetargetSample& s) {
        if (csv) csv->write(s);
        if (web) publish(web->publisher(), loop);
      },
      &g_stop);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  csv.reset();
  const sim::RetargetSummary sum = loop.summary();
  const auto& st = receiver.statistics();
  char extra[512];
  std::snprintf(extra, sizeof extra,
                "teleop_ticks: %ld\nteleop_samples: %ld\nteleop_samples_stale: %ld\nteleop_overruns: %ld\n"
                "teleop_max_lag_s: %.4f\nstream_stopped: %s\nstopped_by_signal: %s\n"
                "receiver_datagrams: %llu\nreceiver_samples: %llu\nreceiver_lost_samples: %llu\n",
                r.ticks, r.samples, r.samples_stale, r.overruns, r.max_lag, r.stream_stopped ? "yes" : "no",
                r.stopped ? "yes" : "no", static_cast<unsigned long long>(st.datagrams),
                static_cast<unsigned long long>(st.samples), static_cast<unsigned long long>(st.lost_samples));
  if (!o.out.empty()) {
    writeSummary(o.out, "# locoman teleop --config " + o.config + " --listen " + o.listen + "\n",
                 sum);
    std::ofstream(o.out + "/summary.txt", std::ios::app) << extra;
  }
  std::printf("%s%s", sum.text().c_str(), extra);
  printConsoleSummary(web.get());
  if (r.overruns > 0) {
    std::fprintf(stderr,
                 "warning: %ld of %ld ticks ended after their %.0f ms period (at most %.3f s late): this host did "
                 "not keep real time; %ld received samples were skipped as stale\n",
                 r.overruns, r.ticks, 1e3 * config.settings.wbc.dt, r.max_lag, r.samples_stale);
  }
  return sum.fell ? kExitFailed : kExitOk;
}

}  // namespace

void addSimRetargetCommand(CLI::App& sim, Job& job) {
  auto opt = std::make_shared<RetargetOptions>();
  CLI::App* r = sim.add_subcommand(
      "retarget", "Replay a human recording through retargeting, the LIP stabiliser and the whole-body controller "
                  "in the DART simulation; writes sim.csv and summary.txt (exit 1 if the robot fell)");
  r->add_option("--config", opt->config, "Closed-loop retargeting configuration (YAML)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  r->add_option("--recording", opt->recording, "Xsens recording folder (YARP logs), .mvnx or .bvh file")
      ->required()
      ->check(CLI::ExistingPath);
  r->add_option("--take", opt->take, "Take of an Xsens recording folder (0: no suffix, 1: _00001, ...)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  r->add_option("--duration", opt->duration,
                "Simulated time, s (0: settle time + the recording + hold_after of the configuration)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  r->add_option("--out", opt->out, "Output folder")->capture_default_str();
  addPlantOptions(*r, opt->plant);
  addConsoleOptions(*r, opt->console);
  r->callback([&job, opt] { job = [opt] { return runSimRetarget(*opt); }; });
}

void addTeleopCommands(CLI::App& app, Job& job) {
  auto opt = std::make_shared<RetargetOptions>();
  opt->out.clear();
  CLI::App* t = app.add_subcommand(
      "teleop", "Low-level teleoperation from the live Xsens MVN network stream (MXTP over UDP) in the DART "
                "simulation; exit 1 if the robot fell");
  t->add_option("--config", opt->config, "Closed-loop retargeting configuration (YAML)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  t->add_option("--listen", opt->listen, "Address to receive on, A.B.C.D:PORT")->capture_default_str();
  t->add_option("--duration", opt->duration,
                "Simulated time, s (0: until the stream stops and the robot is back home)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  t->add_option("--out", opt->out, "Output folder for sim.csv and summary.txt (none: no files)");
  t->add_flag("!--no-real-time", opt->real_time, "Do not pace the simulation to the wall clock");
  addPlantOptions(*t, opt->plant);
  addConsoleOptions(*t, opt->console, /*with_pace=*/false);  // teleop keeps real time itself
  t->callback([&job, opt] { job = [opt] { return runTeleop(*opt); }; });
}

void addSimRetargetCommands(CLI::App& app, Job& job) {
  // The `sim` parent is shared with `locoman sim walk`: reuse it when it exists.
  CLI::App* sim = nullptr;
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    if (sub->get_name() == "sim") sim = sub;
  }
  if (sim == nullptr) {
    sim = app.add_subcommand("sim", "Closed-loop simulations in DART");
    sim->require_subcommand(1);
  }
  addSimRetargetCommand(*sim, job);
  addTeleopCommands(app, job);
}

}  // namespace locoman::apps
