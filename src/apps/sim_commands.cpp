// `locoman sim walk`: the high-level mode in closed loop in DART (gait generator, whole-body controller, simulated
// robot); writes sim.csv, footsteps.csv, config.yaml and summary.txt.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "apps/commands.hpp"
#include "apps/sim_csv.hpp"
#include "locoman/core/error.hpp"
#include "locoman/io/gait_config.hpp"
#include "locoman/experiment/walk_config.hpp"
#include "locoman/sim/walking.hpp"

namespace locoman::apps {

namespace {

struct WalkOptions {
  std::string config = "problems/icub/walk.yaml";
  std::string commands;
  double duration = 20.0;
  std::string out = "out/walk";
};

int runWalk(const WalkOptions& o) {
  const io::WalkConfig config = io::loadWalkConfig(o.config);
  const gait::CommandSchedule commands = io::readCommands(o.commands);
  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  sim::WalkingSimulation walk(*config.robot.model, config.settings, commands);
  std::FILE* csv = std::fopen((o.out + "/sim.csv").c_str(), "w");
  if (csv == nullptr) throw locoman::Error("cannot write '" + o.out + "/sim.csv'");
  std::fprintf(csv, "%s\n", kSimCsvCommonHeader);
  char buf[512];
  walk.run(o.duration, [&](const sim::WalkSample& s) {
    writeSimCsvCommon(csv, s);
    std::fputc('\n', csv);
  });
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
  w->callback([&job, opt] { job = [opt] { return runWalk(*opt); }; });
}

}  // namespace locoman::apps
