#pragma once
// Sink that turns robot joint targets into MIT command frames on one or more CAN buses
// (SocketCAN or simulated), per the robot CAN config. Joint order of incoming frames is matched
// by name once (cached by the names span), so steady-state send() is allocation-free.
//
// E-stop (OutputFrame kFlagEstop): no motion targets are forwarded; instead every motor gets
// the damping command (kp=0, v=0, t=0, kd=damping_kd) or, with estop="disable", one exit-motor-
// mode frame. Non-finite targets for a joint are replaced by the damping command and counted.
//
// Link loss: a write refused because the interface is gone or down (link_gone(): an unplugged
// or re-enumerated USB-CAN adapter) makes the sink unhealthy, send() return kError and
// link_error() non-zero until a write succeeds again; the robot path faults the safety layer on
// it. Motor faults that replies report (over-current, over-voltage, ...; mit_codec.hpp
// motor_error()) are counted per joint in JointFeedback; the robot path faults the layer on
// them too. The record log is capped (record_max_bytes, rotated to PATH.prev) and can be reopened;
// it is written by its own thread (CandumpRecorder): send() only queues the frames.
#include <atomic>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "transports/can/bus.hpp"
#include "transports/can/can_config.hpp"
#include "transports/can/candump.hpp"
#include "transports/can/candump_recorder.hpp"
#include "transports/sink.hpp"

namespace anim::transports::can {

// [can] record_max_mb default: about 4 h of a 29-joint robot at 50 Hz (~5.5 GiB a day).
inline constexpr std::uint64_t kDefaultRecordMaxMb = 1024;

struct CanSinkOptions {
  RobotCanConfig config;
  // Overrides bus specs by bus name ("main" -> "sim:test"); a single unnamed override applies to
  // the first bus.
  std::vector<std::pair<std::string, std::string>> bus_overrides;
  std::string record_path;  // optional: also write every sent frame to this candump log
  // Rotate the log to record_path + ".prev" before it grows past this (0 = unlimited, the
  // default for offline tools; the daemon sets [can] record_max_mb, kDefaultRecordMaxMb).
  std::uint64_t record_max_bytes = 0;
  // Frames queued for the record writer thread; more are dropped and counted (never waited on).
  std::size_t record_ring_frames = kDefaultRecordRingFrames;
};

struct JointFeedback {
  std::atomic<float> position{0.f}, velocity{0.f}, torque{0.f};  // joint frame
  std::atomic<std::int64_t> t_mono_ns{0};  // when the last reply arrived (0 = never)
  std::atomic<int> temperature{0};
  std::atomic<int> error{0};  // error field of the last reply (protocol-specific, see mit_codec)
  // Replies whose error field reports a motor fault (motor_error()), counted since open, and
  // the code of the last of them. Only the last reply's `error` is kept, so the count is what
  // tells a watcher that a fault was reported since it last looked, even when later replies in
  // the same poll() no longer say so; the code is stored before the count (release).
  std::atomic<std::uint64_t> fault_replies{0};
  std::atomic<int> fault_code{0};
};

class CanSink final : public Sink {
 public:
  explicit CanSink(CanSinkOptions opts);
  ~CanSink() override;

  std::string_view name() const override { return name_; }
  Status open() override;
  SendResult send(const OutputFrame& frame) noexcept override;
  void poll() noexcept override;
  SinkStats stats() const override;
  void close() noexcept override;

  const RobotCanConfig& config() const { return opts_.config; }
  // Latest motor feedback per config joint (thread-safe reads).
  const JointFeedback& feedback(std::size_t joint) const { return feedback_[joint]; }
  std::uint64_t saturations(std::size_t joint) const { return saturations_[joint].load(); }
  std::uint64_t nonfinite_targets() const { return nonfinite_.load(); }
  std::uint64_t replies() const { return replies_.load(); }
  CanBus* bus(std::size_t i) { return i < buses_.size() ? buses_[i].get() : nullptr; }

  // errno of the lost link (see the top of this file), 0 while every bus takes frames. Any thread.
  int link_error() const noexcept { return link_errno_.load(std::memory_order_acquire); }
  // "ok", "bus-off", "closed", or which bus lost its link and why. Any thread; allocates.
  std::string link_detail() const;
  // "off", "ok" (with the rotation count and frames the full queue dropped), or the recording's
  // first error. Any thread; allocates.
  std::string record_detail() const;
  // Any thread (SIGHUP after logrotate moved the file): the record writer thread closes the log
  // and opens its path again, which also retries after a failure.
  void request_record_reopen() noexcept { recorder_.request_reopen(); }
  // Waits until the record writer has written every frame sent so far and handled earlier
  // reopen requests (tests, offline tools; never the publisher thread). False on timeout.
  bool sync_record(int timeout_ms = 2000) const { return recorder_.sync(timeout_ms); }

 private:
  void rebuild_map(const OutputFrame& f) noexcept;
  void send_all_special(MitSpecial s) noexcept;
  std::size_t flush_buses() noexcept;
  SendResult sent_or_dropped(std::size_t dropped) noexcept;
  void update_link() noexcept;

  CanSinkOptions opts_;
  std::string name_;
  std::vector<std::string> bus_specs_;
  std::vector<std::unique_ptr<CanBus>> buses_;
  std::vector<std::vector<CanFrame>> batch_;  // per bus, preallocated
  std::vector<std::size_t> batch_len_;
  std::vector<int> frame_to_cfg_;  // config joint index for each frame joint (-1 = unmapped)
  const std::string* map_names_ = nullptr;
  std::size_t map_size_ = static_cast<std::size_t>(-1);
  std::unique_ptr<JointFeedback[]> feedback_;
  std::unique_ptr<std::atomic<std::uint64_t>[]> saturations_;
  std::atomic<std::uint64_t> nonfinite_{0}, replies_{0};
  bool estop_disabled_ = false;  // estop="disable": FD already sent for this e-stop
  bool open_ = false;
  CandumpRecorder recorder_;
  SinkCounters counters_;
  std::atomic<bool> bus_off_{false};
  std::atomic<int> link_errno_{0}, link_bus_{-1};
};

Result<std::unique_ptr<CanSink>> make_can_sink(CanSinkOptions opts);

}  // namespace anim::transports::can
