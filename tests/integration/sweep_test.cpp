// `locoman sweep` with the local backend, end to end on tiny sweeps of `locoman gait` (a 3 s gait runs in about
// 0.1 s): every case run once, the results table equal to the cases run by hand from configurations the test
// writes itself (an independent text substitution of the base file), resume after a SIGKILL skips the finished
// cases, a changed specification invalidates only the cases it changed, a failing case is reported with its log,
// and bad specifications are errors with sweep.yaml's line before any case runs.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "locoman/sweep/spec.hpp"
#include "test_paths.hpp"

namespace {

namespace fs = std::filesystem;
using locoman::testing::binaryPath;
using locoman::testing::sourcePath;

std::string readFile(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

struct Result {
  int code;
  std::string out;
};

// Runs a shell command; returns its exit code and its stdout+stderr.
Result sh(const std::string& cmd) {
  const std::string log = binaryPath("tests/sweep/last_command.log");
  const int rc = std::system((cmd + " > " + log + " 2>&1").c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, readFile(log)};
}

std::vector<std::map<std::string, std::string>> readCsv(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::getline(f, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) header.push_back(c);
  }
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::map<std::string, std::string> r;
    std::size_t i = 0;
    for (std::string c; std::getline(ss, c, ',');) r[header.at(i++)] = c;
    for (; i < header.size(); ++i) r[header[i]] = "";
    rows.push_back(r);
  }
  return rows;
}

const std::string kCli = LOCOMAN_CLI;

class SweepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = binaryPath("tests/sweep/") + ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(root_);
    fs::create_directories(root_ / "exp");
    std::ofstream(root_ / "commands.csv") << "t,vx,vy,omega\n0,0.1,0,0\n";
  }
  void writeSpec(const std::string& body) { std::ofstream(root_ / "exp/sweep.yaml") << body; }
  std::string base() const { return sourcePath("problems/icub/ismpc.yaml"); }
  std::string header(const std::string& duration = "3") const {
    return "schema_version: 1\njob: gait\nconfig: " + base() + "\nflags: {commands: ../commands.csv, duration: " + duration + "}\n";
  }
  Result sweep(const std::string& args) {
    return sh(kCli + " sweep " + args + " " + (root_ / "exp").string() + " --out " + (root_ / "out").string());
  }
  fs::path root_;
};

// The effective configuration written independently: the base file's text with one line's value replaced, its
// relative robot reference made absolute.
std::string handConfig(const std::string& base, const std::map<std::string, std::string>& line_values) {
  std::istringstream in(readFile(base));
  std::string out;
  for (std::string line; std::getline(in, line);) {
    for (const auto& [key, value] : line_values) {
      const std::regex re("^(\\s*" + key + ":\\s*)[^#\\s]+(.*)$");
      line = std::regex_replace(line, re, "$01" + value + "$02");  // two-digit groups: the value may start with a digit
    }
    line = std::regex_replace(line, std::regex("^robot: robot.yaml"), "robot: " + sourcePath("problems/icub/robot.yaml"));
    out += line + "\n";
  }
  return out;
}

TEST_F(SweepTest, LocalResultsEqualTheCasesRunByHand) {
  writeSpec(header() +
            "parameters:\n"
            "  - key: timing.nominal_step_duration\n"
            "    values: [0.6, 0.9]\n"
            "  - key: mpc.tail\n"
            "    values: [truncated, anticipative]\n"
            "metrics: [footsteps, qp_failures, saturated_ticks, tail, solve_time_us.median]\n");
  const Result r = sweep("run --jobs 2");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto rows = readCsv(root_ / "out/results.csv");
  ASSERT_EQ(rows.size(), 4u);
  std::set<std::string> footsteps;
  for (const auto& row : rows) {
    SCOPED_TRACE("case " + row.at("case"));
    EXPECT_EQ(row.at("status"), "ok");
    const fs::path dir = root_ / "out" / row.at("dir");
    // Each case ran exactly once: one status, one log.
    EXPECT_TRUE(fs::exists(dir / "status.txt"));
    EXPECT_EQ(row.at("tail"), row.at("mpc.tail"));  // the job reports the tail it ran with
    // By hand.
    const fs::path hand = root_ / ("hand_" + row.at("case"));
    fs::create_directories(hand);
    std::ofstream(hand / "ismpc.yaml") << handConfig(base(), {{"nominal_step_duration", row.at("timing.nominal_step_duration")},
                                                              {"tail", row.at("mpc.tail")}});
    const Result h = sh(kCli + " gait --config " + (hand / "ismpc.yaml").string() + " --commands " +
                        (root_ / "commands.csv").string() + " --duration 3 --out " + hand.string());
    ASSERT_EQ(h.code, 0) << h.out;
    const auto m = locoman::sweep::parseSummary(readFile(hand / "summary.txt"));
    for (const std::string k : {"footsteps", "qp_failures", "saturated_ticks", "tail"}) EXPECT_EQ(row.at(k), m.at(k)) << k;
    EXPECT_FALSE(row.at("solve_time_us.median").empty());
    // The trajectories themselves agree byte for byte.
    EXPECT_EQ(readFile(dir / "com.csv"), readFile(hand / "com.csv"));
    EXPECT_EQ(readFile(dir / "footsteps.csv"), readFile(hand / "footsteps.csv"));
    footsteps.insert(readFile(dir / "footsteps.csv"));
  }
  // Control: the parameters took effect (every case planned different footsteps).
  EXPECT_EQ(footsteps.size(), 4u);
  // Every metric name the gait job is said to report is in a real summary, and nothing else.
  const auto real = locoman::sweep::parseSummary(readFile(root_ / "out" / rows[0].at("dir") / "summary.txt"));
  std::set<std::string> keys, listed;
  for (const auto& [k, v] : real) keys.insert(k);
  for (const auto& k : locoman::sweep::jobInfo("gait").metrics) listed.insert(k);
  EXPECT_EQ(keys, listed);
  // status and collect agree; a second run skips everything.
  const Result st = sweep("status");
  EXPECT_EQ(st.code, 0) << st.out;
  EXPECT_NE(st.out.find("4 cases, 4 ok, 0 failed, 0 not run"), std::string::npos) << st.out;
  const Result again = sweep("run --jobs 2");
  EXPECT_EQ(again.code, 0);
  EXPECT_NE(again.out.find("ran 0, skipped 4"), std::string::npos) << again.out;
}

TEST_F(SweepTest, ResumeAfterKillSkipsFinishedCasesAndAChangedSpecInvalidatesOnlyItsCases) {
  const std::string spec_text = header("3") +
                                "parameters:\n"
                                "  - key: mpc.beta\n"
                                "    grid: {from: 100, to: 100000, count: 8, log: true}\n"
                                "metrics: [footsteps, qp_failures]\n";
  writeSpec(spec_text);
  // Start the runner with one job at a time and SIGKILL it once two cases have finished.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string exp = (root_ / "exp").string(), out = (root_ / "out").string();
    freopen((root_ / "first_run.log").c_str(), "w", stderr);
    execl(kCli.c_str(), kCli.c_str(), "sweep", "run", exp.c_str(), "--out", out.c_str(), "--jobs", "1",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  auto finished = [&] {
    int n = 0;
    if (!fs::exists(root_ / "out/cases")) return 0;
    for (const auto& d : fs::directory_iterator(root_ / "out/cases")) n += fs::exists(d.path() / "status.txt") ? 1 : 0;
    return n;
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  int ws = 0;
  bool exited = false;
  while (finished() < 2 && std::chrono::steady_clock::now() < deadline && !exited) {
    exited = waitpid(pid, &ws, WNOHANG) == pid;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!exited) {
    kill(pid, SIGKILL);
    waitpid(pid, &ws, 0);
  }
  const int done = finished();
  ASSERT_GE(done, 2);
  if (done == 8) GTEST_SKIP() << "the sweep finished before it could be killed";
  std::map<std::string, fs::file_time_type> stamps;
  for (const auto& d : fs::directory_iterator(root_ / "out/cases")) {
    if (fs::exists(d.path() / "status.txt")) stamps[d.path().filename().string()] = fs::last_write_time(d.path() / "status.txt");
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const Result r = sweep("run --jobs 2 --no-progress");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ran " + std::to_string(8 - done) + ", skipped " + std::to_string(done)), std::string::npos) << r.out;
  for (const auto& [name, t] : stamps) EXPECT_EQ(fs::last_write_time(root_ / "out/cases" / name / "status.txt"), t) << name;
  const auto rows = readCsv(root_ / "out/results.csv");
  ASSERT_EQ(rows.size(), 8u);
  for (const auto& row : rows) EXPECT_EQ(row.at("status"), "ok");
  // Change the grid's upper end: the first case (beta = 100) keeps its value and its result, the others rerun.
  std::string changed = spec_text;
  changed.replace(changed.find("to: 100000"), 10, "to: 200000");
  writeSpec(changed);
  const Result c = sweep("run --jobs 2 --no-progress");
  ASSERT_EQ(c.code, 0) << c.out;
  EXPECT_NE(c.out.find("ran 7, skipped 1"), std::string::npos) << c.out;
  EXPECT_NE(readFile(root_ / "out/cases/0007/input.yaml").find("beta: 200000"), std::string::npos);
}

TEST_F(SweepTest, SigintStopsTheRunningCasesAndLeavesThemUnfinished) {
  writeSpec(header("20") + "parameters:\n  - key: mpc.beta\n    values: [1.0e3, 1.0e4, 1.0e5, 1.0e6]\nmetrics: [footsteps]\n");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string exp = (root_ / "exp").string(), out = (root_ / "out").string();
    freopen((root_ / "run.log").c_str(), "w", stderr);
    execl(kCli.c_str(), kCli.c_str(), "sweep", "run", exp.c_str(), "--out", out.c_str(), "--jobs", "2",
          static_cast<char*>(nullptr));
    _exit(127);
  }
  // Interrupt once both first cases have started (their logs exist).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!(fs::exists(root_ / "out/cases/0000/stdout.log") && fs::exists(root_ / "out/cases/0001/stdout.log")) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(pid, SIGINT);
  int ws = 0;
  waitpid(pid, &ws, 0);
  ASSERT_TRUE(WIFEXITED(ws));
  EXPECT_EQ(WEXITSTATUS(ws), 130) << readFile(root_ / "run.log");
  // The running cases were stopped: no status appears later, and the cases not started never started.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int finished = 0;
  for (const auto& d : fs::directory_iterator(root_ / "out/cases")) finished += fs::exists(d.path() / "status.txt") ? 1 : 0;
  EXPECT_LT(finished, 4);
  EXPECT_FALSE(fs::exists(root_ / "out/cases/0003/stdout.log"));
  const Result r = sweep("run --jobs 2 --no-progress");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("ran " + std::to_string(4 - finished) + ", skipped " + std::to_string(finished)), std::string::npos) << r.out;
}

TEST_F(SweepTest, AFailingCaseIsReportedWithItsLog) {
  // --duration 0 passes the specification (flags are the job's to check) and fails in the job (exit 2).
  writeSpec("schema_version: 1\njob: gait\nconfig: " + base() + "\nflags: {commands: ../commands.csv}\n"
            "parameters:\n  - flag: duration\n    values: [2, 0]\nmetrics: [footsteps]\n");
  const Result r = sweep("run --no-progress");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_NE(r.out.find("1 ok, 1 failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("case 1 exit 2 --duration=0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("cases/0001/stderr.log"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| --duration"), std::string::npos) << r.out;  // the end of the job's own error message
  const auto rows = readCsv(root_ / "out/results.csv");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows.at(0).at("status"), "ok");
  EXPECT_EQ(rows.at(1).at("status"), "failed");
  EXPECT_EQ(rows.at(1).at("exit_code"), "2");
  // Re-submitted alone.
  const Result again = sweep("run --retry-failed --no-progress");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("ran 1, skipped 1"), std::string::npos) << again.out;
}

// The case timeout (`timeout:` in sweep.yaml). Case 1 reads its commands from a FIFO that nobody writes to, so it
// blocks in open() on any host, however fast; the other two are 2 s gaits (0.1-0.3 s each here, far under the
// 5 s timeout on a 4x slower, loaded host). The blocked case is killed at the timeout and fails with SIGKILL's
// status and the runner's note in its log; the others run to their end, ok, with their metrics; the same holds
// for the path a Slurm task takes (`sweep task`, runCaseBlocking).
TEST_F(SweepTest, ACaseOverTheTimeoutIsKilledAndFailsTheOthersAreUnaffected) {
  ASSERT_EQ(mkfifo((root_ / "blocked.csv").c_str(), 0644), 0) << std::strerror(errno);
  std::ofstream(root_ / "commands2.csv") << "t,vx,vy,omega\n0,0.05,0,0\n";
  writeSpec("schema_version: 1\njob: gait\nconfig: " + base() + "\nflags: {duration: 2}\n"
            "parameters:\n  - flag: commands\n    values: [../commands.csv, ../blocked.csv, ../commands2.csv]\n"
            "metrics: [footsteps, qp_failures]\ntimeout: 5\n");
  const auto t0 = std::chrono::steady_clock::now();
  const Result r = sweep("run --jobs 2");  // not a terminal: a progress line per finished case
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_GE(wall, 5.0);  // the runner waited for the deadline (and returned: the case did not block it)
  EXPECT_NE(r.out.find("2 ok, 1 failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("case 0001 FAILED (exit 137, killed at the timeout)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("killed after the timeout of 5 s"), std::string::npos) << r.out;  // status shows the log
  const auto rows = readCsv(root_ / "out/results.csv");
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows.at(1).at("status"), "failed");
  EXPECT_EQ(rows.at(1).at("exit_code"), std::to_string(128 + SIGKILL));
  EXPECT_GE(std::stod(rows.at(1).at("wall_time_s")), 5.0);
  EXPECT_EQ(rows.at(1).at("footsteps"), "");  // it never wrote a summary
  std::set<std::string> footsteps;
  for (const int i : {0, 2}) {
    SCOPED_TRACE("case " + std::to_string(i));
    EXPECT_EQ(rows.at(i).at("status"), "ok");
    EXPECT_EQ(rows.at(i).at("exit_code"), "0");
    // Its wall time is recorded as shorter than the killed case's (same run; not a bound on the host's speed: a case
    // over 5 s would have been killed, and its status above says it was not).
    EXPECT_LT(std::stod(rows.at(i).at("wall_time_s")), std::stod(rows.at(1).at("wall_time_s")));
    EXPECT_FALSE(rows.at(i).at("footsteps").empty());
    EXPECT_EQ(rows.at(i).at("qp_failures"), "0");
    EXPECT_EQ(readFile(root_ / "out" / rows.at(i).at("dir") / "stderr.log").find("timeout"), std::string::npos);
    footsteps.insert(readFile(root_ / "out" / rows.at(i).at("dir") / "footsteps.csv"));
  }
  EXPECT_EQ(footsteps.size(), 2u);  // two different walks, both complete
  // A killed case is finished (failed): the next run skips it.
  const Result again = sweep("run --no-progress");
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.out.find("ran 0, skipped 3"), std::string::npos) << again.out;
  // The Slurm task's path: the same case run by `sweep task` is killed at the same timeout.
  const fs::path blocked = root_ / "out" / rows.at(1).at("dir");
  const Result task = sh(kCli + " sweep task --case " + blocked.string());
  EXPECT_EQ(task.code, 1) << task.out;
  EXPECT_NE(task.out.find("exit 137"), std::string::npos) << task.out;
  EXPECT_NE(readFile(blocked / "status.txt").find("exit_code 137"), std::string::npos);
  EXPECT_NE(readFile(blocked / "stderr.log").find("killed after the timeout of 5 s"), std::string::npos);
}

struct BadSpec {
  const char* name;
  std::string body;     // after the header
  int line;             // expected line in sweep.yaml
  const char* message;  // expected part of the message
};

TEST_F(SweepTest, BadSpecificationsAreErrorsBeforeAnyCaseRuns) {
  const std::vector<BadSpec> bad = {
      {"unknown key path", "parameters:\n  - key: mpc.betta\n    values: [1, 2]\nmetrics: [footsteps]\n", 6,
       "'mpc.betta' is not a key of"},
      {"key below a value", "parameters:\n  - key: mpc.beta.x\n    values: [1, 2]\nmetrics: [footsteps]\n", 6,
       "is a value"},
      {"empty grid", "parameters:\n  - key: mpc.beta\n    grid: {from: 1, to: 2, count: 0}\nmetrics: [footsteps]\n", 7,
       "empty grid"},
      {"empty list", "parameters:\n  - key: mpc.beta\n    values: []\nmetrics: [footsteps]\n", 7, "empty list"},
      {"metric not reported", "parameters:\n  - key: mpc.beta\n    values: [1]\nmetrics: [footsteps, zmp_margin]\n", 8,
       "does not report 'zmp_margin'"},
      {"unknown flag", "parameters:\n  - flag: recording\n    values: [a]\nmetrics: [footsteps]\n", 6,
       "has no flag --recording"},
      {"unknown key", "parameters:\n  - key: mpc.beta\n    values: [1]\n    vales: [2]\nmetrics: [footsteps]\n", 8,
       "vales"},
      {"invalid value for the job", "parameters:\n  - key: mpc.tail\n    values: [periodic, sideways]\nmetrics: [footsteps]\n",
       6, "case 1 (mpc.tail = sideways) is not a valid gait configuration"},
  };
  for (const BadSpec& b : bad) {
    SCOPED_TRACE(b.name);
    fs::remove_all(root_ / "out");
    writeSpec(header() + b.body);
    const Result r = sweep("run");
    EXPECT_EQ(r.code, 2) << r.out;
    EXPECT_NE(r.out.find("sweep.yaml:" + std::to_string(b.line) + ":"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find(b.message), std::string::npos) << r.out;
    // Nothing ran.
    bool ran = false;
    if (fs::exists(root_ / "out/cases")) {
      for (const auto& d : fs::directory_iterator(root_ / "out/cases")) ran |= fs::exists(d.path() / "stdout.log");
    }
    EXPECT_FALSE(ran);
  }
}

// Every shipped sweep and a sweep of each other job prepares and validates (--dry-run: the job's own reader reads
// the effective configurations, so the rewritten file references must resolve).
TEST_F(SweepTest, ShippedSweepsAndEveryJobPrepare) {
  for (const std::string name : {"ismpc_robustness", "stabilizer_margins", "qp_solvers", "qp_maros_meszaros", "gait_timing"}) {
    const Result r = sh(kCli + " sweep run " + sourcePath("experiments/" + name) + " --dry-run --out " + (root_ / name).string());
    EXPECT_EQ(r.code, 0) << name << ": " << r.out;
    EXPECT_NE(r.out.find("cases prepared and validated"), std::string::npos) << r.out;
  }
  const std::vector<std::pair<std::string, std::string>> jobs = {
      {"run", "config: " + sourcePath("problems/icub/pick_box.yaml") + "\nparameters:\n  - key: duration\n    values: [10, 20]\n"
              "metrics: [fell, walked_back_m, object_lifted]\n"},
      {"optimise", "config: " + sourcePath("problems/icub/motions/foot_spread_left.yaml") +
                       "\nparameters:\n  - key: spread_distance\n    values: [0.04, 0.06]\nmetrics: [converged, iterations]\n"}};
  for (const auto& [job, body] : jobs) {
    writeSpec("schema_version: 1\njob: " + job + "\n" + body);
    const Result r = sweep("run --dry-run");
    EXPECT_EQ(r.code, 0) << job << ": " << r.out;
    EXPECT_NE(readFile(root_ / "out/cases/0001/command.txt").find(job == "optimise" ? "--no-plot" : "input.yaml"), std::string::npos);
    fs::remove_all(root_ / "out");
  }
}

// Flattens a YAML document into dotted keys (maps and sequences alike), independently of the sweep's own reader.
void flatten(const YAML::Node& n, const std::string& prefix, std::set<std::string>& keys) {
  if (n.IsMap()) {
    for (const auto& kv : n) flatten(kv.second, (prefix.empty() ? "" : prefix + ".") + kv.first.as<std::string>(), keys);
  } else if (n.IsSequence()) {
    for (std::size_t i = 0; i < n.size(); ++i) flatten(n[i], prefix + "." + std::to_string(i), keys);
  } else {
    keys.insert(prefix);
  }
}

// The metric lists of `sim walk`, `sim retarget`, `run` and `optimise` (src/sweep/jobs.cpp) against the summaries of
// real runs of those jobs (1 s closed loops, a 21-knot foot spread without its checker, which a grid this coarse fails), through a sweep asking for every listed metric:
// each metric the list says is always reported has a value in results.csv, and each key the real summary has is
// in the list (always or sometimes). Not listed on purpose: the run's `switch:` lines (a log of the switches) and
// optimise's provenance (motion, command, commit, file hashes, solver options, libraries, seat box).
TEST_F(SweepTest, TheJobsMetricListsMatchTheirRealSummaries) {
  struct JobCase {
    std::string job, config, flags, parameter;
    std::set<std::string> not_metrics;  // prefixes of keys the list leaves out on purpose
  };
  const std::string fs_spec = (root_ / "foot_spread.yaml").string();
  {  // the shipped foot spread at a 0.2 s knot interval (21 knots instead of 101)
    std::string text = readFile(sourcePath("problems/icub/motions/foot_spread_left.yaml"));
    text = std::regex_replace(text, std::regex("\nknot_interval: 0.04"), "\nknot_interval: 0.2");
    text = std::regex_replace(text, std::regex("\nrobot: ../robot.yaml"), "\nrobot: " + sourcePath("problems/icub/robot.yaml"));
    std::ofstream(fs_spec) << text;
  }
  const std::vector<JobCase> jobs = {
      {"sim walk", sourcePath("problems/icub/walk.yaml"),
       "{commands: " + sourcePath("problems/icub/commands/straight.csv") + "}", "  - flag: duration\n    values: [1]\n", {}},
      {"sim retarget", sourcePath("problems/icub/retarget.yaml"),
       "{recording: " + sourcePath("data/xsens_recordings/N-squat") + "}", "  - flag: duration\n    values: [1]\n", {}},
      {"run", sourcePath("problems/icub/pick_box.yaml"), "{}", "  - key: duration\n    values: [1]\n", {"switch"}},
      {"optimise", fs_spec, "{no-check: true}", "  - key: spread_distance\n    values: [0.06]\n",
       {"schema_version", "motion", "kind", "command", "commit", "generated_utc", "spec.", "robot.", "urdf.",
        "home_posture.", "solver.", "explanation", "libraries.", "seat_box"}},
  };
  for (const JobCase& j : jobs) {
    SCOPED_TRACE(j.job);
    const auto& info = locoman::sweep::jobInfo(j.job);
    std::string metrics;
    for (const auto& m : info.metrics) metrics += (metrics.empty() ? "" : ", ") + m;
    for (const auto& m : info.optional_metrics) metrics += ", " + m;
    fs::remove_all(root_ / "out");
    writeSpec("schema_version: 1\njob: " + j.job + "\nconfig: " + j.config + "\nflags: " + j.flags + "\nparameters:\n" +
              j.parameter + "metrics: [" + metrics + "]\n");
    const Result r = sweep("run --no-progress");
    ASSERT_EQ(r.code, 0) << r.out;
    const auto rows = readCsv(root_ / "out/results.csv");
    ASSERT_EQ(rows.size(), 1u);
    for (const auto& m : info.metrics) EXPECT_FALSE(rows[0].at(m).empty()) << "listed but not reported: " << m;
    const fs::path dir = root_ / "out" / rows[0].at("dir");
    std::set<std::string> real;
    if (j.job == "optimise") {
      flatten(YAML::LoadFile((dir / "meta.yaml").string()), "", real);
    } else {
      for (const auto& [k, v] : locoman::sweep::parseSummary(readFile(dir / "summary.txt"))) real.insert(k);
    }
    std::set<std::string> listed(info.metrics.begin(), info.metrics.end());
    listed.insert(info.optional_metrics.begin(), info.optional_metrics.end());
    int checked = 0;
    for (const auto& k : real) {
      bool skip = false;
      for (const auto& p : j.not_metrics) skip |= k == p || (p.back() == '.' && k.rfind(p, 0) == 0);
      if (skip) continue;
      ++checked;
      EXPECT_TRUE(listed.count(k) == 1) << "reported but not listed: " << k;
    }
    EXPECT_GE(checked, static_cast<int>(info.metrics.size()));
  }
}

TEST(SweepSummary, ParsesEveryFormatTheJobsWrite) {
  const auto m = locoman::sweep::parseSummary(
      "# header\nduration_s 3.000\nsolve_time_us median 41.0 p99 80.5 max 99.0\nfell: no\ndisplacement_m: [0.5, -0.01]\n"
      "switch: t 1 s, standing -> walking\nsolver=ipm solved=16/17 eps=1e-06 (shift 10 ms) shifted_geometric_mean_ms=2.5\n");
  EXPECT_EQ(m.at("duration_s"), "3.000");
  EXPECT_EQ(m.at("solve_time_us.p99"), "80.5");
  EXPECT_EQ(m.at("fell"), "0");
  EXPECT_EQ(m.at("displacement_m.1"), "-0.01");
  EXPECT_EQ(m.at("solved"), "16");
  EXPECT_EQ(m.at("solved.total"), "17");
  EXPECT_EQ(m.at("shifted_geometric_mean_ms"), "2.5");
  EXPECT_EQ(m.at("solver"), "ipm");
}

}  // namespace
