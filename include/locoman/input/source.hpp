#pragma once
/// \file
/// \brief The interface the runtime reads every operator input device through.

#include "locoman/control/operator_input.hpp"

namespace locoman::input {

/// \brief A device that fills the operator's input once per control tick (a gamepad, a scripted timeline).
class OperatorInputSource {
 public:
  virtual ~OperatorInputSource() = default;
  /// \brief One tick at time `t` (s, non-decreasing; the runtime's clock). Overwrites `out` completely: the
  /// velocity, device_ok and the events of this tick (earlier events are cleared). Allocation-free after setup
  /// (SdlGamepad: see its notes on hot-plug), never throws.
  virtual void read(double t, control::OperatorInput& out) noexcept = 0;
};

}  // namespace locoman::input
