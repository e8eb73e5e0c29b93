// `locoman optimise SPEC --out DIR`: the offline whole-body trajectory optimisation of a motion specification;
// writes trajectory.csv, meta.yaml, check.txt (the independent checker's report) and trajectory.png.
// `locoman check DIR`: the independent checker on a trajectory folder.
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "apps/commands.hpp"
#include "locoman/io/motion_config.hpp"
#include "locoman/io/robot_config.hpp"
#include "locoman/offline/optimiser.hpp"
#include "locoman/trajectory/trajectory.hpp"
#include "locoman/verify/trajectory_checker.hpp"

#ifndef LOCOMAN_SCRIPTS_DIR
#define LOCOMAN_SCRIPTS_DIR "scripts"
#endif

namespace locoman::apps {

namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void onInterrupt(int /*signal*/) { g_interrupted = 1; }

std::string run(const std::string& command) {
  std::string out;
  FILE* p = popen(command.c_str(), "r");
  if (p == nullptr) return out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  pclose(p);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

std::string shellQuote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

/// The commit of the repository the specification lives in ("+dirty" with uncommitted changes).
std::string commitOf(const std::string& file) {
  const std::string dir = shellQuote(fs::absolute(file).parent_path().string());
  const std::string sha = run("git -C " + dir + " rev-parse HEAD 2>/dev/null");
  if (sha.empty()) return "unknown";
  const std::string dirty = run("git -C " + dir + " status --porcelain --untracked-files=no 2>/dev/null");
  return sha + (dirty.empty() ? "" : "+dirty");
}

struct OptimiseOptions {
  std::string spec;
  std::string out;
  std::string plot_script = std::string(LOCOMAN_SCRIPTS_DIR) + "/plot_trajectory.py";
  bool plot = true;
  bool check = true;
  std::string hessian;  // override
  double max_wall_time = 0.0;
};

/// Progress: a bar on a terminal, a plain line every 10 iterations otherwise.
class Progress {
 public:
  Progress(bool terminal, double tol) : terminal_(terminal), tol_(tol) {}
  bool operator()(const qp::NlpProgress& p) {
    if (first_inf_ < 0.0) first_inf_ = std::max(p.infeasibility, 10.0 * tol_);
    last_ = p;
    if (terminal_) {
      const double span = std::log10(first_inf_ / tol_);
      const double done = span > 0.0 ? std::clamp(std::log10(first_inf_ / std::max(p.infeasibility, tol_)) / span, 0.0, 1.0) : 1.0;
      const int width = 24, filled = static_cast<int>(std::lround(done * width));
      std::fprintf(stderr, "\r[%s%s] iter %4d  objective %.6e  infeasibility %.2e  %6.1f s ", std::string(filled, '#').c_str(),
                   std::string(width - filled, '-').c_str(), p.iteration, p.objective, p.infeasibility, p.elapsed);
      std::fflush(stderr);
    } else if (p.iteration % 10 == 0) {
      std::fprintf(stderr, "iter %d objective %.6e infeasibility %.2e elapsed %.1f s\n", p.iteration, p.objective,
                   p.infeasibility, p.elapsed);
    }
    return g_interrupted == 0;
  }
  void finish() const {
    if (terminal_) std::fprintf(stderr, "\n");
  }

 private:
  bool terminal_;
  double tol_;
  double first_inf_ = -1.0;
  qp::NlpProgress last_;
};

int runOptimise(const OptimiseOptions& o, const std::string& command_line) {
  io::MotionConfig config = io::loadMotionConfig(o.spec);
  offline::MotionSpec& spec = config.spec;
  if (!o.hessian.empty()) spec.solver.hessian = qp::hessianModeFromString(o.hessian);
  if (o.max_wall_time > 0.0) spec.solver.max_wall_time = o.max_wall_time;
  const model::RobotDescription& d = config.robot.description;
  offline::Provenance prov;
  prov.spec_file = o.spec;
  prov.spec_sha256 = offline::sha256File(o.spec);
  prov.robot_file = spec.robot_file;
  prov.robot_sha256 = offline::sha256File(spec.robot_file);
  prov.urdf_file = d.model.urdf_path;
  prov.urdf_sha256 = offline::sha256File(d.model.urdf_path);
  prov.home_file = d.home_posture_file;
  prov.home_sha256 = offline::sha256File(d.home_posture_file);
  prov.commit = commitOf(o.spec);
  prov.command = command_line;

  fs::create_directories(o.out);
  g_interrupted = 0;
  auto previous = std::signal(SIGINT, onInterrupt);
  Progress progress(isatty(fileno(stderr)) != 0, spec.solver.tol);
  std::fprintf(stderr, "locoman optimise %s: %s, Ipopt (%s Hessian)\n", spec.name.c_str(), offline::toString(spec.kind),
               qp::toString(spec.solver.hessian));
  offline::OptimisationResult r;
  try {
    r = offline::optimise(spec, *config.robot.model, d, prov, [&](const qp::NlpProgress& p) { return progress(p); });
  } catch (...) {
    std::signal(SIGINT, previous);
    progress.finish();
    throw;
  }
  std::signal(SIGINT, previous);
  progress.finish();
  const std::string csv = (fs::path(o.out) / "trajectory.csv").string();
  trajectory::writeTrajectoryCsv(csv, r.trajectory);
  std::ofstream(fs::path(o.out) / "meta.yaml") << offline::metaYaml(spec, r, prov);
  std::printf("status: %s (%s)\niterations: %d\nobjective: %.9g\nmax_violation: %.3g (%s)\nwall_time_s: %.2f\n"
              "variables: %d\nconstraints: %d\n",
              qp::toString(r.solve.status), r.solve.solver_status.c_str(), r.solve.iterations, r.solve.objective,
              r.solve.max_violation, r.solve.worst_row.c_str(), r.solve.wall_time, r.variables, r.constraints);
  if (!r.solve.converged()) std::printf("explanation: %s\n", r.solve.explanation.c_str());
  bool check_ok = true;
  if (o.check) {
    const verify::CheckReport report = verify::checkTrajectory(csv, config.robot.description, verify::CheckSettings{});
    std::ofstream(fs::path(o.out) / "check.txt") << report.text();
    check_ok = report.passed();
    std::printf("check: %s (%s)\n", check_ok ? "passed" : "FAILED", (fs::path(o.out) / "check.txt").c_str());
    if (!check_ok) std::printf("%s", report.failures().c_str());
  }
  if (o.plot) {
    const std::string cmd = "/usr/bin/python3 " + shellQuote(o.plot_script) + " " + shellQuote(o.out) + " >/dev/null 2>&1";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "locoman optimise: warning: the plot script %s failed (no trajectory.png)\n",
                   o.plot_script.c_str());
    }
  }
  std::printf("wrote %s/{trajectory.csv,meta.yaml%s%s}\n", o.out.c_str(), o.check ? ",check.txt" : "",
              o.plot ? ",trajectory.png" : "");
  if (g_interrupted != 0) std::fprintf(stderr, "locoman optimise: interrupted; the last iterate is kept, marked not converged\n");
  return r.solve.converged() && check_ok ? kExitOk : kExitFailed;
}

struct CheckOptions {
  std::string dir;
  std::string robot = "problems/icub/robot.yaml";
  double mu_low = 0.2;
};

int runCheck(const CheckOptions& o) {
  const io::Robot robot = io::loadRobot(o.robot);
  verify::CheckSettings s;
  s.friction_low = o.mu_low;
  const verify::CheckReport report = verify::checkTrajectory((fs::path(o.dir) / "trajectory.csv").string(), robot.description, s);
  std::printf("%s", report.text().c_str());
  return report.passed() ? kExitOk : kExitFailed;
}

}  // namespace

void addOfflineCommands(CLI::App& app, Job& job) {
  auto opt = std::make_shared<OptimiseOptions>();
  auto line = std::make_shared<std::string>();
  CLI::App* c = app.add_subcommand("optimise",
                                   "Pre-optimise a task trajectory (whole-body collocation, Ipopt) from a motion "
                                   "specification; exit 1 when not converged or the checker fails");
  c->add_option("spec", opt->spec, "Motion specification (YAML, problems/<robot>/motions/)")->required()->check(CLI::ExistingFile);
  c->add_option("--out", opt->out, "Output folder (trajectory.csv, meta.yaml, check.txt, trajectory.png)")->required();
  c->add_option("--hessian", opt->hessian, "Override the specification's Hessian: limited_memory | gauss_newton");
  c->add_option("--max-wall-time", opt->max_wall_time, "Override the specification's wall-time limit, s");
  c->add_flag("!--no-plot", opt->plot, "Do not draw trajectory.png");
  c->add_flag("!--no-check", opt->check, "Do not run the independent checker");
  c->add_option("--plot-script", opt->plot_script, "The plot script")->capture_default_str();
  c->callback([&job, opt, line, &app] {
    std::string l = "locoman optimise " + opt->spec + " --out " + opt->out;
    if (!opt->hessian.empty()) l += " --hessian " + opt->hessian;
    *line = l;
    (void)app;
    job = [opt, line] { return runOptimise(*opt, *line); };
  });

  auto copt = std::make_shared<CheckOptions>();
  CLI::App* k = app.add_subcommand("check",
                                   "Check a trajectory folder independently of the optimiser (full rigid-body "
                                   "dynamics, contact wrench feasibility, ZMP margin, limits, drift, self-collision, "
                                   "mass); exit 1 when a check fails");
  k->add_option("dir", copt->dir, "Trajectory folder (trajectory.csv)")->required()->check(CLI::ExistingDirectory);
  k->add_option("--robot", copt->robot, "Robot specification (sole geometry, URDF)")->capture_default_str()->check(CLI::ExistingFile);
  k->add_option("--mu-low", copt->mu_low, "The lower friction coefficient checked")->capture_default_str();
  k->callback([&job, copt] { job = [copt] { return runCheck(*copt); }; });
}

}  // namespace locoman::apps
