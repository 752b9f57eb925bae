#pragma once
// E-stop latch: trips on the first sample that asks for a stop (no delay on the way into a stop),
// stays latched until an explicit reset, and a reset only succeeds after the input has been
// continuously released for `release_debounce_s` (contact bounce on release cannot re-arm).
namespace anim::safety {

class EStopLatch {
 public:
  void configure(double release_debounce_s) noexcept { debounce_ = release_debounce_s; }
  // Called every frame with the raw input. Returns true when latched (now or before).
  bool sample(bool stop_requested, double t) noexcept {
    if (stop_requested) {
      if (!latched_) ++trips_;
      latched_ = true;
      released_since_ = -1.0;
    } else if (released_since_ < 0.0) {
      released_since_ = t;
    }
    last_t_ = t;
    return latched_;
  }
  // Clears the latch if the input has been released long enough. Returns the new latched state.
  bool try_reset() noexcept {
    if (latched_ && released_since_ >= 0.0 && last_t_ - released_since_ >= debounce_) {
      latched_ = false;
    }
    return latched_;
  }
  bool latched() const noexcept { return latched_; }
  unsigned long trips() const noexcept { return trips_; }
  void force_latch() noexcept {
    if (!latched_) ++trips_;
    latched_ = true;
  }

 private:
  double debounce_ = 0.05;
  bool latched_ = false;
  double released_since_ = -1.0;  // <0: currently requested (or never sampled released)
  double last_t_ = 0.0;
  unsigned long trips_ = 0;
};

}  // namespace anim::safety
