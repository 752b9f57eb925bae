#pragma once
// The generator thread: runs StreamCore::cycle() whenever one is due (command pending or the
// committed lead running low) and sleeps otherwise. All model work happens on this thread.
#include <atomic>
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
  void wake();  // a command arrived: check now instead of at the next poll
  bool running() const { return running_.load(); }

 private:
  void run();
  StreamCore& core_;
  std::function<void()> on_start_;
  std::atomic<bool> running_{false}, stop_{false};
  std::mutex mu_;
  std::condition_variable cv_;
  bool woken_ = false;
  std::thread th_;
};

}  // namespace anim::stream
