#pragma once
// Single-producer single-consumer ring of fixed-size samples: the publisher (real-time) thread
// pushes, the viewer's I/O thread pops. push() never blocks and never allocates; when the ring
// is full the new sample is dropped and counted (the consumer owns the older slots).
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace anim::foxglove {

template <typename T, size_t N>
class SampleQueue {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");

 public:
  // Producer: fill the slot in place (no copy of a big sample through the stack), then commit.
  T* begin_push() noexcept {
    const size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) >= N) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return nullptr;
    }
    return &slots_[h & (N - 1)];
  }
  void commit_push() noexcept {
    head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // Consumer: the oldest sample or nullptr; release it with pop() after use.
  const T* front() const noexcept {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[t & (N - 1)];
  }
  void pop() noexcept {
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  static constexpr size_t capacity() { return N; }

 private:
  std::array<T, N> slots_{};
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
  std::atomic<uint64_t> dropped_{0};
};

}  // namespace anim::foxglove
