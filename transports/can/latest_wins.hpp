#pragma once
// Fixed-capacity queue of pending TX frames keyed by CAN id: pushing a frame whose id is already
// queued replaces the queued payload in place (no stale backlog after a stop command), otherwise
// it is appended. Preallocated, allocation-free after construction.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "transports/can/can_frame.hpp"

namespace anim::transports::can {

class LatestWinsQueue {
 public:
  enum class Push : std::uint8_t { kAppended, kReplaced, kFull };

  explicit LatestWinsQueue(std::size_t capacity = 64) : slots_(capacity) {}

  Push push(const CanFrame& f) noexcept {
    for (std::size_t i = 0; i < size_; ++i) {
      CanFrame& q = slots_[(head_ + i) % slots_.size()];
      if (q.id == f.id) {
        q = f;
        return Push::kReplaced;
      }
    }
    if (size_ == slots_.size()) return Push::kFull;
    slots_[(head_ + size_) % slots_.size()] = f;
    ++size_;
    return Push::kAppended;
  }
  const CanFrame& front() const noexcept { return slots_[head_]; }
  void pop() noexcept {
    head_ = (head_ + 1) % slots_.size();
    --size_;
  }
  void clear() noexcept { head_ = size_ = 0; }
  bool empty() const noexcept { return size_ == 0; }
  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return slots_.size(); }

 private:
  std::vector<CanFrame> slots_;
  std::size_t head_ = 0, size_ = 0;
};

}  // namespace anim::transports::can
