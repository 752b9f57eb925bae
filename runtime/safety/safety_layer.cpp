#include "runtime/safety/safety_layer.hpp"

#include <cmath>

#include "runtime/safety/gpiod_backend.hpp"

namespace anim::safety {

struct SafetyLayer::OwnedIo {
  std::unique_ptr<GpiodEStopInput> estop;
  std::unique_ptr<GpiodEnableOutput> enable;
};

Status SafetyLayer::configure(const SafetyParams& params) {
  const SafetyState s = sm_.state();
  if (configured_ &&
      (s == SafetyState::kEnabling || s == SafetyState::kRunning || s == SafetyState::kStopping)) {
    return error(Errc::kUnavailable, std::string("safety: refusing to reconfigure while ") +
                                         to_string(s) + " (disable the motors first)");
  }
  if (auto st = validate(params); !st) return st;
  Limiter lim;
  const double dt = 1.0 / params.rate_hz;
  if (auto st = lim.configure(params.joints, dt); !st) return st;
  JerkMonitorParams mo = params.monitor_output, mi = params.monitor_input;
  mo.components_per_joint = mi.components_per_joint = 1;
  JerkMonitor a, b;
  if (auto st = a.configure(params.joints.size(), dt, mo); !st) return st;
  if (auto st = b.configure(params.joints.size(), dt, mi); !st) return st;
  params_ = params;
  limiter_ = std::move(lim);
  mon_out_ = std::move(a);
  mon_in_ = std::move(b);
  in_buf_.assign(params.joints.size(), 0.0);
  sm_ = SafetyStateMachine{};
  sm_.configure(params.enable_settle_s, params.max_stop_time_s, params.estop_category);
  const bool was_latched = latch_.latched();
  latch_ = EStopLatch{};
  latch_.configure(params.estop_release_debounce_s);
  if (was_latched) latch_.force_latch();  // a reconfigure must not clear a pressed e-stop
  have_fresh_ = false;
  pending_gpio_fault_ = pending_pj_fault_ = false;
  at_rest_ = true;
  stats_ = SafetyStats{};
  enable_req_ = disable_req_ = reset_req_ = fault_req_ = false;
  configured_ = true;
  return Status::ok();
}

Status SafetyLayer::set_positions(std::span<const double> positions) {
  if (!configured_) return error(Errc::kUnavailable, "safety: set_positions before configure");
  const SafetyState s = sm_.state();
  if (s != SafetyState::kDisabled && s != SafetyState::kFaulted) {
    return error(Errc::kUnavailable,
                 std::string("safety: set_positions refused while ") + to_string(s));
  }
  if (positions.size() != limiter_.size()) {
    return error(Errc::kInvalidArgument, "safety: set_positions got " +
                                             std::to_string(positions.size()) + " values for " +
                                             std::to_string(limiter_.size()) + " joints");
  }
  limiter_.reset(positions.data());
  mon_out_.reset();
  mon_in_.reset();
  at_rest_ = true;
  return Status::ok();
}

void SafetyLayer::attach_io(EStopInput* estop, EnableOutput* enable) noexcept {
  estop_ = estop;
  enable_ = enable;
  enable_written_ = false;
  if (enable_) {
    enable_level_ = false;
    if (!enable_->set(false)) pending_gpio_fault_ = true;
    enable_written_ = true;
  }
  // Edges alone would miss a button that is already pressed: read the level now.
  if (estop_) latch_.sample(estop_->stop_requested(), last_fresh_t_);
}

Status SafetyLayer::open_gpio() {
  if (!params_.gpio.enabled) return Status::ok();
  auto io = std::make_shared<OwnedIo>();
  const GpioParams& g = params_.gpio;
  io->estop = std::make_unique<GpiodEStopInput>(g.chip, g.estop_line, g.estop_active_low,
                                                g.estop_pull_up, g.consumer);
  io->enable = std::make_unique<GpiodEnableOutput>(g.chip, g.enable_line, g.consumer);
  if (auto st = io->estop->open(); !st) return st;
  if (auto st = io->enable->open(); !st) return st;
  attach_io(io->estop.get(), io->enable.get());
  owned_io_ = std::move(io);
  return Status::ok();
}

SafetyOutput SafetyLayer::update(const float* targets, std::size_t n, double t) noexcept {
  return update_impl(targets, n, t);
}
SafetyOutput SafetyLayer::update(const double* targets, std::size_t n, double t) noexcept {
  return update_impl(targets, n, t);
}

// Size check and freshness. A wrong-sized frame is dropped (targets = nullptr) and faults the
// layer; a frame is fresh if it carries at least one finite target (all-NaN = a dead generator).
template <typename T>
bool SafetyLayer::take_frame(const T*& targets, std::size_t n, double t, std::uint32_t& fl,
                             bool& config_fault) noexcept {
  const std::size_t nj = limiter_.size();
  if (targets && n != nj) {
    fl |= flags::kSizeMismatch;
    ++stats_.size_mismatches;
    config_fault = true;
    targets = nullptr;
  }
  bool fresh = false;
  if (targets) {
    for (std::size_t i = 0; i < nj && !fresh; ++i)
      fresh = std::isfinite(static_cast<double>(targets[i]));
  }
  if (fresh) {
    have_fresh_ = true;
    last_fresh_t_ = t;
    ++stats_.fresh_frames;
    fl |= flags::kFreshFrame;
  } else {
    ++stats_.stale_frames;
    if (targets) {  // a frame arrived but every value was NaN/inf
      stats_.nonfinite_targets += nj;
      fl |= flags::kNonFiniteTarget;
    }
  }
  return fresh;
}

// E-stop, requests and faults into the state machine; counts each trip once.
SafetyState SafetyLayer::step_state(double t, bool config_fault, bool wd_expired) noexcept {
  // E-stop: trips on the first sample; reset only clears it after a debounced release.
  const bool reset_req = reset_req_.exchange(false);
  if (estop_) latch_.sample(estop_->stop_requested(), t);
  if (reset_req) latch_.try_reset();

  StateInputs in;
  in.t = t;
  in.enable_request = enable_req_.exchange(false);
  in.disable_request = disable_req_.exchange(false);
  in.reset_request = reset_req;
  in.estop_latched = latch_.latched();
  const bool ext = fault_req_.exchange(false);
  in.fault = ext || config_fault || pending_gpio_fault_ || pending_pj_fault_;
  in.fault_reason = pending_gpio_fault_ ? FaultReason::kGpioError
                    : config_fault      ? FaultReason::kConfig
                    : pending_pj_fault_ ? FaultReason::kPjViolation
                                        : FaultReason::kExternal;
  pending_gpio_fault_ = pending_pj_fault_ = false;
  in.watchdog_expired = wd_expired;
  in.have_fresh_frame = have_fresh_ && !wd_expired;
  in.at_rest = at_rest_;
  const SafetyState before = sm_.state();
  const std::uint64_t tr_before = sm_.transitions();
  const SafetyState st = sm_.step(in);
  // Count each trip once: on leaving a non-stopping state for stopping/faulted with a reason.
  if (sm_.transitions() != tr_before && before != SafetyState::kStopping &&
      (st == SafetyState::kStopping || st == SafetyState::kFaulted) &&
      sm_.reason() != FaultReason::kNone) {
    ++stats_.faults;
    if (sm_.reason() == FaultReason::kWatchdog) ++stats_.watchdog_trips;
  }
  return st;
}

// Motion for this frame: the limiter follows, repeats, brakes or holds by state.
template <typename T>
void SafetyLayer::move(SafetyState st, bool fresh, const T* targets, std::uint32_t& fl) noexcept {
  LimiterStepInfo info;
  switch (st) {
    case SafetyState::kRunning:
      if (fresh) {
        info = limiter_.step(targets);
      } else {
        info = limiter_.repeat();
      }
      break;
    case SafetyState::kStopping:
      info = limiter_.brake();
      break;
    default:  // disabled, enabling, faulted: nothing may move
      info = limiter_.hold();
      break;
  }
  at_rest_ = info.at_rest;
  if (info.clamped_targets) fl |= flags::kTargetClamped;
  if (info.nonfinite_targets) fl |= flags::kNonFiniteTarget;
  if (info.interventions) fl |= flags::kLimiting;
  if (info.fallbacks) fl |= flags::kSafetyFallback;
  if (info.at_rest) fl |= flags::kAtRest;
  stats_.clamped_targets += info.clamped_targets;
  stats_.nonfinite_targets += info.nonfinite_targets;
  stats_.interventions += info.interventions;
  stats_.fallbacks += info.fallbacks;
}

// Monitors: incoming targets (when fresh) and every outgoing frame.
template <typename T>
void SafetyLayer::monitor(bool fresh, const T* targets, SafetyOutput& out,
                          std::uint32_t& fl) noexcept {
  if (fresh) {
    const std::size_t nj = limiter_.size();
    for (std::size_t i = 0; i < nj; ++i) in_buf_[i] = static_cast<double>(targets[i]);
    out.jerk_in = mon_in_.update(in_buf_.data());
  } else {
    out.jerk_in = mon_in_.last();
  }
  out.jerk_out = mon_out_.update(limiter_.positions().data());
  if (out.jerk_in.violation) {
    fl |= flags::kPjViolationIn;
    ++stats_.pj_violations_in;
  }
  if (out.jerk_out.violation) {
    fl |= flags::kPjViolationOut;
    ++stats_.pj_violations_out;
    if (params_.fault_on_pj_violation) pending_pj_fault_ = true;
  }
}

// Enable output: asserted only while healthy (enabling, running, or a normal stop); and the
// state flags of the frame.
void SafetyLayer::drive_enable(SafetyState st, bool wd_expired, std::uint32_t& fl) noexcept {
  const bool healthy = st == SafetyState::kEnabling || st == SafetyState::kRunning ||
                       (st == SafetyState::kStopping && !sm_.stopping_for_fault());
  if (enable_ && (healthy != enable_level_ || !enable_written_)) {
    if (!enable_->set(healthy)) {
      pending_gpio_fault_ = true;
      ++stats_.gpio_errors;
      fl |= flags::kGpioError;
    }
    enable_level_ = healthy;
    enable_written_ = true;
  }
  if (healthy) fl |= flags::kEnableOutput;
  if (st == SafetyState::kEnabling || st == SafetyState::kRunning || st == SafetyState::kStopping) {
    fl |= flags::kMotorsEnabled;
  }
  if (latch_.latched()) fl |= flags::kEStopLatched;
  if (wd_expired && (st == SafetyState::kRunning || st == SafetyState::kStopping ||
                     sm_.reason() == FaultReason::kWatchdog)) {
    fl |= flags::kWatchdogExpired;
  }
  stats_.estop_trips = latch_.trips();
}

template <typename T>
SafetyOutput SafetyLayer::update_impl(const T* targets, std::size_t n, double t) noexcept {
  SafetyOutput out;
  if (!configured_) {
    out.flags = flags::kSizeMismatch;
    return out;
  }
  std::uint32_t fl = 0;
  ++stats_.frames;
  bool config_fault = false;
  const bool fresh = take_frame(targets, n, t, fl, config_fault);
  const bool wd_expired = !have_fresh_ || (t - last_fresh_t_) > params_.watchdog_timeout_s;
  const SafetyState st = step_state(t, config_fault, wd_expired);
  move(st, fresh, targets, fl);
  monitor(fresh, targets, out, fl);
  drive_enable(st, wd_expired, fl);

  out.positions = limiter_.positions();
  out.velocities = limiter_.velocities();
  out.accelerations = limiter_.accelerations();
  out.state = st;
  out.reason = sm_.reason();
  out.flags = fl;
  return out;
}

template SafetyOutput SafetyLayer::update_impl<float>(const float*, std::size_t, double) noexcept;
template SafetyOutput SafetyLayer::update_impl<double>(const double*, std::size_t, double) noexcept;

}  // namespace anim::safety
