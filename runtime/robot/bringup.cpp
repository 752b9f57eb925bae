#include "runtime/robot/bringup.hpp"

#include <algorithm>
#include <chrono>
#include <span>
#include <thread>

#include "runtime/safety/safety_layer.hpp"
#include "transports/can/can_sink.hpp"

namespace anim::robot {

Missing missing_feedback(const MotorFeedback& fb) noexcept {
  Missing m;
  double q = 0.0;
  for (std::size_t j = 0; j < fb.size(); ++j) {
    if (!fb.has_motor(j) || fb.position(j, &q)) continue;
    if (m.count++ == 0) m.first = static_cast<int>(j);
  }
  return m;
}

CanSinkFeedback::CanSinkFeedback(const transports::can::CanSink* sink, std::vector<int> cfg_index)
    : sink_(sink), cfg_index_(std::move(cfg_index)) {}

bool CanSinkFeedback::has_motor(std::size_t j) const noexcept {
  return sink_ != nullptr && j < cfg_index_.size() && cfg_index_[j] >= 0;
}

bool CanSinkFeedback::position(std::size_t j, double* q) const noexcept {
  if (!has_motor(j)) return false;
  const auto& fb = sink_->feedback(static_cast<std::size_t>(cfg_index_[j]));
  if (fb.t_mono_ns.load() == 0) return false;  // never replied
  *q = fb.position.load();
  return true;
}

void BringUp::configure(std::size_t joints, std::int64_t wait_ns) {
  start_.assign(joints, 0.0);
  wait_ns_ = wait_ns;
  wait_start_ns_ = -1;
  phase_ = Phase::kWaiting;
  missing_ = {};
  from_feedback_ = 0;
}

BringUp::Phase BringUp::try_start(safety::SafetyLayer& layer, const MotorFeedback& fb,
                                  const double* targets, std::int64_t now_ns, bool enable,
                                  Status* err) noexcept {
  if (phase_ != Phase::kWaiting || targets == nullptr) return phase_;
  // Start where the motors are. A motor that has not replied has no known position, and
  // starting it anywhere else (e.g. the first pose) would make enabling command a jump, so the
  // start waits for every motor; joints without one start at the first target.
  std::copy(targets, targets + start_.size(), start_.begin());
  Missing miss;
  std::size_t measured = 0;
  for (std::size_t j = 0; j < start_.size(); ++j) {
    if (!fb.has_motor(j)) continue;
    if (fb.position(j, &start_[j])) {
      ++measured;
    } else if (miss.count++ == 0) {
      miss.first = static_cast<int>(j);
    }
  }
  missing_ = miss;
  if (miss.count > 0) {
    if (wait_start_ns_ < 0) wait_start_ns_ = now_ns;
    if (wait_ns_ >= 0 && now_ns - wait_start_ns_ >= wait_ns_) phase_ = Phase::kTimedOut;
    return phase_;
  }
  if (Status st = layer.set_positions(std::span<const double>(start_)); !st) {
    if (err != nullptr) *err = std::move(st);
    return phase_;
  }
  from_feedback_ = measured;
  phase_ = Phase::kStarted;
  if (enable) layer.request_enable();
  return phase_;
}

bool wait_for_feedback(const MotorFeedback& fb, const std::function<void()>& poll, int timeout_ms,
                       int sleep_us, const std::atomic<bool>* stop) {
  if (missing_feedback(fb).count == 0) return true;
  const auto t_end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (std::chrono::steady_clock::now() >= t_end || (stop != nullptr && stop->load()))
      return false;
    poll();
    if (missing_feedback(fb).count == 0) return true;
    if (sleep_us > 0) std::this_thread::sleep_for(std::chrono::microseconds(sleep_us));
  }
}

Status attach_estop(safety::SafetyLayer& layer, safety::EStopInput* estop,
                    safety::EnableOutput* enable, const std::string& who,
                    const std::string& where) {
  if (estop != nullptr || enable != nullptr) {
    if (estop != nullptr)
      if (auto st = estop->open(); !st) return error(st.code(), who + ": " + st.message());
    if (enable != nullptr)
      if (auto st = enable->open(); !st) return error(st.code(), who + ": " + st.message());
    layer.attach_io(estop, enable);
  } else if (layer.params().gpio.enabled) {
    if (auto st = layer.open_gpio(); !st)
      return error(st.code(), who + ": [safety.gpio] is enabled" + where +
                                  " but the e-stop GPIO cannot be opened, so nothing was "
                                  "replayed: " +
                                  st.message());
  }
  return Status::ok();
}

}  // namespace anim::robot
