#pragma once
// Safety state machine (pure logic, no I/O, RT-safe):
//
//   disabled --enable--> enabling --settled & fresh frames--> running
//   enabling --disable--> disabled      enabling --e-stop/fault/watchdog--> faulted
//   running  --disable--> stopping(normal)  --at rest--> disabled
//   running  --e-stop/fault/watchdog--> stopping(fault) --at rest or stop timeout--> faulted
//   stopping(normal) --e-stop/fault--> stopping(fault)   stopping(normal) --timeout--> faulted
//   disabled --e-stop/fault--> faulted
//   faulted  --reset (e-stop released and debounced)--> disabled
// Motors are enabled (commands flow, enable output high) only in enabling/running/stopping;
// during an e-stop stop the enable output drops at once and the transports still receive the
// braking trajectory until rest or max_stop_time (IEC 60204-1 stop category 1 behaviour).
// With estop_category = 0, an e-stop goes straight to faulted (motors off in the same frame).
#include <cstdint>

namespace anim::safety {

enum class SafetyState : std::uint8_t { kDisabled, kEnabling, kRunning, kStopping, kFaulted };
const char* to_string(SafetyState s) noexcept;

enum class FaultReason : std::uint8_t {
  kNone,
  kEStop,
  kWatchdog,     // no fresh frame within watchdog_timeout_s
  kExternal,     // report_fault() from a transport/daemon
  kPjViolation,  // output PJ above threshold with fault_on_pj_violation
  kGpioError,    // enable output write failed / e-stop read failed
  kStopTimeout,  // stopping took longer than max_stop_time_s
  kConfig,       // update() with the wrong joint count
};
const char* to_string(FaultReason r) noexcept;

struct StateInputs {
  double t = 0.0;
  bool enable_request = false;   // edge: operator asked to enable
  bool disable_request = false;  // edge: operator asked to disable (normal stop)
  bool reset_request = false;    // edge: operator asked to clear a fault
  bool estop_latched = false;    // level, from EStopLatch
  bool fault = false;            // level this frame (external, gpio, pj, config)
  FaultReason fault_reason = FaultReason::kNone;
  bool watchdog_expired = false;  // level: no fresh frame for watchdog_timeout_s
  bool have_fresh_frame = false;  // a valid frame arrived within the watchdog timeout
  bool at_rest = false;           // limiter output at rest
};

class SafetyStateMachine {
 public:
  // estop_category 1 (default): controlled stop, then motors off. 0: motors off at once
  // (running/stopping --e-stop--> faulted in the same frame).
  void configure(double enable_settle_s, double max_stop_time_s, int estop_category = 1) noexcept {
    settle_ = enable_settle_s;
    max_stop_ = max_stop_time_s;
    cat0_ = estop_category == 0;
  }
  // Returns the state after this frame's inputs.
  SafetyState step(const StateInputs& in) noexcept;
  SafetyState state() const noexcept { return state_; }
  FaultReason reason() const noexcept { return reason_; }  // why stopping/faulted
  bool stopping_for_fault() const noexcept { return stop_fault_; }
  std::uint64_t transitions() const noexcept { return transitions_; }
  void force(SafetyState s) noexcept { state_ = s; }  // tests / initialisation only

 private:
  void go(SafetyState s, double t) noexcept;
  SafetyState state_ = SafetyState::kDisabled;
  FaultReason reason_ = FaultReason::kNone;
  bool stop_fault_ = false;
  double entered_ = 0.0;
  double settle_ = 0.1, max_stop_ = 1.0;
  bool cat0_ = false;
  std::uint64_t transitions_ = 0;
};

}  // namespace anim::safety
