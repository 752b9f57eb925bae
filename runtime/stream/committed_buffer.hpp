#pragma once
// The hand-over between the generator thread (writer) and the publisher thread (reader).
//
// The ring holds three kinds of frames, in order:
//   [begin, end)            committed: handed to the publisher (or about to be); never change.
//   [end, readable_end)     provisional plan the publisher may still take; taking a frame
//                           commits it.
//   [readable_end, plan_end) provisional plan beyond the writer's freeze point: the cycle in
//                           flight will replace it, so the publisher must not take it.
// Keeping the plan provisional (instead of committing a whole cycle's worth of frames up
// front) is what lets a new command start a few frames after the playhead: only frames the
// publisher has actually read are promised. The reader uses try-locks only and copies into
// preallocated storage, so it never waits on the model.
#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <vector>

#include "runtime/stream/types.hpp"

namespace anim::stream {

class CommittedBuffer {
 public:
  static constexpr FrameIndex kNoLimit = std::numeric_limits<FrameIndex>::max();

  explicit CommittedBuffer(int joints, size_t capacity = 4096);

  // Writer (non-RT). Appends at plan_end() and commits everything (tests, bring-up).
  void append(const std::vector<ModelFrame>& frames);
  // Replaces the provisional plan from `from` on with `frames` and lifts the freeze.
  // Refused (false, nothing changed) when `from` is before end() or after plan_end(): a
  // committed frame is never replaced and the plan has no holes.
  bool replace_plan(FrameIndex from, const std::vector<ModelFrame>& frames);
  // Freezes the reader at `want`, raised to end() (frames already taken stay taken) and
  // lowered to plan_end(). Returns the freeze point actually set: the first frame the next
  // replace_plan() may start at.
  FrameIndex freeze_at(FrameIndex want);
  void unfreeze();
  void register_segment(uint64_t id, const std::string& text);

  FrameIndex begin() const noexcept { return begin_.load(std::memory_order_acquire); }
  // One past the last committed frame (frames the publisher has taken).
  FrameIndex end() const noexcept { return end_.load(std::memory_order_acquire); }
  // One past the last frame the publisher may take now.
  FrameIndex readable_end() const noexcept;
  FrameIndex plan_end() const noexcept { return plan_end_.load(std::memory_order_acquire); }
  int joints() const noexcept { return joints_; }
  // Segment texts held (bounded: those of frames in [begin, plan_end), or a few hundred).
  size_t segment_texts() const;

  // Reader (RT-safe): copies frame `i` (must be in [begin, readable_end)) and commits every
  // frame up to it; false when the lock is busy or the frame is not readable. `text`
  // receives the segment text when non-null.
  bool read(FrameIndex i, ModelFrame& out, std::shared_ptr<const std::string>* text) noexcept;

  // Model-time position of the publisher [frames]; written by the publisher only.
  std::atomic<double> playhead{0.0};

 private:
  void put(FrameIndex at, const ModelFrame& f);  // caller holds mu_
  // Writes `frames` from `from` on as the new plan end and lifts the freeze (caller holds mu_).
  void write_plan(FrameIndex from, const std::vector<ModelFrame>& frames);
  void drop_old_texts();  // caller holds mu_

  int joints_;
  size_t cap_;
  std::vector<ModelFrame> ring_;
  std::unordered_map<uint64_t, std::shared_ptr<const std::string>> texts_;
  std::vector<uint64_t> held_ids_;  // scratch of drop_old_texts()
  std::atomic<FrameIndex> begin_{0}, end_{0}, plan_end_{0}, limit_{kNoLimit};
  mutable std::mutex mu_;
};

}  // namespace anim::stream
