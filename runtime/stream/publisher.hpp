#pragma once
// The publisher thread: at a fixed output rate it advances a playhead through the committed
// frames, interpolates (Catmull-Rom) and hands a PoseFrame to every pose consumer; each model
// frame the playhead passes is handed once, in order, to the frame consumers (exact committed
// data at model rate, for recording). It never waits on the model: when the committed lead
// runs out it slows the playhead smoothly into a hold and counts an underrun.
//
// Real-time contract of the publisher thread (tick() and run()): no lock a non-RT thread can
// hold for long (the committed buffer is only try-locked), no allocation after the first frames
// and no file I/O in the publisher itself; consumers promise the same. Statistics are atomics
// written by this thread alone, so stats() from any thread never makes the tick wait.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/timing_histogram.hpp"

namespace anim::stream {

struct PublisherParams {
  double rate_hz = 50.0;      // output rate
  double fps = 30.0;          // model rate
  double soft_frames = 1.25;  // lead [frames] below which the playhead slows towards a hold
  // Ask for SCHED_FIFO on the publisher thread (falls back to normal scheduling when not
  // permitted; PublisherStats::realtime says which one runs).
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
  uint64_t late_ticks = 0;       // wake-ups later than one full period
  bool holding = false;
  bool settling = false;
  bool settled = false;
  bool realtime = false;       // the thread runs SCHED_FIFO
  std::string realtime_error;  // why not, when requested
  double playhead = 0;
  double jitter_p50_us = 0, jitter_p99_us = 0, jitter_max_us = 0;  // |interval - period|
  // The two parts of the jitter: how late the thread woke after its deadline (scheduling:
  // the OS, the hypervisor, other threads) and how long a tick's own work took (consumers,
  // locks). Telling them apart is what makes a jitter figure actionable.
  double wake_p99_us = 0, wake_max_us = 0;
  double work_p99_us = 0, work_max_us = 0;
};

class Publisher {
 public:
  using PoseConsumer = std::function<void(const PoseFrame&)>;
  using FrameConsumer =
      std::function<void(const ModelFrame&, const std::shared_ptr<const std::string>&)>;
  using TickConsumer = std::function<void(int64_t mono_ns)>;

  Publisher(PublisherParams p, CommittedBuffer& buf);
  ~Publisher();
  Publisher(const Publisher&) = delete;
  Publisher& operator=(const Publisher&) = delete;

  // Register before start(); consumers run on the publisher thread and must not block.
  void add_pose_consumer(PoseConsumer c) { pose_.push_back(std::move(c)); }
  void add_frame_consumer(FrameConsumer c) { frames_.push_back(std::move(c)); }
  void add_tick_consumer(TickConsumer c) { ticks_.push_back(std::move(c)); }

  void start();
  void stop();
  // Ramp the playhead speed smoothly to zero over `seconds`, then hold the last pose.
  void settle(double seconds);
  void resume();
  // One tick with explicit clocks (the thread calls this; tests drive it directly). RT-safe.
  void tick(int64_t mono_ns, int64_t wall_ns) noexcept;
  // Any thread, never blocks the tick (a copy of lock-free counters; allocates).
  PublisherStats stats() const;
  const PublisherParams& params() const { return p_; }

 private:
  void run();
  bool fetch(FrameIndex i, int slot) noexcept;

  PublisherParams p_;
  CommittedBuffer& buf_;
  std::vector<PoseConsumer> pose_;
  std::vector<FrameConsumer> frames_;
  std::vector<TickConsumer> ticks_;
  std::thread th_;
  std::atomic<bool> stop_{false};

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
  int64_t last_mono_ = 0;

  // Single writer (the thread running tick()/run()); read lock-free by stats().
  static void bump(std::atomic<uint64_t>& a, uint64_t n = 1) noexcept {
    a.store(a.load(std::memory_order_relaxed) + n, std::memory_order_relaxed);
  }
  std::atomic<uint64_t> ticks_n_{0}, published_{0}, model_frames_{0}, underrun_ticks_{0},
      underrun_events_{0}, lock_misses_{0}, late_ticks_{0};
  std::atomic<bool> holding_{false}, settling_{false}, settled_{false};
  std::atomic<double> playhead_out_{0};
  // Result of the SCHED_FIFO request: -1 not asked (yet), 0 granted, else its errno.
  std::atomic<int> realtime_rc_{-1};
  TimingHistogram jitter_, wake_, work_;  // |interval - period|, wake-up lateness, tick work
};

}  // namespace anim::stream
