#include "runtime/stream/generator_worker.hpp"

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

void GeneratorWorker::run() {
  if (on_start_) on_start_();
  while (!stop_) {
    // An exception must not end the thread (std::terminate, and the stream would starve);
    // cycle() already turns generator failures into errors, this catches the rest.
    try {
      if (core_.cycle()) continue;
    } catch (const std::exception& e) {
      core_.abandon_cycle(std::string("cycle failed: ") + e.what());
    } catch (...) {
      core_.abandon_cycle("cycle failed: unknown exception");
    }
    // Poll a few times per model frame: cheap, and bounds the reaction to a low lead.
    std::unique_lock<std::mutex> lk(mu_);
    cv_.wait_for(lk, std::chrono::milliseconds(5), [this] { return woken_ || stop_.load(); });
    woken_ = false;
  }
}

}  // namespace anim::stream
