#pragma once
// motiond's Foxglove viewer: the publisher thread hands every pose to a bounded lock-free
// queue (push never blocks; a full queue drops the new pose and counts it); the server's I/O
// thread drains it once per pose, timed to wake 1 ms after the pose is due (so its encoding and
// sends, and the clients' reading that they set off, run in the quiet part of the publisher's
// period instead of at random moments, some of them the publisher's own wake-up), encodes only
// the channels someone subscribed to and sends them (server.hpp). Channels and rates:
// docs/protocol.md "Foxglove WebSocket".
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/foxglove/robot_frames.hpp"
#include "transports/foxglove/sample_queue.hpp"
#include "transports/foxglove/scene.hpp"
#include "transports/foxglove/server.hpp"

namespace anim::foxglove {

struct ViewerParams {
  bool enabled = false;            // [viewer] enabled
  std::string host = "127.0.0.1";  // [viewer] host: a numeric address
  int port = 8765;                 // [viewer] port (0: any free port)
  bool allow_remote = false;       // [viewer] allow_remote: permit a non-loopback host
  int max_clients = 8;             // [viewer] max_clients
  int client_queue = 64;           // [viewer] client_queue: messages queued per client
  double status_period_s = 1.0;    // timeline / publisher statistics period
  // [viewer] web_root: the built page (index.html + assets/); "" = the one this build made
  // (default_web_root()).
  std::string web_root;
};

// Where this build put the page (CMake target viewer_web), "" when it could not build it.
std::string default_web_root();
// Why GET / has no page, for the reply and the log.
std::string web_missing_message(const std::string& web_root);

// The bind rule: loopback addresses (127.0.0.0/8, ::1) always; any other only with
// allow_remote (the viewer has no authentication yet). Returns the refusal, or ok with
// *warning set to the loud line to log for an allowed remote bind.
Status check_viewer_bind(const ViewerParams& p, std::string* warning);
bool is_loopback_address(const std::string& host);

// How long the viewer's I/O thread sleeps after a drain at `now` (CLOCK_MONOTONIC ns), given
// the newest pose it drained (-1: none yet): until 1 ms after the next pose is due at rate_hz;
// a late pose is polled for every 1 ms for up to 4 periods, then (no poses: not started,
// stopped) every 4 ms.
std::chrono::nanoseconds next_drain_wait(int64_t last_pose_ns, int64_t now, double rate_hz);

// Channel ids (stable within protocol version 1; docs/protocol.md).
enum ChannelId : uint32_t {
  kChSkeleton = 1,
  kChTimeline = 2,
  kChSafety = 3,
  kChJerk = 4,
  kChTiming = 5,
  kChPublisher = 6,
  kChRobotTransforms = 7,  // only with a robot
  kChRobotScene = 8,       // only with a robot
};

struct ViewerStats {
  uint64_t queued = 0;         // poses handed over by the publisher
  uint64_t queue_dropped = 0;  // poses dropped because the hand-over queue was full
  uint64_t encoded = 0;        // poses the I/O thread took
  ServerStats server;
};

class Viewer {
 public:
  // JSON texts built on the I/O thread every status_period_s (timeline also when the pose
  // stream's segment changes); either may be empty.
  struct Providers {
    std::function<std::string()> timeline;
    std::function<std::string()> publisher;
    // POST /api/command: msgpack request -> msgpack reply (the daemon's command handler),
    // called on the viewer's I/O thread. Empty: the page cannot send commands.
    std::function<std::string(std::string_view)> command;
  };
  // `robot`: the robot the daemon drives ([robot] retarget), or none; with one the robot
  // channels are advertised and the samples' robot fields are drawn (robot_frames.hpp).
  static Result<std::unique_ptr<Viewer>> create(
      const ViewerParams& p, SkeletonInfo sk, double rate_hz, Providers providers,
      std::vector<std::pair<std::string, std::string>> metadata = {},
      std::optional<retarget::RobotModel> robot = std::nullopt);
  ~Viewer();
  Viewer(const Viewer&) = delete;
  Viewer& operator=(const Viewer&) = delete;

  void start();
  void stop();

  // Publisher thread: fill the returned slot, then commit(). nullptr = queue full (dropped).
  PoseSample* begin_push() noexcept { return queue_.begin_push(); }
  void commit() noexcept { queue_.commit_push(); }

  ViewerStats stats() const;
  std::string address() const { return server_->address(); }
  // "http://host:port/", the page's address (same port as the WebSocket).
  std::string page_address() const;
  bool page_built() const { return page_built_; }
  uint16_t port() const { return server_->port(); }

  static std::vector<Channel> channels(bool robot = false);

 private:
  Viewer() = default;
  // I/O thread: encodes what the publisher handed over, returns how long to sleep before the
  // next call (timed to just after the next expected pose).
  std::chrono::nanoseconds drain();
  void encode(const PoseSample& s, int64_t now_ns);
  void send_status(bool timeline, bool publisher, uint64_t ts);

  ViewerParams p_;
  SkeletonInfo sk_;
  double rate_hz_ = 50;
  Providers providers_;
  bool page_built_ = false;
  std::unique_ptr<Server> server_;
  std::optional<RobotFrames> robot_;  // I/O thread only after create()
  SampleQueue<PoseSample, 64> queue_;
  std::atomic<uint64_t> encoded_{0};  // I/O thread writes, stats() reads
  int64_t last_pose_ns_ = -1;         // t_mono_ns of the newest pose drained (I/O thread)
  // I/O thread only: the last four poses (jerk), the last segment, the status clock.
  std::array<PoseSample, 4> hist_{};
  size_t hist_n_ = 0;
  uint32_t last_segment_ = UINT32_MAX;
  double last_frame_ = 0;  // model-time position of the last pose (the timeline's playhead)
  int64_t last_status_ns_ = 0;
};

}  // namespace anim::foxglove
