// `locoman optimise` and `locoman check` end to end: a motion optimised from its specification reproduces the
// committed trajectory byte for byte (Ipopt and MUMPS are deterministic), plain progress lines when not on a
// terminal, bad input exits 2 with file:line, Ctrl-C stops cleanly and keeps the last iterate marked not
// converged, the checker's exit code follows its verdict.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include "test_paths.hpp"

namespace {

namespace fs = std::filesystem;

std::string src(const std::string& rel) { return std::string(LOCOMAN_SOURCE_DIR) + "/" + rel; }
std::string work(const std::string& rel) {
  const fs::path p = fs::path(LOCOMAN_BINARY_DIR) / "tests" / "offline_cli" / rel;
  fs::create_directories(p.parent_path());
  return p.string();
}

std::string readAll(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Runs the CLI in the source folder (relative paths as the regenerate script uses them); returns the exit code.
int run(const std::string& args, const std::string& out, const std::string& err) {
  const std::string cmd = "cd " + std::string(LOCOMAN_SOURCE_DIR) + " && " + LOCOMAN_CLI + " " + args + " >" + out +
                          " 2>" + err;
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

/// Everything but the lines that name when or where it was made.
std::string withoutVolatileLines(const std::string& text) {
  std::istringstream in(text);
  std::string out, line;
  while (std::getline(in, line)) {
    if (line.rfind("generated_utc", 0) == 0 || line.rfind("command", 0) == 0 || line.rfind("# locoman check", 0) == 0 ||
        line.rfind("wall_time_s", 0) == 0 || line.rfind("setup_time_s", 0) == 0 || line.rfind("commit", 0) == 0) {
      continue;
    }
    out += line + "\n";
  }
  return out;
}

TEST(OfflineCli, OptimiseReproducesTheCommittedTrajectory) {
  const std::string dir = work("sit_to_stand");
  fs::remove_all(dir);
  const int rc = run("optimise problems/icub/motions/sit_to_stand.yaml --out " + dir + " --no-plot", work("o1.out"),
                     work("o1.err"));
  const std::string out = readAll(work("o1.out")), err = readAll(work("o1.err"));
  ASSERT_EQ(rc, 0) << out << err;
  EXPECT_NE(err.find("\niter 0 objective "), std::string::npos) << err;  // plain lines: stderr is not a terminal
  EXPECT_EQ(err.find('\r'), std::string::npos);
  EXPECT_NE(out.find("status: converged"), std::string::npos) << out;
  EXPECT_NE(out.find("check: passed"), std::string::npos) << out;
  const std::string committed = src("trajectories/icub/sit_to_stand");
  EXPECT_EQ(readAll(dir + "/trajectory.csv"), readAll(committed + "/trajectory.csv"));
  EXPECT_EQ(withoutVolatileLines(readAll(dir + "/check.txt")), withoutVolatileLines(readAll(committed + "/check.txt")));
  const std::string meta = readAll(dir + "/meta.yaml");
  for (const char* key : {"commit: ", "spec: {file: ", "urdf: {file: ", "solver:\n  name: ipopt", "status: converged",
                          "iterations: ", "objective: ", "max_violation: ", "wall_time_s: ", "libraries:", "  dart: ",
                          "seat_box: {centre: [-0.2, 0, 0.105], size: [0.25, 0.3, 0.21], top: 0.21}"}) {
    EXPECT_NE(meta.find(key), std::string::npos) << key;
  }
}

TEST(OfflineCli, BadInputExitsTwoWithFileAndLine) {
  const std::string spec = work("bad.yaml");
  std::string text = readAll(src("problems/icub/motions/foot_spread_left.yaml"));
  text.replace(text.find("robot: ../robot.yaml"), 20, "robot: " + src("problems/icub/robot.yaml"));
  text.replace(text.find("spread_distance: 0.06"), 21, "spread_distance: .nan");
  std::ofstream(spec) << text;
  const int rc = run("optimise " + spec + " --out " + work("bad_out"), work("o2.out"), work("o2.err"));
  EXPECT_EQ(rc, 2);
  const std::string err = readAll(work("o2.err"));
  EXPECT_NE(err.find("bad.yaml:10: spread_distance"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(work("bad_out") + "/trajectory.csv"));
  EXPECT_EQ(run("check " + work("no_such_folder"), work("o3.out"), work("o3.err")), 2);
}

TEST(OfflineCli, CtrlCStopsCleanlyAndKeepsTheLastIterateMarkedNotConverged) {
  const std::string dir = work("interrupted");
  fs::remove_all(dir);
  int err_pipe[2];
  ASSERT_EQ(pipe(err_pipe), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    dup2(err_pipe[1], STDERR_FILENO);
    close(err_pipe[0]);
    if (FILE* null = std::fopen("/dev/null", "w")) dup2(fileno(null), STDOUT_FILENO);
    if (chdir(LOCOMAN_SOURCE_DIR) != 0) _exit(99);
    const std::string out = dir;
    execl(LOCOMAN_CLI, LOCOMAN_CLI, "optimise", "problems/icub/motions/stand_up.yaml", "--out", out.c_str(),
          "--no-plot", static_cast<char*>(nullptr));
    _exit(98);
  }
  close(err_pipe[1]);
  // Interrupt once the solve reports its first iteration (deterministic whatever the host's speed).
  std::string err;
  char buf[256];
  bool sent = false;
  for (ssize_t n; (n = read(err_pipe[0], buf, sizeof buf)) > 0;) {
    err.append(buf, static_cast<size_t>(n));
    if (!sent && err.find("iter 0 objective") != std::string::npos) {
      kill(pid, SIGINT);
      sent = true;
    }
  }
  close(err_pipe[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(sent) << err;
  ASSERT_TRUE(WIFEXITED(status)) << "killed by the signal instead of stopping cleanly";
  EXPECT_EQ(WEXITSTATUS(status), 1);
  EXPECT_NE(err.find("interrupted; the last iterate is kept, marked not converged"), std::string::npos) << err;
  const std::string meta = readAll(dir + "/meta.yaml");
  EXPECT_NE(meta.find("status: interrupted"), std::string::npos) << meta;
  EXPECT_NE(meta.find("converged: false"), std::string::npos) << meta;
  EXPECT_NE(meta.find("solver_status: User_Requested_Stop"), std::string::npos) << meta;
  EXPECT_GT(readAll(dir + "/trajectory.csv").size(), 10000u);
}

TEST(OfflineCli, CheckExitsByItsVerdict) {
  EXPECT_EQ(run("check trajectories/icub/foot_spread_left", work("c1.out"), work("c1.err")), 0);
  EXPECT_NE(readAll(work("c1.out")).find("verdict: passed"), std::string::npos);
  // The same trajectory three times faster: dynamically infeasible.
  std::string text = readAll(src("trajectories/icub/foot_spread_left/trajectory.csv"));
  text.replace(text.find("# knot_interval: 0.04"), 21, "# knot_interval: 0.01");
  std::istringstream in(text);
  std::string fast, line;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] != '#' && line[0] != 't') {
      const auto c = line.find(',');
      const double t = std::stod(line.substr(0, c)) / 4.0;
      std::ostringstream o;
      o.precision(12);
      o << t;
      line = o.str() + line.substr(c);
    }
    fast += line + "\n";
  }
  fs::create_directories(work("fast"));
  std::ofstream(work("fast") + "/trajectory.csv") << fast;
  EXPECT_EQ(run("check " + work("fast"), work("c2.out"), work("c2.err")), 1) << readAll(work("c2.err"));
  EXPECT_NE(readAll(work("c2.out")).find("verdict: FAILED"), std::string::npos);
}

}  // namespace
