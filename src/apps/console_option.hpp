#pragma once
// `--console [ADDR:PORT]` of the closed-loop commands (run, sim walk, sim retarget, teleop): the operator's web console
// (locoman::console) beside the control loop, and `--console-pace` (the loop paced to the wall clock while the
// console is on, so that the operator watches it in real time).
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "locoman/console/console.hpp"

namespace locoman::apps {

struct ConsoleOptions {
  std::string endpoint;           // empty with the flag: 127.0.0.1:8080
  CLI::Option* flag = nullptr;
  double pace = 1.0;              // simulated s per wall s while the console is on; 0: as fast as it goes
  [[nodiscard]] bool enabled() const { return flag != nullptr && flag->count() > 0; }
};

inline void addConsoleOptions(CLI::App& app, ConsoleOptions& o, bool with_pace = true) {
  o.flag = app.add_option("--console", o.endpoint,
                          "Serve the operator's web console at ADDR:PORT (default 127.0.0.1:8080; port 0: any free "
                          "one): the robot in 3D, CoM/ZMP/footsteps, the mode, buttons (docs/console.md)")
               ->expected(0, 1);
  if (with_pace) {
    app.add_option("--console-pace", o.pace,
                   "With --console: simulated seconds per wall-clock second (1: real time; 0: as fast as it goes)")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
  }
}

/// \brief Starts the console and prints its address (a line the tests wait for).
inline std::unique_ptr<console::Console> startConsole(const ConsoleOptions& o, const model::RobotModel& model,
                                                      const console::SceneOptions& scene) {
  if (!o.enabled()) return nullptr;
  const console::ServerSettings s = console::parseConsoleEndpoint(o.endpoint.empty() ? "127.0.0.1:8080" : o.endpoint);
  auto c = std::make_unique<console::Console>(model, scene, s);
  std::printf("console: listening on http://%s:%u/\n", s.address.c_str(), static_cast<unsigned>(c->server().port()));
  std::fflush(stdout);
  return c;
}

inline void printConsoleSummary(const console::Console* c) {
  if (c == nullptr) return;
  const console::ServerStatistics st = c->server().statistics();
  std::printf("console_frames: %llu\nconsole_frames_dropped: %llu\nconsole_clients: %llu\nconsole_events_accepted: "
              "%llu\nconsole_messages_refused: %llu\n",
              static_cast<unsigned long long>(st.frames), static_cast<unsigned long long>(st.frames_dropped),
              static_cast<unsigned long long>(st.clients_total), static_cast<unsigned long long>(st.events_accepted),
              static_cast<unsigned long long>(st.bad_json + st.unknown_events + st.events_not_accepted +
                                              st.inbox_full));
}

/// \brief Paces simulated time to the wall clock.
class Pacer {
 public:
  explicit Pacer(double pace) : pace_(pace), start_(std::chrono::steady_clock::now()) {}
  void wait(double t_sim) const {
    if (pace_ <= 0.0) return;
    std::this_thread::sleep_until(start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(t_sim / pace_)));
  }

 private:
  double pace_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace locoman::apps
