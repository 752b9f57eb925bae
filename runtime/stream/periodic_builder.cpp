#include "runtime/stream/periodic_builder.hpp"

#include <algorithm>
#include <exception>

namespace anim::stream {

PeriodicBuilder::PeriodicBuilder(Build build, const std::atomic<std::int64_t>& period_ns)
    : build_(std::move(build)), period_ns_(period_ns) {}

PeriodicBuilder::~PeriodicBuilder() { stop(); }

void PeriodicBuilder::start() {
  if (th_.joinable()) return;
  {
    std::lock_guard<std::mutex> lk(run_mu_);
    stop_ = false;
  }
  th_ = std::thread([this] { run(); });
}

void PeriodicBuilder::stop() {
  {
    std::lock_guard<std::mutex> lk(run_mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (th_.joinable()) th_.join();
}

bool PeriodicBuilder::try_take(std::string& out) noexcept {
  std::unique_lock<std::mutex> lk(box_mu_, std::try_to_lock);
  if (!lk.owns_lock() || !fresh_) return false;
  out.swap(box_);
  fresh_ = false;
  return true;
}

void PeriodicBuilder::run() {
  std::string next;
  std::unique_lock<std::mutex> lk(run_mu_);
  while (!stop_) {
    lk.unlock();
    try {
      next.clear();
      build_(next);
      {
        std::lock_guard<std::mutex> box(box_mu_);
        box_.swap(next);  // an untaken older message (the tick stalled) is replaced
        fresh_ = true;
      }
      builds_.fetch_add(1, std::memory_order_relaxed);
    } catch (const std::exception&) {
      // A failed build (e.g. allocation): skip this message, try again next period.
      errors_.fetch_add(1, std::memory_order_relaxed);
    }
    const auto period = std::max<std::chrono::nanoseconds>(
        std::chrono::nanoseconds(period_ns_.load(std::memory_order_relaxed)), kMinPeriod);
    lk.lock();
    cv_.wait_for(lk, period, [this] { return stop_; });
  }
}

}  // namespace anim::stream
