#pragma once
// The streaming runtime: generator (model or fake) -> StreamCore + GeneratorWorker (generator
// thread) -> CommittedBuffer -> Publisher (the playhead) -> RobotPath -> sinks (ZeroMQ pose
// stream plus any transports::Sink added, e.g. CAN/VMC once retargeting feeds them), all of the
// last three in one real-time tick, update().
//
// Lifecycle: create() loads the model and binds the stream socket (INACTIVE); activate() starts
// the threads beside the tick; the loop's owner calls update() every period; deactivate()
// settles the motion smoothly to a hold and stops the threads.
// handle_request() is the command protocol (docs/protocol.md): the ZeroMQ command loop and the
// viewer page's POST /api/command (viewer I/O thread) both call it, one at a time (a mutex); it
// never blocks on the model and never throws.
//
// Threads: the real-time tick, update(), runs on motiond's loop thread (engine::TickLoop,
// SCHED_FIFO); the generator worker and the status builder (stream::PeriodicBuilder) run
// beside it; handle_request() and the status accessors run on the command/viewer threads.
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>
#include <zmq.hpp>

#include "runtime/core/status.hpp"
#include "runtime/engine/params.hpp"
#include "runtime/engine/robot_path.hpp"
#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/generator_worker.hpp"
#include "runtime/stream/periodic_builder.hpp"
#include "runtime/stream/publisher.hpp"
#include "runtime/stream/stream_core.hpp"
#include "runtime/stream/tick_timing.hpp"
#include "transports/msgpack/status_codec.hpp"
#include "transports/msgpack/value.hpp"
#include "transports/sink.hpp"
#include "transports/zmq/pose_sink.hpp"

namespace anim::engine {

// motiond's warning when the stream's jump guard left one-frame steps in the motion (a model
// producing jumps the guard cannot spread): the first at once, then at most one per
// min_interval_s, each counting what happened since the previous one. Main loop only.
class JumpGuardWarning {
 public:
  explicit JumpGuardWarning(double min_interval_s = 60.0)
      : interval_ns_(static_cast<int64_t>(min_interval_s * 1e9)) {}
  // The line to log at now_ns (monotonic), or "" (no new jumps left, or too soon).
  std::string update(const stream::StreamStats::JumpGuardTotals& t, int64_t now_ns);

 private:
  int64_t interval_ns_;
  bool warned_ = false;
  int64_t last_ns_ = 0;
  stream::StreamStats::JumpGuardTotals seen_;  // the totals of the last warning
};

// What one tick did (Runtime::update). kStarting: fewer than 3 frames committed yet, so no pose
// went out (sinks were polled, meta/status sent as due); kHolding: a pose went out with the
// playhead held (the model fell behind, or settled); kPublished: a pose went out at full speed.
enum class TickResult : uint8_t { kStarting, kHolding, kPublished };

struct TickOutput {
  TickResult result = TickResult::kStarting;
  uint64_t seq = 0;             // the pose's sequence number (0: no pose)
  double frame = 0;             // the pose's model-time position [frames]
  uint64_t segment_id = 0;      // the pose's segment
  uint32_t flags = 0;           // the OutputFrame flags the sinks got (transports::kFlag*)
  uint32_t model_frames = 0;    // committed model frames passed and sent on the frame topic
  bool meta_sent = false;       // the meta message went out this tick
  bool status_sent = false;     // a status message (built off this thread) went out this tick
  bool motors_enabled = false;  // the robot path's motors after this tick
};

class Runtime {
 public:
  // `gen` overrides the model selection (tests); otherwise p.model decides (fake or bundle).
  static Result<std::unique_ptr<Runtime>> create(
      const RuntimeParams& p, std::unique_ptr<stream::WindowGenerator> gen = nullptr);
  // motiond --check-config: loads the model (or the fake) and checks the idle text and every
  // robot-path file (retarget config, URDF, safety config, CAN map) against it, as create()
  // would, without binding sockets, starting threads or touching hardware. Returns what would
  // run, in one line.
  static Result<std::string> check(const RuntimeParams& p);
  // SIGHUP: logrotate moved the [can] record log; reopened whether or not the config reloads.
  void reopen_logs() noexcept;
  ~Runtime();
  Runtime(const Runtime&) = delete;
  Runtime& operator=(const Runtime&) = delete;

  // Adds a sink that receives every OutputFrame (call before activate(); opened here).
  Status add_sink(std::unique_ptr<transports::Sink> s);
  // Starts the generator worker, the status builder and the viewer. Nothing ticks until the
  // owner of the loop (motiond: engine::TickLoop) calls update() every period.
  Status activate();
  // Settles to a hold over params().settle_s and stops the motors (blocking; both need the
  // loop still ticking), then stops the worker, the status builder and the viewer. The loop
  // is stopped after this; the sinks close when the Runtime is destroyed.
  void deactivate();

  // The real-time tick, once per period of [publish] rate_hz, from one thread only (the loop's).
  // In order: polls every sink; sends meta when its period is due and the status message the
  // status thread last built (taken by a try-lock swap, never built here); advances the
  // playhead (Publisher::advance: the committed buffer is only try-locked); for the pose:
  // retarget + safety (RobotPath::process: preallocated IK and limiter state), send() to every
  // sink (ZeroMQ pose, CAN, VMC), the joints message, and a copy into the viewer's preallocated
  // ring; then each model frame the playhead passed, on the frame topic. `now_ns` is
  // CLOCK_MONOTONIC (stamps the pose and the watchdog's "last tick"); the pose's wall time is
  // read here (CLOCK_REALTIME, vDSO).
  // Touches only: the Publisher's cache and pose buffers and its single-writer atomics (the
  // stats snapshot the status thread reads), the RobotPath's preallocated buffers and atomics,
  // the sinks' preallocated encoders/queues and their SinkCounters (the CAN sink hands record
  // lines to its writer thread through a bounded SPSC ring: a full ring counts a drop), the
  // viewer's SPSC ring, the status builder's try-lock box, and this object's tick-only members
  // (last_meta_ns_, last_segment_, status_out_, whose capacity is kept) and relaxed atomics.
  // Never: allocates after the first ticks (tests/runtime/engine/test_runtime_update_alloc.cpp),
  // takes a lock a non-RT thread can hold (only try-locks), does file I/O, blocks in a send (every
  // sink drops and counts instead), or throws. Output: what it did, in `out` and the result.
  TickResult update(int64_t now_ns, TickOutput& out) noexcept;
  // The loop's timing (engine::TickLoop writes it, the status reads it).
  stream::TickTiming& tick_timing() { return *timing_; }
  // The status's publisher section: the playhead's counters plus the loop's timing. Any thread.
  stream::PublisherStats publisher_stats() const;
  bool active() const { return active_; }

  // Command protocol: request bytes -> reply bytes. Any thread; calls are serialized.
  std::string handle_request(std::string_view bytes);
  std::string framing_error_reply(const std::string& what);
  bool shutdown_requested() const { return shutdown_.load(); }
  void request_shutdown() { shutdown_ = true; }

  // SIGHUP: applies what can change live (stream/model sampling params, idle text, periods);
  // returns a note naming keys that need a restart (endpoints, rate, bundle).
  Result<std::string> reload(const RuntimeParams& p);
  // SIGHUP with CURVE: re-reads [zmq] curve_clients_file (the running config's path) into the
  // ZAP handler; a file that cannot be read or parsed leaves the old allowlist in force (the
  // error says so). "" without CURVE. Touches neither the tick nor the sockets.
  Result<std::string> reload_allowlist();

  // The status body (docs/protocol.md "status"): gathered from the components' statistics here,
  // encoded by transports/msgpack/status_codec.
  mpk::StatusMessage status_message() const;
  mpk::Value status_value() const;
  std::string status_line() const;  // one line for sd_notify STATUS= and logs
  // Main loop: a warning to log when the jump guard left jumps (JumpGuardWarning), or "".
  std::string jump_guard_warning();
  // True when update() ran within max_age_ns (steady clock). The tick reads the e-stop and
  // drives the robot path, so the systemd watchdog is fed only while it runs.
  bool publisher_ticking(int64_t max_age_ns) const;
  // Reads the process's resident memory for the status. Called from the main loop, so that the
  // status thread's builds do no file I/O either.
  void sample_host();
  const RuntimeParams& params() const { return p_; }
  zmq::context_t& zmq_context() { return ctx_; }
  // What the command socket must bind with: the CURVE key of [zmq] curve_secret_key_file (the
  // ZAP handler that checks clients runs from create() on) or none.
  const zmqt::BindSecurity& bind_security() const { return bind_security_; }
  // The CURVE server public key ("" without CURVE), for the log.
  const std::string& curve_public_key() const { return curve_public_key_; }
  // The ZAP handler (null without CURVE): refusal reports for the log.
  zmqt::ZapHandler* zap() { return zap_.get(); }
  std::string stream_endpoint() const { return pose_sink_ ? pose_sink_->endpoint() : ""; }
  // "ws://host:port" of the Foxglove viewer, or "" when [viewer] is off.
  std::string viewer_address() const { return viewer_ ? viewer_->address() : ""; }
  // "http://host:port/" of the viewer page (the same port), or "" when [viewer] is off.
  std::string viewer_page_address() const { return viewer_ ? viewer_->page_address() : ""; }
  bool viewer_page_built() const { return viewer_ && viewer_->page_built(); }

  stream::StreamCore& core() { return *core_; }
  stream::Publisher& publisher() { return *pub_; }
  stream::CommittedBuffer& buffer() { return *buf_; }
  stream::WindowGenerator& generator() { return *gen_; }

 private:
  Runtime() = default;
  void send_pose(const stream::PoseFrame& f, TickOutput& out) noexcept;
  void send_model_frame(const stream::ModelFrame& f,
                        const std::shared_ptr<const std::string>& t) noexcept;
  mpk::Value meta_value() const;
  void feed_viewer(const stream::PoseFrame& f, const transports::OutputFrame& o) noexcept;
  std::string viewer_timeline_json() const;
  std::string viewer_publisher_json() const;

  RuntimeParams p_;
  zmq::context_t ctx_{1};
  // Declared before the sinks: it must outlive every CURVE socket (without a bound handler
  // libzmq admits any client).
  std::unique_ptr<zmqt::ZapHandler> zap_;
  zmqt::BindSecurity bind_security_;
  std::string curve_public_key_;
  std::unique_ptr<stream::WindowGenerator> gen_;
  std::unique_ptr<stream::CommittedBuffer> buf_;
  std::unique_ptr<stream::StreamCore> core_;
  std::unique_ptr<stream::GeneratorWorker> worker_;
  std::unique_ptr<stream::Publisher> pub_;
  std::unique_ptr<stream::TickTiming> timing_;
  zmqt::ZmqPoseSink* pose_sink_ = nullptr;    // owned by sinks_
  std::unique_ptr<RobotPath> robot_;          // null unless [robot]/[vmc] configured
  std::unique_ptr<foxglove::Viewer> viewer_;  // null unless [viewer] enabled
  std::vector<std::unique_ptr<transports::Sink>> sinks_;
  std::vector<std::string> joint_names_;
  std::string meta_bytes_;
  int64_t last_meta_ns_ = 0;                                 // tick only
  std::unique_ptr<stream::PeriodicBuilder> status_builder_;  // the status topic's messages
  std::string status_out_;  // tick only: the message being sent (swapped with the box)
  // Written by reload() on the main thread, read on every tick.
  std::atomic<int64_t> meta_period_ns_{0}, status_period_ns_{0};
  std::atomic<int64_t> last_tick_ns_{0};
  std::atomic<uint64_t> rss_bytes_{0};
  uint64_t last_segment_ = 0;  // tick only
  // Serializes handle_request() and reload() (which changes what requests read) between the
  // command loop and the viewer's HTTP command endpoint.
  std::mutex command_mu_;
  std::atomic<bool> shutdown_{false};
  std::atomic<bool> active_{false};  // read by status_value() on the status thread
  int64_t started_ns_ = 0;
  JumpGuardWarning jump_warning_;  // main loop only
};

// Resident set size of this process [bytes] (Linux /proc/self/statm).
uint64_t resident_bytes();

}  // namespace anim::engine
