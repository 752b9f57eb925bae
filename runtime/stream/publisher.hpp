#pragma once
// The playhead of the output stream: once per output tick advance() moves it through the
// committed frames and interpolates (Catmull-Rom) the pose to publish; next_passed_frame() then
// yields each model frame the playhead passed, once and in order (exact committed data at model
// rate, for recording). It never waits on the model: when the committed lead runs out it slows
// the playhead smoothly into a hold and counts an underrun.
//
// The daemon's real-time tick (engine::Runtime::update) calls advance() and next_passed_frame()
// itself; no thread lives here (the loop is engine::TickLoop, owned by motiond). Real-time
// contract of both calls: no lock a non-RT thread can hold for long (the committed buffer is
// only try-locked), no allocation after the first frames, no file I/O, no throw. Statistics are
// atomics written by the ticking thread alone, so stats() from any thread never makes it wait.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "runtime/stream/committed_buffer.hpp"

namespace anim::stream {

struct PublisherParams {
  double rate_hz = 50.0;      // output rate
  double fps = 30.0;          // model rate
  double soft_frames = 1.25;  // lead [frames] below which the playhead slows towards a hold
  // Ask for SCHED_FIFO on the tick thread (engine::TickLoop; falls back to normal scheduling
  // when not permitted; PublisherStats::realtime says which one runs).
  bool realtime = true;
  int rt_priority = 40;
};

struct PublisherStats {
  uint64_t ticks = 0;
  uint64_t published = 0;        // pose frames handed to consumers
  uint64_t model_frames = 0;     // model frames handed to frame consumers
  uint64_t underrun_ticks = 0;   // ticks that could not advance at full speed (no data)
  uint64_t underrun_events = 0;  // transitions into that state
  uint64_t lock_misses = 0;      // ticks that re-sent the last pose (writer held the lock)
  bool holding = false;
  bool settling = false;
  bool settled = false;
  double playhead = 0;
  // The loop's timing, the status's "publisher" section with the counters above: zero from
  // Publisher::stats(), filled by stream::TickTiming::fill() (the loop that calls the tick).
  uint64_t late_ticks = 0;     // wake-ups later than one full period
  bool realtime = false;       // the thread runs SCHED_FIFO
  std::string realtime_error;  // why not, when requested
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;  // |interval - period|
  // The two parts of the jitter: how late the thread woke after its deadline (scheduling:
  // the OS, the hypervisor, other threads) and how long a tick's own work took (consumers,
  // locks). Telling them apart is what makes a jitter figure actionable.
  double wake_p99_us = 0, wake_max_us = 0;
  double work_p99_us = 0, work_max_us = 0;
};

class Publisher {
 public:
  Publisher(PublisherParams p, CommittedBuffer& buf);
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // One tick at mono_ns/wall_ns (CLOCK_MONOTONIC / CLOCK_REALTIME): advances the playhead and
  // returns the pose to publish, or nullptr before the start (fewer than 3 frames committed).
  // The pose lives here and stays valid until the next advance(). The ticking thread only.
  const PoseFrame* advance(int64_t mono_ns, int64_t wall_ns) noexcept;
  // After advance(): the next committed model frame the playhead has passed, each once and in
  // order, or nullptr when none is left (or the writer holds the buffer: it comes next tick).
  // Valid, with passed_frame_text(), until the next call. The ticking thread only.
  const ModelFrame* next_passed_frame() noexcept;
  const std::shared_ptr<const std::string>& passed_frame_text() const noexcept {
    return scratch_text_;
  }

  // Ramp the playhead speed smoothly to zero over `seconds`, then hold the last pose. Any thread.
  void settle(double seconds);
  void resume();
  // Any thread, never blocks the tick (a copy of lock-free counters).
  PublisherStats stats() const;
  const PublisherParams& params() const { return p_; }

  // Callback adapter over advance()/next_passed_frame() for the stream tests that drive a
  // StreamCore and a Publisher without the daemon (tests/runtime/stream: their harnesses
  // record every pose and frame). The daemon does not use it: Runtime::update is its tick.
  using PoseConsumer = std::function<void(const PoseFrame&)>;
  using FrameConsumer =
      std::function<void(const ModelFrame&, const std::shared_ptr<const std::string>&)>;
  void add_pose_consumer(PoseConsumer c) { pose_.push_back(std::move(c)); }
  void add_frame_consumer(FrameConsumer c) { frames_.push_back(std::move(c)); }
  // advance(), the pose to each pose consumer, then every passed frame to each frame consumer.
  void tick(int64_t mono_ns, int64_t wall_ns) noexcept;

 private:
  bool fetch(FrameIndex i, int slot) noexcept;

  PublisherParams p_;
  CommittedBuffer& buf_;
  std::vector<PoseConsumer> pose_;
  std::vector<FrameConsumer> frames_;

  bool started_ = false;
  double playhead_ = 0;
  FrameIndex emitted_ = -1;
  std::array<ModelFrame, 4> cache_;
  std::array<std::shared_ptr<const std::string>, 4> cache_text_;
  std::array<FrameIndex, 4> cache_idx_{-1, -1, -1, -1};
  ModelFrame scratch_;
  std::shared_ptr<const std::string> scratch_text_;
  PoseFrame pose_frame_;
  bool was_limited_ = false;
  std::atomic<int64_t> settle_start_ns_{-1};
  std::atomic<int64_t> settle_len_ns_{0};

  // Single writer (the ticking thread); read lock-free by stats().
  static void bump(std::atomic<uint64_t>& a, uint64_t n = 1) noexcept {
    a.store(a.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
  }
  std::atomic<uint64_t> ticks_n_{0}, published_{0}, model_frames_{0}, underrun_ticks_{0},
      underrun_events_{0}, lock_misses_{0};
  std::atomic<bool> holding_{false}, settling_{false}, settled_{false};
  std::atomic<double> playhead_out_{0};
};

}  // namespace anim::stream
