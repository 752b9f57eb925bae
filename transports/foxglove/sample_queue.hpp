#pragma once
// Single-producer single-consumer ring of fixed-size samples: the publisher (real-time) thread
// pushes, the viewer's I/O thread pops. push() never blocks and never allocates; when the ring
// is full the new sample is dropped and counted (the consumer owns the older slots).
//
// Each side keeps a private copy of the other side's index and reads the shared one only when
// that copy says full (producer) or empty (consumer), and its own counters sit on its own cache
// line: a push then touches no line the consumer writes, except when the ring looks full.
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
    if (h - tail_seen_ >= N) {
      tail_seen_ = tail_.load(std::memory_order_acquire);
      if (h - tail_seen_ >= N) {
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return nullptr;
      }
    }
    return &slots_[h & (N - 1)];
  }
  void commit_push() noexcept {
    head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // Consumer: the oldest sample or nullptr; release it with pop() after use.
  const T* front() noexcept {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_seen_) {
      head_seen_ = head_.load(std::memory_order_acquire);
      if (t == head_seen_) return nullptr;
    }
    return &slots_[t & (N - 1)];
  }
  void pop() noexcept {
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // Any thread.
  uint64_t pushed() const noexcept { return head_.load(std::memory_order_relaxed); }
  uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  static constexpr size_t capacity() { return N; }

 private:
  std::array<T, N> slots_{};
  // Producer's line: written by the producer only.
  alignas(64) std::atomic<size_t> head_{0};
  std::atomic<uint64_t> dropped_{0};
  size_t tail_seen_ = 0;
  // Consumer's line: written by the consumer only.
  alignas(64) std::atomic<size_t> tail_{0};
  size_t head_seen_ = 0;
};

}  // namespace anim::foxglove
