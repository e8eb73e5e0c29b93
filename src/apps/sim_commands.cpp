// `locoman sim walk`: the high-level mode in closed loop in DART (gait generator, whole-body controller, simulated
// robot); writes sim.csv, footsteps.csv, config.yaml and summary.txt. `locoman sim play`: a pre-optimised trajectory
// replayed in closed loop under the same controller (sim.csv with the mode, summary.txt).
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
#include "locoman/io/gait_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/sim/replay.hpp"
#include "locoman/sim/walking.hpp"

namespace locoman::apps {

namespace {

struct WalkOptions {
  std::string config = "problems/icub/walk.yaml";
  std::string commands;
  double duration = 20.0;
  std::string out = "out/walk";
  PlantOptions plant;
  ConsoleOptions console;
};

int runWalk(const WalkOptions& o) {
  io::WalkConfig config = io::loadWalkConfig(o.config);
  applyPlantOptions(o.plant, config.settings.sim);
  const gait::CommandSchedule commands = io::readCommands(o.commands);
  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  sim::WalkingSimulation walk(*config.robot.model, config.settings, commands);
  std::FILE* csv = std::fopen((o.out + "/sim.csv").c_str(), "w");
  if (csv == nullptr) throw locoman::Error("cannot write '" + o.out + "/sim.csv'");
  std::fprintf(csv, "%s\n", kSimCsvCommonHeader);
  char buf[512];
  console::SceneOptions scene;
  scene.command = "sim walk --config " + o.config;
  scene.frames = config.settings.frames;
  scene.sole = config.settings.sole;
  scene.objects = &config.settings.sim.objects;
  scene.events_refused_reason =
      "`sim walk` runs the walking mode alone, from its command file; `locoman run` has the multi-mode runtime";
  std::unique_ptr<console::Console> web = startConsole(o.console, *config.robot.model, scene);
  Eigen::VectorXd q(config.robot.model->nq()), v(config.robot.model->nv());
  std::vector<Eigen::Isometry3d> objects(config.settings.sim.objects.size());
  const Pacer pacer(web ? o.console.pace : 0.0);
  walk.run(o.duration, [&](const sim::WalkSample& s) {
    writeSimCsvCommon(csv, s);
    std::fputc('\n', csv);
    if (web) {
      console::Publisher& p = web->publisher();
      walk.state(q, v);
      for (std::size_t i = 0; i < objects.size(); ++i) objects[i] = walk.simulator().objectPose(static_cast<int>(i));
      p.setSample(s);
      p.setConfiguration(q);
      p.setFootsteps(&walk.gait());
      p.setObjects(objects.data(), static_cast<int>(objects.size()));
      p.publish();
      pacer.wait(s.t);
    }
  });
  printConsoleSummary(web.get());
  std::fclose(csv);
  std::ofstream fsteps(o.out + "/footsteps.csv");
  fsteps << "index,side,x,y,theta,t_start,t_end\n";
  const auto& gen = walk.gait();
  for (const auto& f : gen.footsteps()) {
    std::snprintf(buf, sizeof buf, "%d,%s,%.9f,%.9f,%.9f,%.6f,%.6f\n", f.index,
                  f.side == gait::Side::kLeft ? "left" : "right", f.position.x(), f.position.y(), f.theta, f.t_start,
                  f.t_end < 0.0 ? gen.time() : f.t_end);
    fsteps << buf;
  }
  std::ofstream(o.out + "/config.yaml") << "# Effective configuration of `locoman sim walk --config " << o.config
                                        << "`\n"
                                        << io::walkConfigYaml(config);
  const sim::WalkSummary summary = walk.summary();
  const std::string text = summary.text();
  std::ofstream(o.out + "/summary.txt") << text;
  std::printf("%s", text.c_str());
  std::printf("wrote %s/{sim.csv,footsteps.csv,config.yaml,summary.txt}\n", o.out.c_str());
  if (summary.fell) {
    std::fprintf(stderr, "locoman sim walk: the robot fell at t = %.3f s: %s\n", summary.fall_time,
                 summary.fall_reason.c_str());
    return kExitFailed;
  }
  return kExitOk;
}

struct PlayOptions {
  std::string trajectory;
  std::string config = "problems/icub/walk.yaml";
  std::string out = "out/play";
  sim::ReplaySettings replay;
  PlantOptions plant;
};

int runPlay(const PlayOptions& o) {
  io::WalkConfig config = io::loadWalkConfig(o.config);
  sim::ReplaySettings r = o.replay;
  r.trajectory = o.trajectory;
  applyPlantOptions(o.plant, config.settings.sim);
  namespace fs = std::filesystem;
  sim::ReplaySimulation play(*config.robot.model, config.settings, r);
  fs::create_directories(o.out);
  std::FILE* csv = std::fopen((o.out + "/sim.csv").c_str(), "w");
  if (csv == nullptr) throw locoman::Error("cannot write '" + o.out + "/sim.csv'");
  std::fprintf(csv, "%s,mode,switching\n", kSimCsvCommonHeader);
  play.run([&](const sim::LoopSample& s) {
    writeSimCsvCommon(csv, s.walk);
    std::fprintf(csv, ",%s,%d\n", control::toString(s.mode), s.switching ? 1 : 0);
  });
  std::fclose(csv);
  const sim::ReplaySummary summary = play.summary();
  const std::string text = summary.text();
  std::ofstream(o.out + "/summary.txt") << "# locoman sim play " << o.trajectory << " --config " << o.config << "\n"
                                        << text;
  std::printf("%s", text.c_str());
  std::printf("wrote %s/{sim.csv,summary.txt}\n", o.out.c_str());
  if (summary.fell) {
    std::fprintf(stderr, "locoman sim play: the robot fell at t = %.3f s: %s\n", summary.fall_time,
                 summary.fall_reason.c_str());
    return kExitFailed;
  }
  return kExitOk;
}

}  // namespace

void addSimCommands(CLI::App& app, Job& job) {
  CLI::App* simc = app.add_subcommand("sim", "Closed-loop simulation in DART");
  simc->require_subcommand(1);  // `walk` here, `retarget` from sim_retarget_commands.cpp
  auto opt = std::make_shared<WalkOptions>();
  CLI::App* w = simc->add_subcommand(
      "walk", "High-level mode in closed loop: IS-MPC gait, whole-body QP controller, simulated iCub (exit 1 on a fall)");
  w->add_option("--config", opt->config, "Walking configuration (YAML)")->capture_default_str()->check(CLI::ExistingFile);
  w->add_option("--commands", opt->commands, "Command CSV with header t,vx,vy,omega (s, m/s, m/s, rad/s)")
      ->required()
      ->check(CLI::ExistingFile);
  w->add_option("--duration", opt->duration, "Simulated time, s")->capture_default_str()->check(CLI::PositiveNumber);
  w->add_option("--out", opt->out, "Output folder")->capture_default_str();
  addPlantOptions(*w, opt->plant);
  addConsoleOptions(*w, opt->console);
  w->callback([&job, opt] { job = [opt] { return runWalk(*opt); }; });

  auto po = std::make_shared<PlayOptions>();
  CLI::App* p = simc->add_subcommand(
      "play", "Replay a pre-optimised trajectory in closed loop under the shared whole-body controller (the playback "
              "mode of the runtime); writes sim.csv and summary.txt (exit 1 on a fall)");
  p->add_option("trajectory", po->trajectory, "Trajectory folder (with trajectory.csv), e.g. "
                                              "trajectories/icub/foot_spread_left")
      ->required()
      ->check(CLI::ExistingDirectory);
  p->add_option("--config", po->config, "Walking configuration (YAML): robot, controller, simulation")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  p->add_option("--out", po->out, "Output folder")->capture_default_str();
  p->add_option("--start", po->replay.start, "Standing time before the primitive is triggered, s")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  p->add_option("--ramp-in", po->replay.ramp_in, "Min-jerk ramp from the current references, s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  p->add_option("--hold", po->replay.hold, "Standing time after the playback, s")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  p->add_option("--rate", po->replay.rate, "Trajectory clock against the controller's (timing error studies)")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 2.0));
  p->add_option("--first", po->replay.first,
                "A trajectory folder played before TRAJ (e.g. foot_spread_left before return_home_left)")
      ->check(CLI::ExistingDirectory);
  p->add_option("--gap", po->replay.gap, "Standing time between --first and TRAJ, s")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  p->add_option("--max-duration", po->replay.max_duration, "The run's time limit, s")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  addPlantOptions(*p, po->plant);
  p->callback([&job, po] { job = [po] { return runPlay(*po); }; });
}

}  // namespace locoman::apps
