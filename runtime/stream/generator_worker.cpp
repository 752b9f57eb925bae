#include "runtime/stream/generator_worker.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <string>

namespace anim::stream {

GeneratorWorker::GeneratorWorker(StreamCore& core, std::function<void()> on_start)
    : core_(core), on_start_(std::move(on_start)) {}

GeneratorWorker::~GeneratorWorker() { stop(); }

void GeneratorWorker::start() {
  if (running_.exchange(true)) return;
  stop_ = false;
  th_ = std::thread([this] { run(); });
}

void GeneratorWorker::stop() {
  stop_ = true;
  wake();
  if (th_.joinable()) th_.join();
  running_ = false;
}

void GeneratorWorker::wake() {
  {
    std::lock_guard<std::mutex> lk(mu_);
    woken_ = true;
  }
  cv_.notify_one();
}

void GeneratorWorker::set_retry_backoff(std::chrono::milliseconds first,
                                        std::chrono::milliseconds max) {
  retry_first_ = std::max(first, std::chrono::milliseconds(1));
  retry_max_ = std::max(max, retry_first_);
}

std::chrono::milliseconds GeneratorWorker::retry_wait() const {
  auto w = retry_first_;
  for (uint32_t n = core_.consecutive_failures(); n > 1 && w < retry_max_; --n) w *= 2;
  return std::min(w, retry_max_);
}

void GeneratorWorker::run() {
  if (on_start_) on_start_();
  while (!stop_) {
    bool ran = false;
    // An exception must not end the thread (std::terminate, and the stream would starve);
    // cycle() already turns generator failures into errors, this catches the rest.
    try {
      ran = core_.cycle();
    } catch (const std::exception& e) {
      core_.abandon_cycle(std::string("cycle failed: ") + e.what());
      ran = true;
    } catch (...) {
      core_.abandon_cycle("cycle failed: unknown exception");
      ran = true;
    }
    const bool failed = ran && core_.consecutive_failures() > 0;
    if (ran && !failed) continue;
    // Otherwise poll a few times per model frame: cheap, and bounds the reaction to a low lead.
    const auto wait = failed ? retry_wait() : std::chrono::milliseconds(5);
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait_for(lk, wait, [this] { return woken_ || stop_.load(); });
    woken_ = false;
  }
}

}  // namespace anim::stream
