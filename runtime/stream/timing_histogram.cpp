#include "runtime/stream/timing_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace anim::stream {

TimingHistogram::TimingHistogram() : bins_(std::make_unique<std::atomic<std::uint32_t>[]>(kBins)) {
  for (std::size_t k = 0; k < kBins; ++k) bins_[k].store(0, std::memory_order_relaxed);
}

void TimingHistogram::add(double us) noexcept {
  const double last = static_cast<double>(kBins - 1);
  auto& b = bins_[static_cast<std::size_t>(std::clamp(us / kBinUs, 0.0, last))];
  // Single writer: a load and a store, no read-modify-write (no locked instruction needed).
  b.store(b.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  if (us > max_us_.load(std::memory_order_relaxed)) max_us_.store(us, std::memory_order_relaxed);
}

TimingHistogram::Snapshot TimingHistogram::snapshot() const {
  Snapshot s;
  s.bins.resize(kBins);
  for (std::size_t k = 0; k < kBins; ++k) s.bins[k] = bins_[k].load(std::memory_order_relaxed);
  s.max_us = max_us_.load(std::memory_order_relaxed);
  return s;
}

double TimingHistogram::Snapshot::quantile(double q) const {
  std::uint64_t total = 0;
  for (auto c : bins) total += c;
  if (total == 0) return 0;
  const auto target = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(total)));
  std::uint64_t acc = 0;
  for (std::size_t k = 0; k < bins.size(); ++k) {
    acc += bins[k];
    if (acc >= target) return (static_cast<double>(k) + 1) * kBinUs;
  }
  return static_cast<double>(bins.size()) * kBinUs;
}

}  // namespace anim::stream
