#pragma once
// Wire format of the daemon's `status` (docs/protocol.md, "status"): the body of the status
// reply and of the periodic status message, as plain values. The engine fills a StatusMessage
// from its components' statistics; the key names, their order and their msgpack types live
// here only, in one field list that both encode_status and decode_status walk (so the two
// cannot drift apart). decode_status is for clients, tests and the fuzzer, and never throws.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/msgpack/value.hpp"

namespace anim::mpk {

struct StatusSegment {
  uint64_t segment_id = 0;
  std::string text;
  int64_t start_frame = 0;
  std::optional<int64_t> end_frame;  // nil: open
  bool idle = false;
};

struct JumpGuardStatus {
  uint64_t windows = 0, jump_windows = 0, left_windows = 0, jumps_spread = 0, jumps_left = 0;
  double max_step_before_m = 0;
  uint64_t flickers_smoothed = 0, flickers_left = 0;
};

struct GeneratorStatus {
  uint64_t cycles = 0;
  double last_cycle_ms = 0, ema_cycle_ms = 0, max_cycle_ms = 0;
  std::string last_mode;
  int last_window_frames = 0, last_steps = 0;
  uint64_t interrupt_cycles = 0;
  double ema_interrupt_ms = 0, max_interrupt_ms = 0;
  int steps = 0, lead_target_frames = 0;
  double realtime_factor = 0;
  bool degraded = false;
  std::string degradation;
  uint64_t errors = 0;
  std::string last_error;
  double align_rms_m = 0;
  JumpGuardStatus jump_guard;
};

struct PublisherStatus {
  uint64_t published = 0, model_frames = 0, underrun_events = 0, underrun_ticks = 0;
  bool holding = false;
  uint64_t late_ticks = 0, lock_misses = 0;
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0, wake_p99_us = 0, work_p99_us = 0;
  bool realtime = false;
  std::string realtime_error;  // on the wire only when not empty
};

struct StreamSocketStatus {
  std::string endpoint;
  uint64_t messages_sent = 0, dropped = 0;
};

struct ViewerStatus {
  std::string address;
  uint64_t clients = 0, connections = 0, refused = 0, poses = 0, queue_dropped = 0,
           client_dropped = 0, messages_sent = 0, bad_requests = 0;
  std::string page;  // the viewer page's URL
  bool page_built = false;
  uint64_t http_requests = 0, commands = 0;
};

// Present only with CURVE: the ZAP handler's counters (transports/zmq/security.hpp ZapStats),
// then what the sockets' monitors saw (the handshake_* fields, after the older ones).
struct SecurityStatus {
  uint64_t allowed_clients = 0, accepted = 0, refused = 0, refused_unknown_key = 0,
           refused_mechanism = 0, refused_other = 0, allowlist_reloads = 0,
           allowlist_reload_errors = 0;
  uint64_t handshake_succeeded = 0, handshake_failed = 0, handshake_failed_mechanism = 0,
           handshake_failed_crypto = 0, handshake_failed_protocol = 0, handshake_failed_other = 0,
           handshake_failed_auth = 0;
};

struct SinkStatus {
  std::string name;
  uint64_t sent = 0, dropped = 0, errors = 0;
  bool healthy = true;
};

struct StatusMessage {
  std::string state;  // starting, streaming, holding, settling, settled
  std::string model;
  bool fake = false;
  double fps = 0, rate_hz = 0, playhead_frame = 0;
  int64_t committed_end = 0;
  double lead_frames = 0;
  int64_t plan_end = 0;
  double plan_lead_frames = 0;
  uint64_t current_segment_id = 0;
  std::string current_text;
  std::vector<StatusSegment> timeline;
  GeneratorStatus generator;
  PublisherStatus publisher;
  StreamSocketStatus stream;
  std::optional<Value> robot;  // the robot path's own section, passed through
  std::optional<ViewerStatus> viewer;
  std::optional<SecurityStatus> security;
  std::vector<SinkStatus> sinks;
  double uptime_s = 0;
  uint64_t rss_bytes = 0;
};

Value encode_status(const StatusMessage& s);
// Errors name the key that is missing or of the wrong type.
Result<StatusMessage> decode_status(const Value& v);

}  // namespace anim::mpk
