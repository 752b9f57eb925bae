#include "runtime/stream/committed_buffer.hpp"

#include <algorithm>

namespace anim::stream {

CommittedBuffer::CommittedBuffer(int joints, size_t capacity)
    : joints_(joints), cap_(std::max<size_t>(capacity, 16)), ring_(cap_) {
  for (auto& f : ring_) f.joints.assign(static_cast<size_t>(joints) * 3, 0.f);
}

void CommittedBuffer::put(FrameIndex at, const ModelFrame& f) {
  ModelFrame& slot = ring_[static_cast<size_t>(at % static_cast<FrameIndex>(cap_))];
  slot.index = at;
  slot.segment_id = f.segment_id;
  slot.joints.assign(f.joints.begin(), f.joints.end());
  slot.root_pos = f.root_pos;
  slot.root_yaw = f.root_yaw;
}

void CommittedBuffer::drop_old_texts() {
  // Segment texts no longer referenced by any held frame are dropped to bound memory. Found by
  // reference, not by id: ids do not rise in play order (an idle filler allocated by one cycle
  // gets a higher id than a command submitted before it that plays after it). A segment not in
  // the plan yet is registered again by the cycle that plans it.
  if (texts_.size() <= 256) return;
  held_ids_.clear();
  const FrameIndex e = plan_end_.load();
  for (FrameIndex i = begin_.load(); i < e; ++i) {
    const uint64_t id = ring_[static_cast<size_t>(i % static_cast<FrameIndex>(cap_))].segment_id;
    if (held_ids_.empty() || held_ids_.back() != id) held_ids_.push_back(id);  // runs of frames
  }
  std::sort(held_ids_.begin(), held_ids_.end());
  for (auto it = texts_.begin(); it != texts_.end();)
    it = std::binary_search(held_ids_.begin(), held_ids_.end(), it->first) ? std::next(it)
                                                                           : texts_.erase(it);
}

size_t CommittedBuffer::segment_texts() const {
  std::lock_guard<std::mutex> lk(mu_);
  return texts_.size();
}

void CommittedBuffer::write_plan(FrameIndex from, const std::vector<ModelFrame>& frames) {
  FrameIndex e = from;
  FrameIndex b = begin_.load();
  // The ring keeps the newest `cap_` frames: the oldest committed ones are dropped, never a
  // frame the reader may still need.
  for (const auto& f : frames) {
    put(e, f);
    ++e;
    if (e - b > static_cast<FrameIndex>(cap_)) b = e - static_cast<FrameIndex>(cap_);
  }
  begin_.store(b, std::memory_order_release);
  plan_end_.store(e, std::memory_order_release);
  limit_.store(kNoLimit, std::memory_order_release);
  drop_old_texts();
}

void CommittedBuffer::append(const std::vector<ModelFrame>& frames) {
  std::lock_guard<std::mutex> lk(mu_);
  write_plan(plan_end_.load(), frames);
  end_.store(plan_end_.load(), std::memory_order_release);
}

bool CommittedBuffer::replace_plan(FrameIndex from, const std::vector<ModelFrame>& frames) {
  std::lock_guard<std::mutex> lk(mu_);
  if (from < end_.load() || from > plan_end_.load()) return false;
  write_plan(from, frames);
  return true;
}

FrameIndex CommittedBuffer::freeze_at(FrameIndex want) {
  std::lock_guard<std::mutex> lk(mu_);
  const FrameIndex f = std::clamp(want, end_.load(), plan_end_.load());
  limit_.store(f, std::memory_order_release);
  return f;
}

void CommittedBuffer::unfreeze() {
  std::lock_guard<std::mutex> lk(mu_);
  limit_.store(kNoLimit, std::memory_order_release);
}

FrameIndex CommittedBuffer::readable_end() const noexcept {
  return std::min(plan_end_.load(std::memory_order_acquire),
                  limit_.load(std::memory_order_acquire));
}

void CommittedBuffer::register_segment(uint64_t id, const std::string& text) {
  std::lock_guard<std::mutex> lk(mu_);
  texts_.try_emplace(id, std::make_shared<const std::string>(text));
}

bool CommittedBuffer::read(FrameIndex i, ModelFrame& out,
                           std::shared_ptr<const std::string>* text) noexcept {
  std::unique_lock<std::mutex> lk(mu_, std::try_to_lock);
  if (!lk.owns_lock()) return false;
  if (i < begin_.load() || i >= std::min(plan_end_.load(), limit_.load())) return false;
  // Taking a frame promises it (and everything before it) to the outside world.
  if (i >= end_.load()) end_.store(i + 1, std::memory_order_release);
  const ModelFrame& f = ring_[static_cast<size_t>(i % static_cast<FrameIndex>(cap_))];
  out.index = f.index;
  out.segment_id = f.segment_id;
  // Same size every time, so assign() reuses the reader's storage (no allocation).
  out.joints.assign(f.joints.begin(), f.joints.end());
  out.root_pos = f.root_pos;
  out.root_yaw = f.root_yaw;
  if (text) {
    auto it = texts_.find(f.segment_id);
    if (it != texts_.end()) *text = it->second;
  }
  return true;
}

}  // namespace anim::stream
