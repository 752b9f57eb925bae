#pragma once
// Fakes for tests and for running the daemon without hardware: a scriptable e-stop input and
// an enable output that records every write. Header-only so tests in any module can use them.
#include <string>
#include <vector>

#include "runtime/safety/gpio_io.hpp"

namespace anim::safety {

class FakeEStopInput final : public EStopInput {
 public:
  explicit FakeEStopInput(bool pressed = false) : pressed_(pressed) {}
  Status open() override {
    return fail_open_ ? error(Errc::kUnavailable, "fake e-stop: open failed") : Status::ok();
  }
  bool stop_requested() noexcept override {
    ++reads_;
    return pressed_;
  }
  std::string describe() const override { return "fake e-stop"; }
  void set_pressed(bool p) { pressed_ = p; }
  void set_fail_open(bool f) { fail_open_ = f; }
  int reads() const { return reads_; }

 private:
  bool pressed_ = false, fail_open_ = false;
  int reads_ = 0;
};

class FakeEnableOutput final : public EnableOutput {
 public:
  Status open() override {
    level_ = false;
    writes_.clear();
    return Status::ok();
  }
  // Recording allocates; fine for a test double (the real backends do not).
  bool set(bool enabled) noexcept override {
    level_ = enabled;
    if (writes_.size() < 100000) writes_.push_back(enabled);
    return !fail_writes_;
  }
  std::string describe() const override { return "fake enable"; }
  bool level() const { return level_; }
  const std::vector<bool>& writes() const { return writes_; }
  void set_fail_writes(bool f) { fail_writes_ = f; }

 private:
  bool level_ = false, fail_writes_ = false;
  std::vector<bool> writes_;
};

}  // namespace anim::safety
