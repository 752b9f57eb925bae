#pragma once
// The streaming runtime: generator (model or fake) -> StreamCore + GeneratorWorker (generator
// thread) -> CommittedBuffer -> Publisher (publisher thread) -> sinks (ZeroMQ pose stream plus
// any transports::Sink added, e.g. CAN/VMC once retargeting feeds them).
//
// Lifecycle: create() loads the model and binds the stream socket (INACTIVE); activate() starts
// the threads; deactivate() settles the motion smoothly to a hold and stops them.
// handle_request() is the command protocol (docs/protocol.md): the ZeroMQ command loop and the
// viewer page's POST /api/command (viewer I/O thread) both call it, one at a time (a mutex); it
// never blocks on the model and never throws.
//
// Threads: the publisher thread (SCHED_FIFO) runs on_pose/on_frame/on_tick: retarget, safety and
// the sinks' send/poll, and the sends of meta (bytes built at create()) and status (bytes built
// by the status thread, a stream::PeriodicBuilder, and taken without blocking). It takes no lock a
// non-RT thread holds for long, and builds no msgpack map.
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
  Status activate();
  // Settles to a hold over params().settle_s (blocking), then stops the threads and closes sinks.
  void deactivate();
  bool active() const { return active_; }

  // Command protocol: request bytes -> reply bytes. Any thread; calls are serialized.
  std::string handle_request(std::string_view bytes);
  std::string framing_error_reply(const std::string& what);
  bool shutdown_requested() const { return shutdown_.load(); }
  void request_shutdown() { shutdown_ = true; }

  // SIGHUP: applies what can change live (stream/model sampling params, idle text, periods);
  // returns a note naming keys that need a restart (endpoints, rate, bundle).
  Result<std::string> reload(const RuntimeParams& p);

  // The status body (docs/protocol.md "status"): gathered from the components' statistics here,
  // encoded by transports/msgpack/status_codec.
  mpk::StatusMessage status_message() const;
  mpk::Value status_value() const;
  std::string status_line() const;  // one line for sd_notify STATUS= and logs
  // Main loop: a warning to log when the jump guard left jumps (JumpGuardWarning), or "".
  std::string jump_guard_warning();
  // True when the publisher thread ticked within max_age_ns (steady clock). That thread reads
  // the e-stop and drives the robot path, so the systemd watchdog is fed only while it runs.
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
  void on_pose(const stream::PoseFrame& f) noexcept;
  void on_frame(const stream::ModelFrame& f, const std::shared_ptr<const std::string>& t) noexcept;
  void on_tick(int64_t mono_ns) noexcept;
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
  zmqt::ZmqPoseSink* pose_sink_ = nullptr;    // owned by sinks_
  std::unique_ptr<RobotPath> robot_;          // null unless [robot]/[vmc] configured
  std::unique_ptr<foxglove::Viewer> viewer_;  // null unless [viewer] enabled
  std::vector<std::unique_ptr<transports::Sink>> sinks_;
  std::vector<std::string> joint_names_;
  std::string meta_bytes_;
  int64_t last_meta_ns_ = 0;                                 // publisher thread only
  std::unique_ptr<stream::PeriodicBuilder> status_builder_;  // the status topic's messages
  std::string status_out_;  // publisher thread: the message being sent (swapped with the box)
  // Written by reload() on the main thread, read on every tick.
  std::atomic<int64_t> meta_period_ns_{0}, status_period_ns_{0};
  std::atomic<int64_t> last_tick_ns_{0};
  std::atomic<uint64_t> rss_bytes_{0};
  uint64_t last_segment_ = 0;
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
