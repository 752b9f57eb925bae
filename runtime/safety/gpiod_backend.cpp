#include "runtime/safety/gpiod_backend.hpp"

#include <gpiod.h>

#include <cerrno>
#include <cstring>

namespace anim::safety {
namespace {

std::string open_hint(const std::string& chip) {
  return "cannot open GPIO chip '" + chip + "' (" + std::strerror(errno) +
         "). Check that /dev/gpiochip* exists (`gpiodetect` lists chips), that the name/path/"
         "label is right, and that this user may access it (root, or a udev rule + group such "
         "as 'gpio'; SupplementaryGroups= in the unit). Without hardware set "
         "[safety.gpio] enabled = false.";
}

// Opens the chip and gets the line; on failure returns a message and leaves both null.
Status open_line(const std::string& chip_name, int offset, gpiod_chip*& chip, gpiod_line*& line,
                 const char* role) {
  errno = 0;
  chip = gpiod_chip_open_lookup(chip_name.c_str());
  if (!chip) return error(Errc::kUnavailable, std::string(role) + ": " + open_hint(chip_name));
  line = gpiod_chip_get_line(chip, static_cast<unsigned>(offset));
  if (!line) {
    const unsigned n = gpiod_chip_num_lines(chip);
    gpiod_chip_close(chip);
    chip = nullptr;
    return error(Errc::kNotFound, std::string(role) + ": GPIO chip '" + chip_name +
                                      "' has no line " + std::to_string(offset) + " (it has " +
                                      std::to_string(n) + " lines; see `gpioinfo " + chip_name +
                                      "`)");
  }
  return Status::ok();
}

}  // namespace

GpiodEStopInput::GpiodEStopInput(std::string chip, int line, bool active_low, bool pull_up,
                                 std::string consumer)
    : chip_name_(std::move(chip)),
      consumer_(std::move(consumer)),
      offset_(line),
      active_low_(active_low),
      pull_up_(pull_up) {}

GpiodEStopInput::~GpiodEStopInput() {
  if (line_) gpiod_line_release(line_);
  if (chip_) gpiod_chip_close(chip_);
}

Status GpiodEStopInput::open() {
  if (offset_ < 0) return error(Errc::kInvalidArgument, "e-stop input: line offset not set");
  if (auto st = open_line(chip_name_, offset_, chip_, line_, "e-stop input"); !st) return st;
  int flags = 0;
  if (active_low_) flags |= GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW;
  if (pull_up_) flags |= GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP;
  if (gpiod_line_request_input_flags(line_, consumer_.c_str(), flags) != 0) {
    const std::string why = std::strerror(errno);
    gpiod_chip_close(chip_);
    chip_ = nullptr;
    line_ = nullptr;
    return error(Errc::kUnavailable, "e-stop input: cannot request line " +
                                         std::to_string(offset_) + " on '" + chip_name_ +
                                         "' as input (" + why + "; busy? see `gpioinfo`)");
  }
  return Status::ok();
}

bool GpiodEStopInput::stop_requested() noexcept {
  if (!line_) return true;
  // Logical 1 = contact closed = healthy (see gpio_io.hpp); anything else, errors included, stops.
  return gpiod_line_get_value(line_) != 1;
}

std::string GpiodEStopInput::describe() const {
  return "gpiod e-stop " + chip_name_ + ":" + std::to_string(offset_) +
         (active_low_ ? " active-low" : " active-high") + (pull_up_ ? " pull-up" : "");
}

GpiodEnableOutput::GpiodEnableOutput(std::string chip, int line, std::string consumer)
    : chip_name_(std::move(chip)), consumer_(std::move(consumer)), offset_(line) {}

GpiodEnableOutput::~GpiodEnableOutput() {
  if (line_) {
    gpiod_line_set_value(line_, 0);
    gpiod_line_release(line_);
  }
  if (chip_) gpiod_chip_close(chip_);
}

Status GpiodEnableOutput::open() {
  if (offset_ < 0) return error(Errc::kInvalidArgument, "enable output: line offset not set");
  if (auto st = open_line(chip_name_, offset_, chip_, line_, "enable output"); !st) return st;
  if (gpiod_line_request_output(line_, consumer_.c_str(), 0) != 0) {
    const std::string why = std::strerror(errno);
    gpiod_chip_close(chip_);
    chip_ = nullptr;
    line_ = nullptr;
    return error(Errc::kUnavailable, "enable output: cannot request line " +
                                         std::to_string(offset_) + " on '" + chip_name_ +
                                         "' as output (" + why + ")");
  }
  return Status::ok();
}

bool GpiodEnableOutput::set(bool enabled) noexcept {
  if (!line_) return !enabled;  // nothing to drive; "disabled" is trivially true
  return gpiod_line_set_value(line_, enabled ? 1 : 0) == 0;
}

std::string GpiodEnableOutput::describe() const {
  return "gpiod enable " + chip_name_ + ":" + std::to_string(offset_) + " active-high";
}

}  // namespace anim::safety
