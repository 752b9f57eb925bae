#pragma once
// The generator thread: runs StreamCore::cycle() whenever one is due (command pending or the
// committed lead running low) and sleeps otherwise. All model work happens on this thread.
// After a failed cycle it waits before the next attempt, doubling the wait while failures
// repeat: a persistent error (e.g. LibTorch failing on every call) leaves a cycle due forever, and
// retrying at once would pin a core and keep taking the stream core's lock. stop() and wake()
// cut the wait short.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>

#include "runtime/stream/stream_core.hpp"

namespace anim::stream {

class GeneratorWorker {
 public:
  // `on_start` runs first on the new thread (e.g. LibTorch thread settings).
  explicit GeneratorWorker(StreamCore& core, std::function<void()> on_start = {});
  ~GeneratorWorker();
  GeneratorWorker(const GeneratorWorker&) = delete;
  GeneratorWorker& operator=(const GeneratorWorker&) = delete;

  void start();
  void stop();  // joins; the cycle in flight finishes first
  void wake();  // a command arrived: check now instead of at the next poll (or retry wait)
  bool running() const { return running_.load(); }
  // Wait after the first failed cycle, doubled per further failure up to `max`. Call before
  // start().
  void set_retry_backoff(std::chrono::milliseconds first, std::chrono::milliseconds max);

 private:
  void run();
  std::chrono::milliseconds retry_wait() const;
  StreamCore& core_;
  std::function<void()> on_start_;
  std::atomic<bool> running_{false}, stop_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  bool woken_ = false;
  std::chrono::milliseconds retry_first_{5}, retry_max_{160};
  std::thread th_;
};

}  // namespace anim::stream
