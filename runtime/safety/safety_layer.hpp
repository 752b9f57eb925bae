#pragma once
// The safety layer between retargeting (or CAN replay) and every transport.
//
//   SafetyLayer safety;
//   if (auto st = safety.configure(params); !st) { ... }          // non-RT, allocates
//   safety.set_positions(measured_joint_positions);                // start where the robot is
//   safety.attach_io(&estop, &enable);                             // optional, GPIO or fakes
//   safety.request_enable();                                       // any thread
//   each output frame (RT):  SafetyOutput out = safety.update(targets, n, t);
//     send out.positions / out.velocities to the transports only if out.motors_enabled();
//     if !out.motors_enabled(), send "motor disable/damping" frames instead.
//
// update() never allocates, locks or throws. `targets == nullptr` means "no fresh frame this
// tick" (the watchdog counts from the last non-null call). The spans in SafetyOutput point into
// the layer and stay valid until the next update()/configure().
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/safety/estop_latch.hpp"
#include "runtime/safety/gpio_io.hpp"
#include "runtime/safety/jerk_monitor.hpp"
#include "runtime/safety/limiter.hpp"
#include "runtime/safety/safety_params.hpp"
#include "runtime/safety/state_machine.hpp"

namespace anim::safety {

namespace flags {
inline constexpr std::uint32_t kMotorsEnabled = 1u << 0;  // transports may command motors
inline constexpr std::uint32_t kEnableOutput = 1u << 1;   // enable GPIO is asserted
inline constexpr std::uint32_t kEStopLatched = 1u << 2;
inline constexpr std::uint32_t kWatchdogExpired = 1u << 3;
inline constexpr std::uint32_t kFreshFrame = 1u << 4;       // this update carried targets
inline constexpr std::uint32_t kTargetClamped = 1u << 5;    // some target outside [min,max]
inline constexpr std::uint32_t kNonFiniteTarget = 1u << 6;  // some target NaN/inf (held)
inline constexpr std::uint32_t kLimiting = 1u << 7;         // limiter overrode tracking
inline constexpr std::uint32_t kPjViolationOut = 1u << 8;   // output PJ above threshold
inline constexpr std::uint32_t kPjViolationIn = 1u << 9;    // input PJ above threshold
inline constexpr std::uint32_t kAtRest = 1u << 10;
inline constexpr std::uint32_t kSizeMismatch = 1u << 11;  // n != configured joints
inline constexpr std::uint32_t kGpioError = 1u << 12;
inline constexpr std::uint32_t kSafetyFallback = 1u << 13;  // braking not provably safe (bug)
}  // namespace flags

struct SafetyOutput {
  std::span<const double> positions;      // rad (m), URDF joint order
  std::span<const double> velocities;     // rad/s, backward difference of positions / dt
  std::span<const double> accelerations;  // rad/s^2
  SafetyState state = SafetyState::kDisabled;
  FaultReason reason = FaultReason::kNone;
  std::uint32_t flags = 0;
  JerkSample jerk_out;  // PJ monitor on the outgoing positions
  JerkSample jerk_in;   // PJ monitor on the incoming targets
  bool motors_enabled() const noexcept { return (flags & flags::kMotorsEnabled) != 0; }
};

// Counters since configure(), for logs and /metrics.
struct SafetyStats {
  std::uint64_t frames = 0, fresh_frames = 0, stale_frames = 0;
  std::uint64_t nonfinite_targets = 0, clamped_targets = 0, interventions = 0, fallbacks = 0;
  std::uint64_t watchdog_trips = 0, estop_trips = 0, faults = 0, pj_violations_out = 0,
                pj_violations_in = 0, size_mismatches = 0, gpio_errors = 0;
};

class SafetyLayer {
 public:
  SafetyLayer() = default;
  SafetyLayer(const SafetyLayer&) = delete;
  SafetyLayer& operator=(const SafetyLayer&) = delete;

  // Non-RT. Validates and allocates; refused (kUnavailable) while motors are enabled. Leaves
  // the layer disabled, at rest at the mid-range (or 0) of every joint until set_positions().
  Status configure(const SafetyParams& params);
  // Non-RT. Where the robot is now (e.g. first motor feedback); only when disabled/faulted.
  Status set_positions(std::span<const double> positions);
  // Non-owning; objects must outlive the layer's use. open() them before (open_gpio() does).
  // Reads the e-stop level immediately (an already pressed button latches at once).
  void attach_io(EStopInput* estop, EnableOutput* enable) noexcept;
  // Non-RT: creates and opens the libgpiod backend from params.gpio (if enabled).
  Status open_gpio();

  // Requests, callable from any thread (atomics); consumed by the next update().
  void request_enable() noexcept { enable_req_.store(true); }
  void request_disable() noexcept { disable_req_.store(true); }
  void reset() noexcept { reset_req_.store(true); }
  void report_fault() noexcept { fault_req_.store(true); }

  // RT. Once per output frame, before every transport. `t` in seconds, monotonic.
  SafetyOutput update(const float* targets, std::size_t n, double t) noexcept;
  SafetyOutput update(const double* targets, std::size_t n, double t) noexcept;

  SafetyState state() const noexcept { return sm_.state(); }
  const SafetyStats& stats() const noexcept { return stats_; }
  const Limiter& limiter() const noexcept { return limiter_; }
  const SafetyParams& params() const noexcept { return params_; }
  std::size_t size() const noexcept { return limiter_.size(); }

 private:
  template <typename T>
  SafetyOutput update_impl(const T* targets, std::size_t n, double t) noexcept;
  // The stages of update_impl, in order (none allocates or blocks). `fl` collects the flags.
  template <typename T>
  bool take_frame(const T*& targets, std::size_t n, double t, std::uint32_t& fl,
                  bool& config_fault) noexcept;
  SafetyState step_state(double t, bool config_fault, bool wd_expired) noexcept;
  template <typename T>
  void move(SafetyState st, bool fresh, const T* targets, std::uint32_t& fl) noexcept;
  template <typename T>
  void monitor(bool fresh, const T* targets, SafetyOutput& out, std::uint32_t& fl) noexcept;
  void drive_enable(SafetyState st, bool wd_expired, std::uint32_t& fl) noexcept;
  SafetyParams params_;
  bool configured_ = false;
  Limiter limiter_;
  JerkMonitor mon_out_, mon_in_;
  std::vector<double> in_buf_;
  SafetyStateMachine sm_;
  EStopLatch latch_;
  EStopInput* estop_ = nullptr;
  EnableOutput* enable_ = nullptr;
  struct OwnedIo;
  std::shared_ptr<OwnedIo> owned_io_;
  bool enable_level_ = false;
  bool enable_written_ = false;  // enable output written at least once since attach
  bool have_fresh_ = false;
  double last_fresh_t_ = 0.0;
  bool pending_gpio_fault_ = false;
  bool pending_pj_fault_ = false;
  bool at_rest_ = true;
  std::atomic<bool> enable_req_{false}, disable_req_{false}, reset_req_{false}, fault_req_{false};
  SafetyStats stats_;
};

}  // namespace anim::safety
