// `locoman gamepad`: lists the controllers SDL sees and prints the operator input a mapping file makes of the
// selected one, live (for a lab engineer setting up a pad).
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "apps/commands.hpp"
#include "locoman/io/gamepad_config.hpp"
#include "locoman/input/sdl_gamepad.hpp"

namespace locoman::apps {

namespace {

std::atomic<bool> g_interrupted{false};

void onSignal(int /*signal*/) { g_interrupted = true; }

struct GamepadOptions {
  std::string config;
  std::string primitives;
  bool list = false;
  double duration = 0.0;
  double rate = 50.0;
};

std::vector<std::string> splitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

void printControllers(const input::SdlGamepad& pad) {
  const std::vector<input::ControllerInfo> list = pad.controllers();
  std::printf("SDL %s: %zu joystick%s\n", input::SdlGamepad::sdlVersion().c_str(), list.size(),
              list.size() == 1 ? "" : "s");
  for (const input::ControllerInfo& c : list) {
    std::printf("  [%d] %-40s guid %s  %s%s%s\n", c.device_index, c.name.c_str(), c.guid.c_str(),
                c.game_controller ? "game controller" : "no game-controller mapping (see SDL_GAMECONTROLLERCONFIG)",
                c.is_virtual ? ", virtual" : "", c.open ? ", in use" : (c.matches ? ", matches" : ""));
  }
  if (list.empty()) {
    std::printf("  (none: plug a controller in, it is picked up while this runs; if one is plugged in, check that\n"
                "   this user can read /dev/input/event*)\n");
  }
}

std::string axesLine(const input::GamepadState& s) {
  char buf[160];
  std::snprintf(buf, sizeof(buf), "leftx %+5.2f lefty %+5.2f rightx %+5.2f righty %+5.2f lt %4.2f rt %4.2f",
                s.axes[0], s.axes[1], s.axes[2], s.axes[3], s.axes[4], s.axes[5]);
  return buf;
}

int runGamepad(const GamepadOptions& o) {
  const input::GamepadConfig config = io::loadGamepadConfig(o.config);
  std::vector<std::string> primitives = splitList(o.primitives);
  const bool checked = !primitives.empty();
  if (!checked) {  // accept the file's own names
    for (const input::ButtonBinding& b : config.mapping.buttons) {
      if (b.event.type == control::EventType::kPlayPrimitive) primitives.push_back(b.event.primitive);
    }
  }
  input::SdlGamepad pad(config, primitives);
  control::OperatorInput in;
  pad.read(0.0, in);  // takes in the devices present at start-up
  printControllers(pad);
  std::printf("mapping: %s", o.config.c_str());
  if (!checked) std::printf(" (primitive names not checked: pass --primitives with the runtime's list)");
  std::printf("\n");
  for (const input::ButtonBinding& b : config.mapping.buttons) {
    std::printf("  %-14s -> %s\n", input::gamepadButtonName(b.button), input::toString(b.event).c_str());
  }
  if (o.list) return kExitOk;

  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  if (o.duration > 0.0) {
    std::printf("reading at %.0f Hz for %.1f s (Ctrl-C ends earlier)\n", o.rate, o.duration);
  } else {
    std::printf("reading at %.0f Hz until Ctrl-C\n", o.rate);
  }
  const auto start = std::chrono::steady_clock::now();
  const auto period = std::chrono::duration<double>(1.0 / o.rate);
  input::LinkState last_link = pad.mapping().status().link;
  long last_connects = pad.status().connects;
  double last_print = -1.0;
  Eigen::Vector3d last_velocity = Eigen::Vector3d::Constant(1e9);
  for (long k = 1; !g_interrupted; ++k) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(k * period));
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (o.duration > 0.0 && t > o.duration) break;
    pad.read(t, in);
    const input::SdlGamepadStatus& st = pad.status();
    if (st.connects != last_connects) {
      std::printf("%7.2f s  controller opened: %s (guid %s)\n", t, st.name.data(), st.guid.data());
      last_connects = st.connects;
    }
    const input::LinkState link = pad.mapping().status().link;
    if (link != last_link) {
      const char* what = link == input::LinkState::kActive          ? "active: the sticks drive the robot"
                         : link == input::LinkState::kWaitingForCentre ? "waiting for the sticks to be centred"
                                                                       : "no controller: device_ok false, safe stop";
      std::printf("%7.2f s  %s\n", t, what);
      last_link = link;
    }
    for (int i = 0; i < in.num_events; ++i) {
      std::printf("%7.2f s  event %s\n", t, input::describe(in.events[static_cast<size_t>(i)], primitives).c_str());
    }
    const bool changed = (in.velocity - last_velocity).cwiseAbs().maxCoeff() > 1e-6;
    if ((changed && t - last_print >= 0.1) || t - last_print >= 1.0) {
      std::printf("%7.2f s  device_ok %d  vx %+6.3f m/s  vy %+6.3f m/s  omega %+6.3f rad/s  | %s\n", t,
                  in.device_ok ? 1 : 0, in.velocity.x(), in.velocity.y(), in.velocity.z(),
                  axesLine(pad.state()).c_str());
      last_print = t;
      last_velocity = in.velocity;
    }
    std::fflush(stdout);
  }
  const input::GamepadMappingStatus& m = pad.mapping().status();
  std::printf("summary: connects %ld, losses %ld, events %ld (dropped %ld), unmapped joysticks %ld\n",
              pad.status().connects, m.losses, m.events, m.events_dropped, pad.status().unmapped_joysticks);
  return kExitOk;
}

}  // namespace

void addGamepadCommands(CLI::App& app, Job& job) {
  auto o = std::make_shared<GamepadOptions>();
  CLI::App* cmd = app.add_subcommand(
      "gamepad", "List the game controllers SDL sees and print the operator input the mapping makes of one, live");
  cmd->add_option("--config", o->config, "gamepad mapping (problems/icub/gamepad.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--primitives", o->primitives,
                  "the runtime's primitive names, comma-separated (checks the file's primitive:<name>)");
  cmd->add_flag("--list", o->list, "list the controllers and the mapping, then exit");
  cmd->add_option("--duration", o->duration, "seconds to run (0: until Ctrl-C)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--rate", o->rate, "reads per second")->check(CLI::Range(1.0, 1000.0));
  cmd->callback([o, &job] { job = [o] { return runGamepad(*o); }; });
}

}  // namespace locoman::apps
