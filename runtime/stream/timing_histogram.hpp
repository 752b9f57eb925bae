#pragma once
// Timing samples of the publisher thread in 10 us bins up to 50 ms (longer ones land in the last
// bin), plus the exact maximum. One thread adds (the publisher, real-time); any thread reads a
// snapshot without a lock, so a status request never makes the tick wait. A snapshot taken while
// the writer adds may miss that one sample: each bin is read atomically, the set is not.
#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

namespace anim::stream {

class TimingHistogram {
 public:
  static constexpr double kBinUs = 10.0;
  static constexpr std::size_t kBins = 5000;

  struct Snapshot {
    std::vector<std::uint32_t> bins;
    double max_us = 0;
    // Upper edge of the bin holding quantile q [us]; 0 if empty.
    double quantile(double q) const;
  };

  TimingHistogram();
  // Single writer, wait-free, allocation-free.
  void add(double us) noexcept;
  // Any thread; allocates (the copy is the reader's, quantiles are computed on it).
  Snapshot snapshot() const;

 private:
  std::unique_ptr<std::atomic<std::uint32_t>[]> bins_;
  std::atomic<double> max_us_{0};
};

}  // namespace anim::stream
