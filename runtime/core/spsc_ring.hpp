#pragma once
// Bounded single-producer single-consumer ring of trivially copyable items: the hand-over from a
// real-time thread to a writer thread. Both ends are wait-free and allocation-free after
// construction; a full ring refuses the item (the producer counts the drop) instead of waiting.
#include <atomic>
#include <cstddef>
#include <memory>
#include <new>
#include <type_traits>

namespace anim {

template <class T>
class SpscRing {
  static_assert(std::is_trivially_copyable_v<T>, "items are copied in and out by value");

 public:
  // Holds at least `capacity` items (rounded up to a power of two, at least 2).
  explicit SpscRing(std::size_t capacity) {
    std::size_t n = 2;
    while (n < capacity) n *= 2;
    mask_ = n - 1;
    slots_ = std::make_unique<T[]>(n);
  }
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  std::size_t capacity() const noexcept { return mask_ + 1; }

  // Producer thread only. False (nothing stored) when the ring is full.
  bool try_push(const T& item) noexcept {
    const std::size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) > mask_) return false;
    slots_[h & mask_] = item;
    head_.store(h + 1, std::memory_order_release);  // publishes the slot to the consumer
    return true;
  }

  // Consumer thread only. False when the ring is empty.
  bool try_pop(T& out) noexcept {
    const std::size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return false;
    out = slots_[t & mask_];
    tail_.store(t + 1, std::memory_order_release);  // hands the slot back to the producer
    return true;
  }

  // Items pushed / popped so far (any thread; monotonic counters).
  std::size_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  std::size_t popped() const noexcept { return tail_.load(std::memory_order_acquire); }

 private:
  std::unique_ptr<T[]> slots_;
  std::size_t mask_ = 0;
  // On separate cache lines: each end writes its own index every item.
  alignas(64) std::atomic<std::size_t> head_{0};  // next slot the producer writes
  alignas(64) std::atomic<std::size_t> tail_{0};  // next slot the consumer reads
};

}  // namespace anim
