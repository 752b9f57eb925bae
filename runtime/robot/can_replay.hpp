#pragma once
// Replays a candump log onto SocketCAN or the simulated bus with the original timing, like
// can-utils' canplayer (speed factor, loops, interface mapping dst=src, -t/-g).
//
// Safety: with a robot CAN config and a configured SafetyLayer (the default in the CLI), MIT
// command frames are decoded into joint targets, grouped into one robot frame per command cycle
// (a cycle ends when a joint id repeats), passed through SafetyLayer::update() once per cycle
// and re-encoded, so a recorded file cannot bypass the limits. The limiter's limits hold per
// update step, so they only hold on the motors if cycles go out exactly one step apart: command
// cycles are therefore sent on a fixed grid of 1 / rate_hz (the layer's rate), never closer,
// and replay_log refuses a layer whose rate is not replay_cycle_rate_hz(). Before the first
// cycle the motors are asked for their state and the limiter starts from the measured
// positions; without feedback from every joint the log drives, nothing is replayed. While the
// layer does not enable the motors, damping commands go out instead. Set-zero (FE) frames and
// frames the robot map does not know (e.g. recorded motor replies) are not replayed unless
// pass_other is set.
// raw = true replays bytes unchanged (for non-robot traffic; the CLI demands --raw explicitly).
#include <atomic>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/can/can_config.hpp"
#include "transports/can/candump.hpp"

namespace anim::safety {
class SafetyLayer;
class EStopInput;
class EnableOutput;
}  // namespace anim::safety

namespace anim::robot {

struct ReplayOptions {
  std::string to;  // destination bus spec for every frame (unless map is given)
  // canplayer-style assignments: {destination bus spec, log interface}. When non-empty, only
  // frames logged on a mapped interface are replayed.
  std::vector<std::pair<std::string, std::string>> map;
  double speed = 1.0;  // 2 = twice as fast
  int loops = 1;       // <= 0: forever (until stop)
  // canplayer -t: send with a fixed gap instead. Through the safety layer the gap is the
  // command-cycle period (a cycle's frames go out together), not the gap between frames.
  bool ignore_timestamps = false;
  // canplayer -g: with -t the gap, and the pause between loops (raw only: through the safety
  // layer loops follow each other on the cycle grid, so the limiter's step stays the real one).
  double gap_ms = 1.0;
  const transports::can::RobotCanConfig* robot = nullptr;
  // Configured with rate_hz = replay_cycle_rate_hz(); joints matched by name. Its e-stop is
  // wired here, so do not attach IO to it yourself: with [safety.gpio] enabled replay_log opens
  // the GPIO (SafetyLayer::open_gpio) and refuses to run if that fails.
  anim::safety::SafetyLayer* safety = nullptr;
  // Instead of the GPIO (tests, hardware-less runs): opened and attached to the layer.
  anim::safety::EStopInput* estop = nullptr;
  anim::safety::EnableOutput* enable = nullptr;
  // How long to wait for every driven motor to report its position before the first cycle.
  int feedback_timeout_ms = 500;
  bool raw = false;
  bool pass_other = false;
  std::atomic<bool>* stop = nullptr;
  // Try SCHED_FIFO (priority 50) for the sending thread during the replay; silently falls back
  // when not permitted (report.realtime says which). Timing on a loaded machine needs it.
  bool realtime = false;
  // Sleep until spin_us before each frame's due time, then busy-wait on the clock: OS wake-up
  // latency on a loaded machine is otherwise larger than the 1 ms timing budget. Costs up to
  // spin_us of CPU per frame (a full core for logs denser than one frame per spin_us; under
  // SCHED_FIFO the kernel's RT throttling then pauses the thread ~50 ms per second).
  // -1 = auto: 2000 when SCHED_FIFO was obtained, else 0 (sleep only), because a normal-priority
  // thread that spins is woken later by the fair scheduler afterwards (measured: more frames
  // > 1 ms late than sleeping alone, docs/can.md).
  int spin_us = -1;
};

// A frame counts as stalled when the sending thread lost at least this much CPU time around it.
inline constexpr std::int64_t kStallNs = 200'000;

struct ReplayReport {
  std::uint64_t frames_in = 0;  // log entries considered (per loop)
  std::uint64_t frames_sent = 0;
  std::uint64_t frames_not_sent = 0;  // bus refused (no member / queue full)
  std::uint64_t frames_filtered = 0;  // not replayed: unknown ids, FE, unmapped interfaces
  std::uint64_t cycles = 0;           // robot frames passed through the safety layer
  std::uint64_t cycles_limited = 0;   // cycles where the layer changed a target
  std::uint64_t damping_frames = 0;   // sent instead of motion while motors were not enabled
  double max_late_us = 0.0;           // send time minus scheduled time
  double mean_late_us = 0.0;
  double rate_hz = 0.0;                     // command cycle rate found in the log
  double cycle_rate_hz = 0.0;               // rate command cycles were sent at (limiter rate)
  std::size_t joints_from_feedback = 0;     // limiter start positions measured on the motors
  std::string safety_state;                 // state at the end
  bool realtime = false;                    // SCHED_FIFO was obtained
  int spin_us = 0;                          // busy-wait window used
  std::vector<std::int64_t> send_mono_ns;   // actual send times (first loop), for timing checks
  std::vector<std::int64_t> sched_mono_ns;  // when those frames were scheduled
  // CPU time the sending thread demonstrably lost to the OS / hypervisor around each frame
  // (first loop, parallel to send_mono_ns): woken after the due time, a clock jump while
  // busy-waiting, or a send that took this long. Lateness the replayer could not prevent.
  std::vector<std::int64_t> stall_ns;
  std::uint64_t frames_stalled = 0;  // frames with a stall > kStallNs (all loops)
  double max_stall_us = 0.0;
};

Result<ReplayReport> replay_log(const std::vector<transports::can::LogEntry>& log,
                                const ReplayOptions& opts);

// Command-cycle rate of MIT command frames in the log (median interval), 0 if none.
double command_rate_hz(const std::vector<transports::can::LogEntry>& log,
                       const transports::can::RobotCanConfig& robot);

// The rate replay_log sends command cycles at with these options, which the safety layer's
// rate_hz must equal: command_rate_hz(log) x speed, or 1000 / gap_ms with ignore_timestamps.
// 0 when the log has fewer than two cycles (any rate will do).
double replay_cycle_rate_hz(const std::vector<transports::can::LogEntry>& log,
                            const transports::can::RobotCanConfig& robot,
                            const ReplayOptions& opts);

}  // namespace anim::robot
