#pragma once
// Builds a message on its own (non-real-time) thread every period and hands the newest one to
// the publisher thread, which only sends it: the ros2_control split of non-RT `prepare` and RT
// `perform`. Used for the status topic, whose map (stream, publisher, sink and robot statistics,
// strings, vectors) is built and msgpack-encoded here instead of on the tick.
//
// The hand-over is a latest-value box: the builder swaps its new bytes in under a mutex, the
// tick try-locks it and swaps them out. The tick never waits (a busy box is tried again next
// tick) and never allocates or frees: both sides swap std::string buffers, and the one the tick
// gives back is freed by the builder thread.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace anim::stream {

class PeriodicBuilder {
 public:
  // Fills `out` with the encoded message (builder thread; may allocate, lock, throw).
  using Build = std::function<void(std::string& out)>;
  // `period_ns` is read at every build (a live reload may change it); the builder waits at least
  // kMinPeriod between builds.
  PeriodicBuilder(Build build, const std::atomic<std::int64_t>& period_ns);
  ~PeriodicBuilder();
  PeriodicBuilder(const PeriodicBuilder&) = delete;
  PeriodicBuilder& operator=(const PeriodicBuilder&) = delete;

  static constexpr std::chrono::milliseconds kMinPeriod{10};

  void start();  // builds the first message at once
  void stop();
  // Publisher thread: the newest message not taken yet, swapped into `out`; false when there is
  // none or the builder holds the box this instant. Wait-free for the caller, allocation-free.
  bool try_take(std::string& out) noexcept;
  std::uint64_t builds() const noexcept { return builds_.load(std::memory_order_relaxed); }
  std::uint64_t build_errors() const noexcept { return errors_.load(std::memory_order_relaxed); }

 private:
  void run();

  Build build_;
  const std::atomic<std::int64_t>& period_ns_;
  std::mutex box_mu_;  // held by either side only for a swap
  std::string box_;
  bool fresh_ = false;
  std::mutex run_mu_;  // builder thread's sleep
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread th_;
  std::atomic<std::uint64_t> builds_{0}, errors_{0};
};

}  // namespace anim::stream
