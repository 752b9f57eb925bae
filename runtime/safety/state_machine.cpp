#include "runtime/safety/state_machine.hpp"

namespace anim::safety {

const char* to_string(SafetyState s) noexcept {
  switch (s) {
    case SafetyState::kDisabled:
      return "disabled";
    case SafetyState::kEnabling:
      return "enabling";
    case SafetyState::kRunning:
      return "running";
    case SafetyState::kStopping:
      return "stopping";
    case SafetyState::kFaulted:
      return "faulted";
  }
  return "?";
}

const char* to_string(FaultReason r) noexcept {
  switch (r) {
    case FaultReason::kNone:
      return "none";
    case FaultReason::kEStop:
      return "estop";
    case FaultReason::kWatchdog:
      return "watchdog";
    case FaultReason::kExternal:
      return "external";
    case FaultReason::kPjViolation:
      return "pj_violation";
    case FaultReason::kGpioError:
      return "gpio_error";
    case FaultReason::kStopTimeout:
      return "stop_timeout";
    case FaultReason::kConfig:
      return "config";
  }
  return "?";
}

void SafetyStateMachine::go(SafetyState s, double t) noexcept {
  if (s != state_) ++transitions_;
  state_ = s;
  entered_ = t;
}

SafetyState SafetyStateMachine::step(const StateInputs& in) noexcept {
  // Highest priority first: an e-stop wins over a fault, which wins over the watchdog, which
  // wins over operator requests.
  FaultReason trip = FaultReason::kNone;
  if (in.estop_latched) {
    trip = FaultReason::kEStop;
  } else if (in.fault) {
    trip = in.fault_reason == FaultReason::kNone ? FaultReason::kExternal : in.fault_reason;
  }
  switch (state_) {
    case SafetyState::kDisabled:
      if (trip != FaultReason::kNone) {
        reason_ = trip;
        go(SafetyState::kFaulted, in.t);
      } else if (in.enable_request) {
        reason_ = FaultReason::kNone;
        go(SafetyState::kEnabling, in.t);
      }
      break;
    case SafetyState::kEnabling:
      // Nothing moves while enabling (the limiter holds), so a trip goes straight to faulted.
      if (trip != FaultReason::kNone) {
        reason_ = trip;
        go(SafetyState::kFaulted, in.t);
      } else if (in.disable_request) {
        go(SafetyState::kDisabled, in.t);
      } else if (in.t - entered_ >= settle_) {
        if (in.have_fresh_frame) {
          go(SafetyState::kRunning, in.t);
        } else if (in.watchdog_expired) {
          reason_ = FaultReason::kWatchdog;
          go(SafetyState::kFaulted, in.t);
        }
      }
      break;
    case SafetyState::kRunning:
      if (cat0_ && trip == FaultReason::kEStop) {
        reason_ = trip;
        stop_fault_ = true;
        go(SafetyState::kFaulted, in.t);
      } else if (trip != FaultReason::kNone || in.watchdog_expired) {
        reason_ = trip != FaultReason::kNone ? trip : FaultReason::kWatchdog;
        stop_fault_ = true;
        go(SafetyState::kStopping, in.t);
      } else if (in.disable_request) {
        reason_ = FaultReason::kNone;
        stop_fault_ = false;
        go(SafetyState::kStopping, in.t);
      }
      break;
    case SafetyState::kStopping:
      if (cat0_ && trip == FaultReason::kEStop) {
        reason_ = trip;
        stop_fault_ = true;
        go(SafetyState::kFaulted, in.t);
        break;
      }
      if (trip != FaultReason::kNone) {
        // A normal stop becomes a fault stop; an e-stop overrides any other reason.
        if (!stop_fault_ || trip == FaultReason::kEStop) reason_ = trip;
        stop_fault_ = true;
      }
      if (in.at_rest) {
        go(stop_fault_ ? SafetyState::kFaulted : SafetyState::kDisabled, in.t);
      } else if (in.t - entered_ >= max_stop_) {
        if (!stop_fault_) reason_ = FaultReason::kStopTimeout;
        stop_fault_ = true;
        go(SafetyState::kFaulted, in.t);
      }
      break;
    case SafetyState::kFaulted:
      if (in.reset_request && !in.estop_latched && !in.fault) {
        reason_ = FaultReason::kNone;
        stop_fault_ = false;
        go(SafetyState::kDisabled, in.t);
      }
      break;
  }
  return state_;
}

}  // namespace anim::safety
