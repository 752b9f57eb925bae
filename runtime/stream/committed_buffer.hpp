#pragma once
// The hand-over between the generator thread (writer) and the publisher thread (reader):
// a bounded ring of committed model frames plus the publisher's playhead. Once a frame is
// appended it is never modified (the "committed" guarantee). The reader uses try-locks only
// and copies into preallocated storage, so it never waits on the model.
#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "runtime/stream/types.hpp"

namespace anim::stream {

class CommittedBuffer {
 public:
  explicit CommittedBuffer(int joints, size_t capacity = 4096);

  // Writer (non-RT). Frames must continue at end() exactly.
  void append(const std::vector<ModelFrame>& frames);
  void register_segment(uint64_t id, const std::string& text);

  // First and one-past-last committed frame still held.
  FrameIndex begin() const noexcept { return begin_.load(std::memory_order_acquire); }
  FrameIndex end() const noexcept { return end_.load(std::memory_order_acquire); }
  int joints() const noexcept { return joints_; }

  // Reader (RT-safe): copies frame `i` (must be in [begin, end)); false when the lock is busy
  // or the frame is not held. `text` receives the segment text when non-null.
  bool read(FrameIndex i, ModelFrame& out, std::shared_ptr<const std::string>* text) noexcept;

  // Model-time position of the publisher [frames]; written by the publisher only.
  std::atomic<double> playhead{0.0};

 private:
  int joints_;
  size_t cap_;
  std::vector<ModelFrame> ring_;
  std::unordered_map<uint64_t, std::shared_ptr<const std::string>> texts_;
  std::atomic<FrameIndex> begin_{0}, end_{0};
  mutable std::mutex mu_;
};

}  // namespace anim::stream
