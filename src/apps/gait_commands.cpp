// `locoman gait`: IS-MPC gait generation from a command file; writes com.csv, footsteps.csv, swing.csv,
// config.yaml and summary.txt.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "apps/commands.hpp"
#include "locoman/core/error.hpp"
#include "locoman/gait/gait_generator.hpp"
#include "locoman/io/gait_config.hpp"

namespace locoman::apps {

namespace {

struct GaitOptions {
  std::string config = "problems/icub/ismpc.yaml";
  std::string commands;
  double duration = 10.0;
  std::string out = "out/gait";
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

int runGait(const GaitOptions& o) {
  const io::GaitConfig config = io::loadGaitConfig(o.config);
  const gait::CommandSchedule commands = io::readCommands(o.commands);
  if (!(o.duration > 0.0)) throw ConfigError("--duration", 0, "", "expected a positive duration in s");
  namespace fs = std::filesystem;
  fs::create_directories(o.out);
  gait::GaitGenerator gen;
  const auto& s = config.settings;
  const int n = static_cast<int>(std::lround(o.duration / s.dt));
  gen.configure(s, config.left_foot, config.right_foot, static_cast<size_t>(4 * o.duration / s.footsteps.min_step_duration) + 16);
  std::ofstream com(o.out + "/com.csv"), swing(o.out + "/swing.csv");
  if (!com || !swing) throw Error("cannot write into '" + o.out + "'");
  com << "t,com_x,com_y,com_z,com_vx,com_vy,zmp_x,zmp_y,support\n";
  swing << "t,swinging,side,x,y,z,yaw,vx,vy,vz\n";
  char buf[512];
  {
    // The initial state at t = 0.
    std::snprintf(buf, sizeof buf, "%.3f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,double\n", 0.0,
                  0.5 * (config.left_foot.x() + config.right_foot.x()), 0.5 * (config.left_foot.y() + config.right_foot.y()),
                  s.com_height, 0.0, 0.0, 0.5 * (config.left_foot.x() + config.right_foot.x()),
                  0.5 * (config.left_foot.y() + config.right_foot.y()));
    com << buf;
  }
  std::vector<double> times;
  times.reserve(n);
  int saturated_ticks = 0;
  for (int k = 0; k < n; ++k) {
    const gait::GaitSample& g = gen.step(commands);
    times.push_back(g.solve_time * 1e6);
    if (g.saturated) ++saturated_ticks;
    std::snprintf(buf, sizeof buf, "%.3f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%s\n", g.t, g.com.x(), g.com.y(), g.com.z(),
                  g.com_velocity.x(), g.com_velocity.y(), g.zmp.x(), g.zmp.y(), gait::toString(g.support));
    com << buf;
    std::snprintf(buf, sizeof buf, "%.3f,%d,%s,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f\n", g.t, g.swinging ? 1 : 0,
                  g.swinging ? (g.swing_side == gait::Side::kLeft ? "left" : "right") : "none", g.swing.position.x(),
                  g.swing.position.y(), g.swing.position.z(), g.swing.yaw, g.swing.velocity.x(), g.swing.velocity.y(),
                  g.swing.velocity.z());
    swing << buf;
  }
  std::ofstream fsteps(o.out + "/footsteps.csv");
  fsteps << "index,side,x,y,theta,t_start,t_end\n";
  for (const auto& f : gen.footsteps()) {
    std::snprintf(buf, sizeof buf, "%d,%s,%.9f,%.9f,%.9f,%.6f,%.6f\n", f.index, f.side == gait::Side::kLeft ? "left" : "right",
                  f.position.x(), f.position.y(), f.theta, f.t_start, f.t_end < 0.0 ? gen.time() : f.t_end);
    fsteps << buf;
  }
  std::ofstream(o.out + "/config.yaml") << "# Effective configuration of `locoman gait --config " << o.config << "`\n"
                                        << io::gaitConfigYaml(config);
  std::ofstream summary(o.out + "/summary.txt");
  std::snprintf(buf, sizeof buf,
                "duration_s %.3f\nticks %d\nfootsteps %zu\nsolve_time_us median %.1f p99 %.1f max %.1f\nqp_failures %d\n"
                "saturated_ticks %d\nsolver %s\ntail %s\ncontrol_samples %d\npreview_samples %d\n",
                gen.time(), n, gen.footsteps().size(), percentile(times, 0.5), percentile(times, 0.99),
                percentile(times, 1.0), gen.qpFailures(), saturated_ticks, s.solver.c_str(), gait::toString(s.tail),
                gen.controlSamples(), gen.previewSamples());
  summary << buf;
  std::printf("%s", buf);
  std::printf("wrote %s/{com.csv,footsteps.csv,swing.csv,config.yaml,summary.txt}\n", o.out.c_str());
  return kExitOk;  // failed solves were replaced by the shifted previous plan: counted in the summary
}

}  // namespace

void addGaitCommands(CLI::App& app, Job& job) {
  auto opt = std::make_shared<GaitOptions>();
  CLI::App* g = app.add_subcommand("gait", "IS-MPC gait generation from reference velocities (t,vx,vy,omega CSV)");
  g->add_option("--config", opt->config, "IS-MPC configuration (YAML)")->capture_default_str()->check(CLI::ExistingFile);
  g->add_option("--commands", opt->commands, "Command CSV with header t,vx,vy,omega (s, m/s, m/s, rad/s)")
      ->required()
      ->check(CLI::ExistingFile);
  g->add_option("--duration", opt->duration, "Duration to generate, s")->capture_default_str()->check(CLI::PositiveNumber);
  g->add_option("--out", opt->out, "Output folder")->capture_default_str();
  g->callback([&job, opt] { job = [opt] { return runGait(*opt); }; });
}

}  // namespace locoman::apps
