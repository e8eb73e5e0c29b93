#include "locoman/input/sdl_gamepad.hpp"

#include <SDL.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstring>
#include <string_view>

#include "locoman/core/error.hpp"

namespace locoman::input {

static_assert(kGamepadAxes == SDL_CONTROLLER_AXIS_MAX, "the mapping's axes are SDL's game-controller axes");
static_assert(kGamepadButtons == SDL_CONTROLLER_BUTTON_MAX, "the mapping's buttons are SDL's game-controller buttons");

namespace {

std::atomic<bool> g_instance_alive{false};

// SDL's joystick (0x600..) and game-controller (0x650..) events: the only ones this device consumes.
constexpr Uint32 kFirstEvent = SDL_JOYAXISMOTION;
constexpr Uint32 kLastEvent = SDL_JOYAXISMOTION + 0xFF;
static_assert(SDL_CONTROLLERAXISMOTION > kFirstEvent && SDL_CONTROLLERSENSORUPDATE < kLastEvent);
static_assert(SDL_FINGERDOWN > kLastEvent);

constexpr int kBatch = 32;

char lower(char c) { return static_cast<char>(std::tolower(static_cast<unsigned char>(c))); }

bool containsIgnoringCase(std::string_view text, std::string_view part) noexcept {
  if (part.empty()) return true;
  if (part.size() > text.size()) return false;
  for (size_t i = 0; i + part.size() <= text.size(); ++i) {
    size_t k = 0;
    while (k < part.size() && lower(text[i + k]) == lower(part[k])) ++k;
    if (k == part.size()) return true;
  }
  return false;
}

bool equalIgnoringCase(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (lower(a[i]) != lower(b[i])) return false;
  }
  return true;
}

void guidString(int device_index, std::array<char, 33>& out) noexcept {
  out.fill('\0');
  SDL_JoystickGetGUIDString(SDL_JoystickGetDeviceGUID(device_index), out.data(), static_cast<int>(out.size()));
}

double normalised(Sint16 value) noexcept { return std::clamp(static_cast<double>(value) / 32767.0, -1.0, 1.0); }

}  // namespace

struct SdlGamepad::Impl {
  GamepadDeviceSettings device;
  GamepadMapping mapping;
  GamepadState state;
  SdlGamepadStatus status;
  SDL_GameController* controller = nullptr;
  SDL_JoystickID instance = -1;
  bool scan_pending = true;
  bool have_time = false;
  double last_t = 0.0;

  [[nodiscard]] bool matches(int index) const noexcept {
    if (SDL_IsGameController(index) != SDL_TRUE) return false;
    if (!device.name.empty()) {
      const char* name = SDL_GameControllerNameForIndex(index);
      if (name == nullptr || !containsIgnoringCase(name, device.name)) return false;
    }
    if (!device.guid.empty()) {
      std::array<char, 33> guid{};
      guidString(index, guid);
      if (!equalIgnoringCase(guid.data(), device.guid)) return false;
    }
    return true;
  }

  void open(int index) noexcept {
    SDL_GameController* c = SDL_GameControllerOpen(index);
    if (c == nullptr) {
      ++status.open_failures;
      return;
    }
    controller = c;
    instance = SDL_JoystickInstanceID(SDL_GameControllerGetJoystick(c));
    status.open = true;
    ++status.connects;
    ++state.connection;
    status.name.fill('\0');
    const char* name = SDL_GameControllerName(c);
    if (name != nullptr) std::strncpy(status.name.data(), name, status.name.size() - 1);
    guidString(index, status.guid);
  }

  void close() noexcept {
    if (controller == nullptr) return;
    SDL_GameControllerClose(controller);
    controller = nullptr;
    instance = -1;
    status.open = false;
    status.name.fill('\0');
    status.guid.fill('\0');
    ++status.disconnects;
    scan_pending = true;  // another matching controller may be connected already
  }

  void scan() noexcept {
    scan_pending = false;
    const int n = SDL_NumJoysticks();
    for (int i = 0; i < n && controller == nullptr; ++i) {
      if (matches(i)) open(i);
    }
  }

  void handle(const SDL_Event& e) noexcept {
    switch (e.type) {
      case SDL_JOYDEVICEADDED:
        if (SDL_IsGameController(e.jdevice.which) != SDL_TRUE) ++status.unmapped_joysticks;
        break;
      case SDL_CONTROLLERDEVICEADDED:
        scan_pending = true;
        break;
      case SDL_CONTROLLERDEVICEREMOVED:
        if (controller != nullptr && e.cdevice.which == instance) close();
        break;
      case SDL_CONTROLLERBUTTONDOWN:
        if (controller != nullptr && e.cbutton.which == instance && e.cbutton.button < kGamepadButtons) {
          state.pressed[e.cbutton.button] = true;
        }
        break;
      default:
        break;
    }
  }

  void poll() noexcept {
    state.pressed.fill(false);
    SDL_PumpEvents();  // updates the joysticks (SDL_HINT_AUTO_UPDATE_JOYSTICKS) and detects hot-plug
    SDL_Event batch[kBatch];
    int consumed = 0;
    bool more = false;
    // Bounded: at most kMaxEventsPerRead events; the rest wait for the next read.
    while (consumed < kMaxEventsPerRead) {
      const int n = SDL_PeepEvents(batch, std::min(kBatch, kMaxEventsPerRead - consumed), SDL_GETEVENT, kFirstEvent,
                                   kLastEvent);
      if (n <= 0) break;
      for (int i = 0; i < n; ++i) handle(batch[i]);
      consumed += n;
      if (n < kBatch) break;
    }
    if (consumed >= kMaxEventsPerRead) more = SDL_HasEvents(kFirstEvent, kLastEvent) == SDL_TRUE;
    status.sdl_events += consumed;
    if (more) ++status.deferred_polls;
    if (controller != nullptr && SDL_GameControllerGetAttached(controller) != SDL_TRUE) close();
    if (controller == nullptr && scan_pending) scan();

    state.connected = controller != nullptr;
    if (controller == nullptr) {
      state.axes.fill(0.0);
      state.held.fill(false);
      return;
    }
    for (int a = 0; a < kGamepadAxes; ++a) {
      state.axes[static_cast<size_t>(a)] =
          normalised(SDL_GameControllerGetAxis(controller, static_cast<SDL_GameControllerAxis>(a)));
    }
    for (int b = 0; b < kGamepadButtons; ++b) {
      state.held[static_cast<size_t>(b)] =
          SDL_GameControllerGetButton(controller, static_cast<SDL_GameControllerButton>(b)) != 0;
    }
  }
};

SdlGamepad::SdlGamepad(const GamepadConfig& config, const std::vector<std::string>& primitives)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = config.device;
  impl_->mapping.configure(config.mapping, primitives);  // throws before SDL is touched
  bool expected = false;
  if (!g_instance_alive.compare_exchange_strong(expected, true)) {
    throw Error("SdlGamepad: another SdlGamepad exists in this process (SDL's event queue is process-wide)");
  }
  SDL_SetHint(SDL_HINT_NO_SIGNAL_HANDLERS, "1");
  SDL_SetHint(SDL_HINT_JOYSTICK_ALLOW_BACKGROUND_EVENTS, "1");
  if (SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER) != 0) {
    const std::string why = SDL_GetError();
    g_instance_alive = false;
    throw Error("SdlGamepad: SDL_InitSubSystem(SDL_INIT_GAMECONTROLLER) failed: " + why);
  }
  // The devices present at start-up: their added events are in the queue and are consumed by the first read.
  impl_->scan();
}

SdlGamepad::~SdlGamepad() {
  if (impl_->controller != nullptr) SDL_GameControllerClose(impl_->controller);
  SDL_FlushEvents(kFirstEvent, kLastEvent);
  SDL_QuitSubSystem(SDL_INIT_GAMECONTROLLER);
  g_instance_alive = false;
}

void SdlGamepad::read(double t, control::OperatorInput& out) noexcept {
  double dt = 0.0;
  if (impl_->have_time && std::isfinite(t) && t > impl_->last_t) dt = t - impl_->last_t;
  if (std::isfinite(t) && (!impl_->have_time || t > impl_->last_t)) {
    impl_->last_t = t;
    impl_->have_time = true;
  }
  impl_->poll();
  impl_->mapping.update(impl_->state, dt, out);
}

const GamepadState& SdlGamepad::state() const noexcept { return impl_->state; }
const SdlGamepadStatus& SdlGamepad::status() const noexcept { return impl_->status; }
const GamepadMapping& SdlGamepad::mapping() const noexcept { return impl_->mapping; }

std::vector<ControllerInfo> SdlGamepad::controllers() const {
  std::vector<ControllerInfo> out;
  const int n = SDL_NumJoysticks();
  for (int i = 0; i < n; ++i) {
    ControllerInfo c;
    c.device_index = i;
    const char* name = SDL_JoystickNameForIndex(i);
    c.name = name != nullptr ? name : "";
    std::array<char, 33> guid{};
    guidString(i, guid);
    c.guid = guid.data();
    c.game_controller = SDL_IsGameController(i) == SDL_TRUE;
    c.is_virtual = SDL_JoystickIsVirtual(i) == SDL_TRUE;
    c.matches = impl_->matches(i);
    c.open = impl_->controller != nullptr && SDL_JoystickGetDeviceInstanceID(i) == impl_->instance;
    out.push_back(std::move(c));
  }
  return out;
}

std::string SdlGamepad::sdlVersion() {
  SDL_version v;
  SDL_GetVersion(&v);
  return std::to_string(v.major) + "." + std::to_string(v.minor) + "." + std::to_string(v.patch);
}

}  // namespace locoman::input
