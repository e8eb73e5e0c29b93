// `locoman run SPEC --out DIR`: a configuration of the multi-mode runtime in closed loop (e.g. the paper's
// experiment, problems/icub/pick_box.yaml): sim.csv (the sim walk columns, the mode, the tracked object's pose),
// footsteps.csv, summary.txt, and the figures drawn by scripts/plot_run.py.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>

#include "apps/commands.hpp"
#include "apps/console_option.hpp"
#include "apps/plant_options.hpp"
#include "apps/sim_csv.hpp"
#include "locoman/core/error.hpp"
#include "locoman/experiment/run.hpp"
#include "locoman/experiment/run_config.hpp"

namespace locoman::apps {

namespace {

struct RunOptions {
  std::string spec;
  std::string out = "out/run";
  double duration = 0.0;  // 0: the specification's
  std::string timeline;   // empty: the specification's
  PlantOptions plant;
  ConsoleOptions console;
};

double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

int runRun(const RunOptions& o) {
  io::RunConfig config = io::loadRunConfig(o.spec);
  if (o.duration < 0.0) throw ConfigError("--duration", 0, "", "expected a duration >= 0 s");
  if (o.duration > 0.0) config.duration = o.duration;
  if (!o.timeline.empty()) config.timeline_file = o.timeline;
  applyPlantOptions(o.plant, config.loop.sim);
  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  experiment::Run run(config);
  console::SceneOptions scene;
  scene.command = "run " + o.spec;
  scene.frames = config.runtime.robot.frames;
  scene.sole = config.runtime.robot.sole;
  scene.objects = &config.loop.sim.objects;
  scene.primitives = run.primitives();
  scene.accepts_events = true;
  std::unique_ptr<console::Console> web = startConsole(o.console, *config.robot.model, scene);
  std::vector<Eigen::Isometry3d> objects(config.loop.sim.objects.size());
  if (web) {
    // The page's buttons: the same events as the gamepad's, added to the tick's operator input.
    run.setInputOverlay([&web](double, control::OperatorInput& in) { web->inbox().drainInto(in); });
  }
  const Pacer pacer(web ? o.console.pace : 0.0);
  std::FILE* csv = std::fopen((o.out + "/sim.csv").c_str(), "w");
  if (csv == nullptr) throw Error("cannot write '" + o.out + "/sim.csv'");
  std::fprintf(csv, "%s,mode,switching,box_x,box_y,box_z,box_roll,box_pitch,box_yaw,box_lift,hand_to_box,"
                    "grip,waist_drop\n", kSimCsvCommonHeader);
  run.run([&](const experiment::RunSample& s) {
    writeSimCsvCommon(csv, s.loop.walk);
    const Eigen::Isometry3d& T = s.world_T_object;
    const Eigen::Matrix3d& R = T.linear();
    const double roll = std::atan2(R(2, 1), R(2, 2));
    const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
    std::fprintf(csv, ",%s,%d,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f,%.3f,%.6f\n", control::toString(s.loop.mode),
                 s.loop.switching ? 1 : 0, T.translation().x(), T.translation().y(), T.translation().z(), roll, pitch,
                 yawOf(R), s.object_lift, s.hand_to_object, s.loop.low_level.grip,
                 -s.loop.low_level.base_height_change);
    if (web) {
      for (std::size_t i = 0; i < objects.size(); ++i) {
        objects[i] = run.loop().simulator().objectPose(static_cast<int>(i));
      }
      web->publisher().publishClosedLoop(run.loop(), run.input(), objects.data(), static_cast<int>(objects.size()));
      pacer.wait(s.loop.walk.t);
    }
  });
  std::fclose(csv);
  {
    std::ofstream f(o.out + "/footsteps.csv");
    f << "index,side,x,y,theta,t_start,t_end\n";
    if (const gait::GaitGenerator* g = run.loop().runtime().gait()) {
      char buf[256];
      for (const auto& s : g->footsteps()) {
        std::snprintf(buf, sizeof buf, "%d,%s,%.9f,%.9f,%.9f,%.6f,%.6f\n", s.index,
                      s.side == gait::Side::kLeft ? "left" : "right", s.position.x(), s.position.y(), s.theta,
                      s.t_start, s.t_end < 0.0 ? g->time() : s.t_end);
        f << buf;
      }
    }
  }
  const experiment::RunSummary sum = run.summary();
  const std::string text = sum.text();
  std::ofstream(o.out + "/summary.txt") << "# locoman run " << o.spec << "\n" << text;
  std::printf("%swrote %s/{sim.csv,footsteps.csv,summary.txt}\n", text.c_str(), o.out.c_str());
  printConsoleSummary(web.get());
  return sum.loop.fell ? kExitFailed : kExitOk;
}

}  // namespace

void addRunCommands(CLI::App& app, Job& job) {
  auto opt = std::make_shared<RunOptions>();
  CLI::App* r = app.add_subcommand(
      "run", "Run a configuration of the multi-mode runtime in closed loop in DART with its scripted operator, mocap "
             "and scene (e.g. problems/icub/pick_box.yaml); writes sim.csv, footsteps.csv and summary.txt (exit 1 "
             "if the robot fell)");
  r->add_option("spec", opt->spec, "Run specification (YAML)")->required()->check(CLI::ExistingFile);
  r->add_option("--out", opt->out, "Output folder")->capture_default_str();
  r->add_option("--duration", opt->duration, "Simulated time, s (0: the specification's)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  r->add_option("--timeline", opt->timeline,
                "The scripted operator's timeline (t,vx,vy,omega,event CSV) instead of the specification's (e.g. one "
                "without events, to drive the modes from the web console)")
      ->check(CLI::ExistingFile);
  addPlantOptions(*r, opt->plant);
  addConsoleOptions(*r, opt->console);
  r->callback([&job, opt] { job = [opt] { return runRun(*opt); }; });
}

}  // namespace locoman::apps
