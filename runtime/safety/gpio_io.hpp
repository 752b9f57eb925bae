#pragma once
// Hardware-facing interfaces for the e-stop input and the enable output, so the layer can run
// against libgpiod 1.6 (gpiod_backend.hpp), a future v2 backend, or the fakes in fake_gpio.hpp.
//
// Wiring this code assumes (ecosystem-conventions section 4):
//  * e-stop: normally-closed contact from the line to GND, pull-up bias, requested active-low.
//    Contact closed (healthy) -> physical low -> logical 1. Pressed or broken wire -> physical
//    high -> logical 0 -> "stop". So `estop_pressed == (logical value != 1)`.
//  * enable: active-high output with an external pull-down, so a dead process = motors disabled.
#include <string>

#include "runtime/core/status.hpp"

namespace anim::safety {

class EStopInput {
 public:
  virtual ~EStopInput() = default;
  // Non-RT. Requests the line; a failure message names the chip/line and what to check.
  virtual Status open() = 0;
  // RT path, non-blocking. true = stop requested (pressed, wire broken, or read error).
  virtual bool stop_requested() noexcept = 0;
  virtual std::string describe() const = 0;
};

class EnableOutput {
 public:
  virtual ~EnableOutput() = default;
  virtual Status open() = 0;  // non-RT; must drive the output low (disabled) on success
  // RT path. Returns false if the write failed (the layer treats that as a fault).
  virtual bool set(bool enabled) noexcept = 0;
  virtual std::string describe() const = 0;
};

}  // namespace anim::safety
