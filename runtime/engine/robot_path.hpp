#pragma once
// The robot/avatar path of the daemon, run on the publisher thread once per output frame:
//   human joints -> Retargeter::step -> SafetyLayer::update -> OutputFrame robot_* + flags,
//   human joints -> AvatarRetargeter -> OutputFrame avatar_* (VMC).
// Safety is always the last stage before a robot transport: a frame that fails retargeting or
// holds a non-finite value reaches the layer as "no fresh frame" (hold / watchdog), never the wire.
//
// Lifecycle: create() (non-RT: loads configs, builds the CAN/VMC sinks, opens GPIO) ->
// take_sinks() into the Runtime -> process() per frame; the first good retargeted frame once
// every CAN-mapped joint has replied sets the start positions (from that motor feedback) and
// requests enable, unless the e-stop backend failed. Without feedback from every mapped joint
// within a few seconds the motors stay disabled for the run; status says why in both cases.
// While the motors are enabled, a CAN joint without a new reply for [can] feedback_timeout_ms, or
// a CAN link that is gone (the sink's link_error()), or a motor whose reply reports a fault
// (over-current, over-voltage, ...: mit_codec motor_error()), faults the safety layer (controlled
// stop, then motors off for the run); status and summary name the joint (and the motor's code)
// or the link.
// request_disable() + motors_enabled() let the daemon stop the motors before exiting.
#include <array>
#include <atomic>
#include <memory>
#include <msgpack.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/engine/params.hpp"
#include "runtime/stream/types.hpp"
#include "transports/msgpack/value.hpp"
#include "transports/output_frame.hpp"
#include "transports/sink.hpp"

namespace anim::retarget {
class RobotModel;
}

namespace anim::engine {

class RobotPath {
 public:
  // kCheckOnly (motiond --check-config) loads and cross-checks every file but touches no
  // hardware and builds no sink: no GPIO line is requested, no bus or socket opened, no log
  // created. The result is for the check only.
  enum class Mode { kRun, kCheckOnly };
  static Result<std::unique_ptr<RobotPath>> create(const RobotPathParams& p,
                                                   const stream::SkeletonInfo& human,
                                                   double rate_hz, Mode mode = Mode::kRun);
  ~RobotPath();
  RobotPath(const RobotPath&) = delete;
  RobotPath& operator=(const RobotPath&) = delete;

  // Sinks this path feeds (CAN, VMC); the Runtime owns them after this call.
  std::vector<std::unique_ptr<transports::Sink>> take_sinks();

  // Publisher thread, once per output frame, before any sink. Fills o.robot_*, o.avatar_* and
  // the estop/limited flags. Never throws.
  void process(transports::OutputFrame& o) noexcept;
  // msgpack payload of the `joints` topic for the last process() (empty without a robot).
  std::string_view joints_payload() const noexcept;
  // The base pose in that message (robot world frame; publisher thread, after process()).
  const std::array<float, 3>& root_position() const noexcept;
  const std::array<float, 4>& root_orientation_xyzw() const noexcept;
  // The robot (URDF) the path retargets to; nullptr without [robot] retarget.
  const retarget::RobotModel* robot_model() const noexcept;

  void request_disable() noexcept;
  // Any thread (SIGHUP): the [can] record log is closed and opened again at its path on the
  // publisher thread's next frame, so lines go to a new file after logrotate moved the old one.
  void reopen_logs() noexcept;
  bool motors_enabled() const noexcept { return motors_enabled_.load(); }
  bool has_robot() const noexcept;
  // The safety layer's state after the last process() ("running", ...; a static string); any
  // thread, lock-free (the viewer reads it on the publisher thread).
  const char* safety_state_name() const noexcept;

  // meta: {"robot": ..., joint names}; status: safety state, counters, why enable is blocked.
  mpk::Value meta_value() const;
  mpk::Value status_value() const;
  std::string summary() const;  // for the sd_notify STATUS= line, e.g. "robot running, motors on"
  // Why motors will not be enabled this run ("" = they may be). Any thread.
  std::string blocked_reason() const;

 private:
  RobotPath() = default;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::atomic<bool> motors_enabled_{false};
};

}  // namespace anim::engine
