// The local runner (one process per case, N at once) and the Slurm backend (sbatch --array, squeue polling).
#include "locoman/sweep/runner.hpp"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "locoman/core/error.hpp"

namespace locoman::sweep {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

volatile std::sig_atomic_t g_stop = 0;
void onSignal(int) { g_stop = 1; }

/// Installs SIGINT/SIGTERM handlers for the run and restores the previous ones.
class SignalGuard {
 public:
  SignalGuard() {
    g_stop = 0;
    struct sigaction sa {};
    sa.sa_handler = onSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~SignalGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  SignalGuard(const SignalGuard&) = delete;
  SignalGuard& operator=(const SignalGuard&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

std::string hostName() {
  std::array<char, 256> h{};
  if (gethostname(h.data(), h.size() - 1) != 0) return "-";
  return h.data();
}

/// Starts a case's process: cwd its folder, stdout/stderr into its logs, killed if the runner dies.
pid_t spawn(const PreparedCase& c) {
  std::error_code ec;
  fs::remove(fs::path(c.dir) / "status.txt", ec);
  fs::remove(fs::path(c.dir) / "summary.txt", ec);
  std::vector<std::string> args = c.argv;
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out = c.dir + "/stdout.log", err = c.dir + "/stderr.log";
  const pid_t parent = getpid();
  const pid_t pid = fork();
  if (pid < 0) throw Error(std::string("fork failed: ") + std::strerror(errno));
  if (pid == 0) {
    prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (getppid() != parent) _exit(127);
    signal(SIGINT, SIG_DFL);
    signal(SIGTERM, SIG_DFL);
    sigset_t runner_blocked;  // the local runner blocks these to wait for them (sigtimedwait): not the job's
    sigemptyset(&runner_blocked);
    sigaddset(&runner_blocked, SIGCHLD);
    sigaddset(&runner_blocked, SIGINT);
    sigaddset(&runner_blocked, SIGTERM);
    sigprocmask(SIG_UNBLOCK, &runner_blocked, nullptr);
    setpgid(0, 0);  // a terminal's Ctrl-C reaches the runner only; it stops the cases itself
    if (chdir(c.dir.c_str()) != 0) _exit(127);
    const int o = open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0) _exit(127);
    dup2(o, 1);
    dup2(e, 2);
    close(o);
    close(e);
    execv(argv[0], argv.data());
    const char msg[] = "locoman sweep: cannot execute the job\n";
    (void)!write(2, msg, sizeof msg - 1);
    _exit(127);
  }
  return pid;
}

int exitCodeOf(int wstatus) {
  if (WIFEXITED(wstatus)) return WEXITSTATUS(wstatus);
  if (WIFSIGNALED(wstatus)) return 128 + WTERMSIG(wstatus);
  return 255;
}

std::string formatDuration(double s) {
  char b[32];
  if (s < 0) return "?";
  if (s < 60) {
    std::snprintf(b, sizeof b, "%.0fs", s);
  } else if (s < 3600) {
    std::snprintf(b, sizeof b, "%dm%02ds", int(s) / 60, int(s) % 60);
  } else {
    std::snprintf(b, sizeof b, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  }
  return b;
}

/// The progress bar on a terminal, one line per finished case otherwise.
class Progress {
 public:
  /// \param before cases finished before this run (skipped: not in the ETA's rate)
  Progress(int total, int before, bool enabled)
      : total_(total), before_(before), enabled_(enabled), tty_(isatty(2) != 0), start_(Clock::now()) {}
  void update(int done, int failed, int running, const std::string& finished_line) {
    if (!enabled_) return;
    const double el = std::chrono::duration<double>(Clock::now() - start_).count();
    const double eta = done > before_ ? el / (done - before_) * (total_ - done) : -1.0;
    char line[256];
    if (tty_) {
      const int width = 30;
      const int fill = total_ == 0 ? width : done * width / total_;
      std::snprintf(line, sizeof line, "\r[%s%s] %d/%d done, %d failed, %d running, ETA %s   ",
                    std::string(fill, '#').c_str(), std::string(width - fill, '.').c_str(), done, total_, failed, running,
                    formatDuration(eta).c_str());
      if (!finished_line.empty() && failed > last_failed_) std::fprintf(stderr, "\r%-80s\n", finished_line.c_str());
      std::fputs(line, stderr);
      last_failed_ = failed;
    } else if (!finished_line.empty()) {
      std::fprintf(stderr, "[%d/%d] %s | %d failed, %d running, ETA %s\n", done, total_, finished_line.c_str(), failed,
                   running, formatDuration(eta).c_str());
    }
    std::fflush(stderr);
  }
  void end() {
    if (enabled_ && tty_) std::fputs("\n", stderr);
  }

 private:
  int total_, before_;
  bool enabled_, tty_;
  Clock::time_point start_;
  int last_failed_ = 0;
};

bool wanted(const RunOptions& o, const PreparedCase& c) {
  return o.only.empty() || std::find(o.only.begin(), o.only.end(), c.c.index) != o.only.end();
}

/// The cases to run now: not finished for their hash (or failed, with retry_failed), and selected.
std::vector<const PreparedCase*> pendingCases(const std::vector<PreparedCase>& cases, const RunOptions& o, int& skipped,
                                              int& done_ok, int& done_failed) {
  std::vector<const PreparedCase*> todo;
  for (const PreparedCase& c : cases) {
    const auto st = readStatus(c.dir, c.hash);
    if (st && (st->ok() || !o.retry_failed)) {
      ++skipped;
      (st->ok() ? done_ok : done_failed)++;
      continue;
    }
    if (!wanted(o, c)) continue;
    todo.push_back(&c);
  }
  return todo;
}

std::string caseLine(const PreparedCase& c, int exit_code, double wall, bool timed_out = false) {
  char b[160];
  std::snprintf(b, sizeof b, "case %04d %s (exit %d%s) %.2f s", c.c.index, exit_code == 0 ? "ok" : "FAILED", exit_code,
                timed_out ? ", killed at the timeout" : "", wall);
  return b;
}

/// Appends the runner's note to a case killed at its timeout (its stderr.log: `sweep status` shows it).
void noteTimeout(const PreparedCase& c, double timeout_s) {
  std::ofstream(c.dir + "/stderr.log", std::ios::app) << "locoman sweep: killed after the timeout of " << timeout_s << " s\n";
}

/// Kills a case's process and its process group (the child made itself a group leader; before it did, the pid).
void killCase(pid_t pid) {
  kill(-pid, SIGKILL);
  kill(pid, SIGKILL);
}

/// Blocks SIGCHLD, SIGINT and SIGTERM for the local runner's loop, which waits for them with sigtimedwait: a child's
/// end, an interruption and a case's deadline are then seen without a race between checking and waiting (a signal
/// that comes in between stays pending). SIGCHLD's disposition is made the default (SIG_IGN would reap the children
/// before waitpid could). The children unblock them (spawn). Restores the mask and disposition when done.
class BlockedSignals {
 public:
  BlockedSignals() {
    sigemptyset(&set_);
    sigaddset(&set_, SIGCHLD);
    sigaddset(&set_, SIGINT);
    sigaddset(&set_, SIGTERM);
    struct sigaction sa {};
    sa.sa_handler = SIG_DFL;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGCHLD, &sa, &old_chld_);
    sigprocmask(SIG_BLOCK, &set_, &old_mask_);
  }
  ~BlockedSignals() {
    sigprocmask(SIG_SETMASK, &old_mask_, nullptr);  // a pending SIGINT now reaches SignalGuard's handler
    sigaction(SIGCHLD, &old_chld_, nullptr);
  }
  BlockedSignals(const BlockedSignals&) = delete;
  BlockedSignals& operator=(const BlockedSignals&) = delete;
  /// Waits for a child's end or an interruption (sets g_stop), at most `timeout_s` (< 0: no limit).
  void wait(double timeout_s) const {
    timespec ts{};
    if (timeout_s >= 0) {
      ts.tv_sec = static_cast<time_t>(timeout_s);
      ts.tv_nsec = static_cast<long>((timeout_s - static_cast<double>(ts.tv_sec)) * 1e9);
    }
    const int sig = sigtimedwait(&set_, nullptr, timeout_s >= 0 ? &ts : nullptr);
    if (sig == SIGINT || sig == SIGTERM) g_stop = 1;
  }

 private:
  sigset_t set_{};
  sigset_t old_mask_{};
  struct sigaction old_chld_ {};
};

}  // namespace

int runCaseBlocking(const PreparedCase& c, double timeout_s) {
  const auto t0 = Clock::now();
  const pid_t pid = spawn(c);
  int wstatus = 0;
  bool timed_out = false;
  while (true) {
    const pid_t r = waitpid(pid, &wstatus, timeout_s > 0 ? WNOHANG : 0);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) throw Error(std::string("waitpid failed: ") + std::strerror(errno));
    if (timeout_s > 0 && std::chrono::duration<double>(Clock::now() - t0).count() > timeout_s && !timed_out) {
      killCase(pid);
      timed_out = true;
    }
    if (timeout_s > 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  CaseStatus st;
  st.hash = c.hash;
  st.exit_code = exitCodeOf(wstatus);
  st.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  st.host = hostName();
  if (timed_out) noteTimeout(c, timeout_s);
  writeStatus(c.dir, st);
  return st.exit_code;
}

RunResult runLocal(const SweepSpec& spec, const std::vector<PreparedCase>& cases, const std::string& out,
                   const RunOptions& o) {
  if (o.jobs < 1) throw std::invalid_argument("--jobs: expected at least 1, got " + std::to_string(o.jobs));
  RunResult res;
  int done_ok = 0, done_failed = 0;
  const std::vector<const PreparedCase*> todo = pendingCases(cases, o, res.skipped, done_ok, done_failed);
  struct Running {
    pid_t pid;
    const PreparedCase* c;
    Clock::time_point start;
    bool timed_out = false;  ///< killed at spec.timeout_s
  };
  std::vector<Running> running;
  SignalGuard guard;
  const BlockedSignals waiter;
  const int total = done_ok + done_failed + static_cast<int>(todo.size());
  Progress progress(total, done_ok + done_failed, o.progress);
  std::size_t next = 0;
  progress.update(done_ok + done_failed, done_failed, 0, "");
  while ((next < todo.size() || !running.empty()) && g_stop == 0) {
    while (next < todo.size() && static_cast<int>(running.size()) < o.jobs && g_stop == 0) {
      running.push_back({spawn(*todo[next]), todo[next], Clock::now()});
      ++next;
      ++res.started;
    }
    int wstatus = 0;
    const pid_t pid = waitpid(-1, &wstatus, WNOHANG);
    if (pid < 0) throw Error(std::string("waitpid failed: ") + std::strerror(errno));
    if (pid == 0) {
      // None has ended: kill the cases over their timeout, then wait for a child's end (SIGCHLD), an interruption
      // or the next case's deadline, whichever comes first.
      double wait_s = -1.0;
      if (spec.timeout_s > 0) {
        const auto now = Clock::now();
        for (Running& r : running) {
          if (r.timed_out) continue;
          const double left = spec.timeout_s - std::chrono::duration<double>(now - r.start).count();
          if (left <= 0) {
            killCase(r.pid);
            r.timed_out = true;
          } else if (wait_s < 0 || left < wait_s) {
            wait_s = left;
          }
        }
      }
      waiter.wait(wait_s);
      continue;
    }
    const auto it = std::find_if(running.begin(), running.end(), [&](const Running& r) { return r.pid == pid; });
    if (it == running.end()) continue;
    CaseStatus st;
    st.hash = it->c->hash;
    st.exit_code = exitCodeOf(wstatus);
    st.wall_time_s = std::chrono::duration<double>(Clock::now() - it->start).count();
    st.host = hostName();
    if (g_stop != 0 && WIFSIGNALED(wstatus) && !it->timed_out) {
      // Killed by the interruption: it stays unfinished.
    } else {
      if (it->timed_out) noteTimeout(*it->c, spec.timeout_s);
      writeStatus(it->c->dir, st);
      (st.ok() ? done_ok : done_failed)++;
    }
    const std::string line = caseLine(*it->c, st.exit_code, st.wall_time_s, it->timed_out);
    running.erase(it);
    progress.update(done_ok + done_failed, done_failed, static_cast<int>(running.size()), line);
  }
  if (g_stop != 0) {
    res.interrupted = true;
    for (const Running& r : running) kill(r.pid, SIGTERM);
    for (const Running& r : running) {
      int ws = 0;
      const auto deadline = Clock::now() + std::chrono::seconds(5);
      while (waitpid(r.pid, &ws, WNOHANG) == 0) {
        if (Clock::now() > deadline) {
          kill(r.pid, SIGKILL);
          waitpid(r.pid, &ws, 0);
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    }
  }
  progress.end();
  res.counts = collectResults(spec, cases, out);
  return res;
}

// ---- Slurm ----

namespace {

/// Runs a command, returns its exit code and stdout (stderr goes to `err`).
int capture(const std::vector<std::string>& args, std::string& out, std::string& err) {
  int po[2], pe[2];
  if (pipe(po) != 0 || pipe(pe) != 0) throw Error("pipe failed");
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw Error("fork failed");
  if (pid == 0) {
    dup2(po[1], 1);
    dup2(pe[1], 2);
    close(po[0]);
    close(pe[0]);
    close(po[1]);
    close(pe[1]);
    execvp(argv[0], argv.data());
    _exit(127);
  }
  close(po[1]);
  close(pe[1]);
  out.clear();
  err.clear();
  std::array<char, 4096> buf{};
  // Read stdout then stderr (the commands print little).
  for (ssize_t n; (n = read(po[0], buf.data(), buf.size())) > 0;) out.append(buf.data(), static_cast<std::size_t>(n));
  for (ssize_t n; (n = read(pe[0], buf.data(), buf.size())) > 0;) err.append(buf.data(), static_cast<std::size_t>(n));
  close(po[0]);
  close(pe[0]);
  int ws = 0;
  while (waitpid(pid, &ws, 0) < 0 && errno == EINTR) {
  }
  return exitCodeOf(ws);
}

int maxArraySize() {
  std::string out, err;
  if (capture({"scontrol", "show", "config"}, out, err) != 0) return 1001;
  std::istringstream in(out);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("MaxArraySize", 0) == 0) {
      const auto eq = line.find('=');
      if (eq != std::string::npos) {
        try {
          return std::max(1, std::stoi(line.substr(eq + 1)));
        } catch (...) {
          return 1001;
        }
      }
    }
  }
  return 1001;
}

}  // namespace

RunResult runSlurm(const SweepSpec& spec, const std::vector<PreparedCase>& cases, const std::string& out,
                   const std::string& locoman_exe, const RunOptions& o) {
  RunResult res;
  int done_ok = 0, done_failed = 0;
  const std::vector<const PreparedCase*> todo = pendingCases(cases, o, res.skipped, done_ok, done_failed);
  const fs::path root = fs::absolute(out);
  const fs::path sdir = root / "slurm";
  fs::create_directories(sdir);
  // An array task's id is 0..n-1 within its chunk; the chunk file maps it to the case folder. MaxArraySize bounds
  // the task ids (at most MaxArraySize - 1), so a chunk has at most MaxArraySize tasks.
  const std::size_t chunk = static_cast<std::size_t>(maxArraySize());
  SignalGuard guard;
  const int total = done_ok + done_failed + static_cast<int>(todo.size());
  Progress progress(total, done_ok + done_failed, o.progress);
  progress.update(done_ok + done_failed, done_failed, 0, "");
  const std::string stamp = std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(
                                                std::chrono::system_clock::now().time_since_epoch()).count());
  for (std::size_t first = 0, k = 0; first < todo.size(); first += chunk, ++k) {
    const std::size_t n = std::min(chunk, todo.size() - first);
    const fs::path list = sdir / ("chunk_" + stamp + "_" + std::to_string(k) + ".txt");
    {
      std::ofstream f(list);
      for (std::size_t i = first; i < first + n; ++i) f << todo[i]->dir << "\n";
    }
    const fs::path script = sdir / ("task_" + stamp + "_" + std::to_string(k) + ".sh");
    {
      std::ofstream f(script);
      f << "#!/bin/sh\n# One task of sweep " << spec.name << ": the case in line SLURM_ARRAY_TASK_ID + 1 of " << list.string()
        << "\nexec '" << locoman_exe << "' sweep task --list '" << list.string() << "' --line \"$SLURM_ARRAY_TASK_ID\"\n";
    }
    fs::permissions(script, fs::perms::owner_all | fs::perms::group_read | fs::perms::others_read);
    std::string array = "--array=0-" + std::to_string(n - 1);
    if (o.jobs > 0) array += "%" + std::to_string(o.jobs);
    std::vector<std::string> args = {"sbatch", "--parsable", array, "--job-name=locoman-" + spec.name,
                                     "--output=" + (sdir / ("slurm_%A_%a.out")).string(), "--chdir=" + root.string(),
                                     "--ntasks=1", "--cpus-per-task=1"};
    for (const auto& a : o.sbatch_args) args.push_back(a);
    args.push_back(script.string());
    std::string sout, serr;
    const int rc = capture(args, sout, serr);
    if (rc != 0) {
      for (const auto& j : res.slurm_jobs) {
        std::string a, b;
        (void)capture({"scancel", j}, a, b);
      }
      throw Error("sbatch failed (exit " + std::to_string(rc) + "): " + serr);
    }
    std::string id = sout.substr(0, sout.find_first_of(";\n"));
    res.slurm_jobs.push_back(id);
    res.started += static_cast<int>(n);
  }
  {
    std::ofstream f(sdir / "jobs.txt", std::ios::app);
    for (const auto& j : res.slurm_jobs) f << j << "\n";
  }
  // Poll until no task of our jobs is pending or running.
  std::vector<bool> reported(todo.size(), false);
  int running = 0;
  int squeue_failures = 0;
  while (g_stop == 0) {
    std::string jobs;
    for (const auto& j : res.slurm_jobs) jobs += (jobs.empty() ? "" : ",") + j;
    bool active = false;
    running = 0;
    if (!jobs.empty()) {
      std::string sout, serr;
      const int rc = capture({"squeue", "-h", "-r", "-j", jobs, "-o", "%i %T"}, sout, serr);
      if (rc != 0 && serr.find("Invalid job id") == std::string::npos) {
        // A busy controller may time out: keep polling (the jobs are still there), give up after 30 failures.
        if (++squeue_failures >= 30) {
          throw Error("squeue failed 30 times in a row (exit " + std::to_string(rc) + "): " + serr +
                      "; the jobs " + jobs + " may still run: `locoman sweep collect` reads their results later");
        }
        std::fprintf(stderr, "locoman sweep: squeue failed (%s), retrying\n", serr.c_str());
        std::this_thread::sleep_for(std::chrono::duration<double>(o.poll_interval_s));
        continue;
      }
      squeue_failures = 0;
      std::istringstream in(sout);
      for (std::string id, state; in >> id >> state;) {
        active = true;
        if (state == "RUNNING" || state == "COMPLETING" || state == "CONFIGURING") ++running;
      }
    }
    for (std::size_t i = 0; i < todo.size(); ++i) {
      if (reported[i]) continue;
      if (const auto st = readStatus(todo[i]->dir, todo[i]->hash)) {
        reported[i] = true;
        (st->ok() ? done_ok : done_failed)++;
        progress.update(done_ok + done_failed, done_failed, running, caseLine(*todo[i], st->exit_code, st->wall_time_s));
      }
    }
    if (!active) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(o.poll_interval_s));
  }
  if (g_stop != 0) {
    res.interrupted = true;
    for (const auto& j : res.slurm_jobs) {
      std::string a, b;
      (void)capture({"scancel", j}, a, b);
    }
  }
  progress.end();
  // Tasks that ended without a status (cancelled, node failure): their Slurm log says why.
  for (std::size_t i = 0; i < todo.size(); ++i) {
    if (!readStatus(todo[i]->dir, todo[i]->hash) && !res.interrupted) {
      std::fprintf(stderr, "locoman sweep: case %04d ended on Slurm without a status (see %s/slurm_*.out)\n",
                   todo[i]->c.index, sdir.string().c_str());
    }
  }
  res.counts = collectResults(spec, cases, out);
  return res;
}

}  // namespace locoman::sweep
