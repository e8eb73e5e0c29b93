// The sweep runner's overhead per case (`locoman sweep run`, local backend, one job at a time) against the same-run
// reference of spawning the same command lines directly: posix_spawn + waitpid, one after the other, each in its
// case folder with its stdout and stderr in files (what running the cases by hand from a shell script does).
//
// One iteration is a whole sweep from scratch (read and validate sweep.yaml, write and validate the case folders,
// run the cases, write their status files and results.csv) and, in alternating order, the reference on an identical
// set of folders prepared once. Counters, per case:
//   sweep_median_us, direct_median_us (+ p99, max): the wall time of a sweep and of the reference divided by N
//   overhead_median_us (+ p99, max): (sweep - reference) / N, paired within each iteration
//   prepare_median_us: reading sweep.yaml and preparing the folders, the part of the overhead before any case runs
//   ratio: median over the iterations of sweep / reference
//   sweep_cpu_us_per_case, direct_cpu_us_per_case: this process's own CPU time (user + system, children not
//     counted: getrusage(RUSAGE_SELF)) per case, mean over the iterations -- the runner's work itself, which the
//     load of a shared host does not inflate the way it does wall time
// Two sweeps:
//   QpBenchTiny/20: `locoman qp bench` on one 2-variable QP (HS21), 20 cases: the job is little more than the
//     process start of locoman, so the ratio shows the runner's own cost against the cheapest job.
//   GaitKey/10: `locoman gait` 1 s walks with the footstep weight beta swept over 10 values: every case holds a
//     value no other case has, so every case's configuration is read by the gait's own reader (which loads the
//     robot) before anything runs -- the worst case of the validation (docs/sweeps.md, section 1).
// Run: build/ci/benchmarks/sweep_bench (about 2-4 min; it spawns about 120 processes).
#include <benchmark/benchmark.h>
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "bench_stats.hpp"
#include "locoman/sweep/runner.hpp"
#include "locoman/sweep/spec.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

/// This process's CPU time so far (user + system, all threads, children not counted), s.
double selfCpu() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

/// Runs the prepared cases' command lines directly, one at a time: posix_spawn in the case folder, stdout/stderr
/// into its logs, waitpid. Returns the number of cases that did not exit 0.
int spawnDirectly(const std::vector<locoman::sweep::PreparedCase>& cases) {
  int failed = 0;
  for (const auto& c : cases) {
    std::vector<std::string> args = c.argv;
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addchdir_np(&fa, c.dir.c_str());
    const std::string out = c.dir + "/stdout.log", err = c.dir + "/stderr.log";
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = 0;
    const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) throw std::runtime_error("posix_spawn failed");
    int ws = 0;
    while (waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
    }
    failed += (WIFEXITED(ws) && WEXITSTATUS(ws) == 0) ? 0 : 1;
  }
  return failed;
}

/// Writes experiment `name` (its sweep.yaml) under the benchmark's work folder and returns the folder.
fs::path writeExperiment(const std::string& name, int n) {
  const fs::path work = fs::path(LOCOMAN_BINARY_DIR) / "benchmarks/sweep_bench_work";
  const fs::path exp = work / name;
  fs::remove_all(exp);
  fs::create_directories(exp);
  const std::string src = LOCOMAN_SOURCE_DIR;
  std::ofstream y(exp / "sweep.yaml");
  y << "schema_version: 1\n";
  if (name == "QpBenchTiny") {
    const fs::path mm = work / "mm_tiny";
    fs::create_directories(mm);
    fs::copy_file(src + "/data/maros_meszaros/HS21.SIF", mm / "HS21.SIF", fs::copy_options::overwrite_existing);
    std::ifstream ref(src + "/data/maros_meszaros/maros_meszaros.csv");
    std::ofstream csv(mm / "reference.csv");
    std::string line;
    std::getline(ref, line);
    csv << line << "\n";
    while (std::getline(ref, line)) {
      if (line.rfind("HS21,", 0) == 0) csv << line << "\n";
    }
    y << "job: qp bench\nflags: {dir: " << mm.string() << ", solver: ipm}\nparameters:\n  - flag: max-iterations\n"
      << "    grid: {from: 100, to: " << 100 + n - 1 << ", count: " << n << ", integer: true}\n"
      << "metrics: [solved, shifted_geometric_mean_ms]\n";
  } else {
    y << "job: gait\nconfig: " << src << "/problems/icub/ismpc.yaml\nflags: {commands: " << src
      << "/problems/icub/commands/straight.csv, duration: 1}\nparameters:\n  - key: mpc.beta\n"
      << "    grid: {from: 1.0e3, to: 1.0e5, count: " << n << ", log: true}\n"
      << "metrics: [footsteps, qp_failures, solve_time_us.median]\n";
  }
  return exp;
}

void BM_SweepOverhead(benchmark::State& state, const std::string& name) {
  const int n = static_cast<int>(state.range(0));
  const fs::path exp = writeExperiment(name, n);
  const std::string exe = LOCOMAN_CLI;
  const fs::path out = exp.parent_path() / (name + "_out"), ref_out = exp.parent_path() / (name + "_ref");
  // The reference's folders: the same effective configurations and command lines (in other folders).
  fs::remove_all(ref_out);
  const auto ref_spec = locoman::sweep::loadSweepSpec(exp.string());
  const auto ref_cases = locoman::sweep::prepareCases(ref_spec, ref_out.string(), exe);
  locoman::sweep::RunOptions ro;
  ro.jobs = 1;
  ro.progress = false;
  locoman::bench::LatencyRecorder sweep_rec(64), direct_rec(64), overhead_rec(64), prepare_rec(64);
  std::vector<double> ratios;
  int failed = 0, iteration = 0;
  double sweep_cpu = 0.0, direct_cpu = 0.0;
  for (auto _ : state) {
    fs::remove_all(out);
    double sweep_s = 0.0, direct_s = 0.0, prepare_s = 0.0;
    auto runSweep = [&] {
      const double c0 = selfCpu();
      const auto t0 = Clock::now();
      const auto spec = locoman::sweep::loadSweepSpec(exp.string());
      const auto cases = locoman::sweep::prepareCases(spec, out.string(), exe);
      const auto t1 = Clock::now();
      const auto r = locoman::sweep::runLocal(spec, cases, out.string(), ro);
      sweep_s = seconds(t0, Clock::now());
      sweep_cpu += selfCpu() - c0;
      prepare_s = seconds(t0, t1);
      failed += r.counts.failed + r.counts.pending;
    };
    auto runDirect = [&] {
      const double c0 = selfCpu();
      const auto t0 = Clock::now();
      failed += spawnDirectly(ref_cases);
      direct_s = seconds(t0, Clock::now());
      direct_cpu += selfCpu() - c0;
    };
    if (iteration++ % 2 == 0) {
      runSweep();
      runDirect();
    } else {
      runDirect();
      runSweep();
    }
    sweep_rec.record(sweep_s / n);
    direct_rec.record(direct_s / n);
    prepare_rec.record(prepare_s / n);
    overhead_rec.record((sweep_s - direct_s) / n);
    ratios.push_back(sweep_s / direct_s);
  }
  sweep_rec.report(state, "sweep_");
  direct_rec.report(state, "direct_");
  overhead_rec.report(state, "overhead_");
  prepare_rec.report(state, "prepare_");
  std::sort(ratios.begin(), ratios.end());
  state.counters["ratio"] = ratios[ratios.size() / 2];
  state.counters["sweep_cpu_us_per_case"] = 1e6 * sweep_cpu / (n * iteration);
  state.counters["direct_cpu_us_per_case"] = 1e6 * direct_cpu / (n * iteration);
  state.counters["cases"] = n;
  state.counters["failed"] = failed;  // must be 0: a failing case would not be the same work in both
}

BENCHMARK_CAPTURE(BM_SweepOverhead, QpBenchTiny, std::string("QpBenchTiny"))->Arg(20)->Iterations(9)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SweepOverhead, GaitKey, std::string("GaitKey"))->Arg(10)->Iterations(7)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
