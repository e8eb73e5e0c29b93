#pragma once
// A virtual SDL game controller for tests (SDL_JoystickAttachVirtualEx, no hardware, no display): SDL gives it its
// automatic mapping, so its button i and axis i are SDL's game-controller button and axis i. SDL's joystick
// subsystem must be initialised while it exists (an input::SdlGamepad, or SDL_InitSubSystem in the test); values
// set here reach SDL at its next joystick update (SdlGamepad::read pumps SDL's events). Link SDL2::SDL2.
#include <SDL.h>
#include <gtest/gtest.h>

namespace locoman::testing {

class VirtualPad {
 public:
  explicit VirtualPad(const char* name, SDL_JoystickType type = SDL_JOYSTICK_TYPE_GAMECONTROLLER) : name_(name) {
    attach(type);
  }
  ~VirtualPad() { detach(); }
  VirtualPad(const VirtualPad&) = delete;
  VirtualPad& operator=(const VirtualPad&) = delete;

  void attach(SDL_JoystickType type = SDL_JOYSTICK_TYPE_GAMECONTROLLER) {
    SDL_VirtualJoystickDesc desc;
    SDL_zero(desc);
    desc.version = SDL_VIRTUAL_JOYSTICK_DESC_VERSION;
    desc.type = static_cast<Uint16>(type);
    desc.naxes = SDL_CONTROLLER_AXIS_MAX;
    desc.nbuttons = SDL_CONTROLLER_BUTTON_MAX;
    desc.name = name_;
    const int index = SDL_JoystickAttachVirtualEx(&desc);
    ASSERT_GE(index, 0) << SDL_GetError();
    joystick_ = SDL_JoystickOpen(index);  // the handle the virtual values are set through
    ASSERT_NE(joystick_, nullptr) << SDL_GetError();
    id_ = SDL_JoystickInstanceID(joystick_);
  }
  void detach() {
    if (joystick_ == nullptr) return;
    int index = -1;
    for (int i = 0; i < SDL_NumJoysticks(); ++i) {
      if (SDL_JoystickGetDeviceInstanceID(i) == id_) index = i;
    }
    SDL_JoystickClose(joystick_);
    joystick_ = nullptr;
    ASSERT_GE(index, 0);
    ASSERT_EQ(SDL_JoystickDetachVirtual(index), 0) << SDL_GetError();
  }
  void axis(SDL_GameControllerAxis a, Sint16 value) { ASSERT_EQ(SDL_JoystickSetVirtualAxis(joystick_, a, value), 0); }
  void button(SDL_GameControllerButton b, bool down) {
    ASSERT_EQ(SDL_JoystickSetVirtualButton(joystick_, b, down ? 1 : 0), 0);
  }

 private:
  const char* name_;
  SDL_Joystick* joystick_ = nullptr;
  SDL_JoystickID id_ = -1;
};

}  // namespace locoman::testing
