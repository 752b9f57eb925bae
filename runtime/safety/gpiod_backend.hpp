#pragma once
// libgpiod 1.6 (Debian bookworm, C API gpiod.h) backends for EStopInput / EnableOutput.
// libgpiod 2.x is API-incompatible; a v2 backend would be a sibling implementing the same
// interfaces. Where no /dev/gpiochip* exists, open() fails with a message naming the chip.
#include <string>

#include "runtime/safety/gpio_io.hpp"

struct gpiod_chip;
struct gpiod_line;

namespace anim::safety {

class GpiodEStopInput final : public EStopInput {
 public:
  GpiodEStopInput(std::string chip, int line, bool active_low = true, bool pull_up = true,
                  std::string consumer = "animd");
  ~GpiodEStopInput() override;
  GpiodEStopInput(const GpiodEStopInput&) = delete;
  GpiodEStopInput& operator=(const GpiodEStopInput&) = delete;
  Status open() override;
  bool stop_requested() noexcept override;  // read error -> true (stop)
  std::string describe() const override;

 private:
  std::string chip_name_, consumer_;
  int offset_;
  bool active_low_, pull_up_;
  gpiod_chip* chip_ = nullptr;
  gpiod_line* line_ = nullptr;
};

class GpiodEnableOutput final : public EnableOutput {
 public:
  GpiodEnableOutput(std::string chip, int line, std::string consumer = "animd");
  ~GpiodEnableOutput() override;  // drives low, then releases (kernel default = pull-down)
  GpiodEnableOutput(const GpiodEnableOutput&) = delete;
  GpiodEnableOutput& operator=(const GpiodEnableOutput&) = delete;
  Status open() override;
  bool set(bool enabled) noexcept override;
  std::string describe() const override;

 private:
  std::string chip_name_, consumer_;
  int offset_;
  gpiod_chip* chip_ = nullptr;
  gpiod_line* line_ = nullptr;
};

}  // namespace anim::safety
