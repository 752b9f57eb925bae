#include "runtime/stream/timeline.hpp"

#include <algorithm>

namespace anim::stream {

Timeline::Timeline(std::string idle_text, FrameIndex queue_after_open_frames)
    : idle_text_(std::move(idle_text)), queue_after_open_(queue_after_open_frames) {}

Timeline::Timeline(const Timeline& o)
    : idle_text_(o.idle_text_),
      queue_after_open_(o.queue_after_open_),
      segs_(o.segs_),
      next_id_(o.next_id_.load()) {}

Timeline& Timeline::operator=(const Timeline& o) {
  if (this == &o) return *this;
  idle_text_ = o.idle_text_;
  queue_after_open_ = o.queue_after_open_;
  segs_ = o.segs_;
  next_id_ = o.next_id_.load();
  return *this;
}

const Segment& Timeline::append(const std::string& text, FrameIndex start,
                                std::optional<FrameIndex> frames, bool idle, uint64_t id) {
  Segment s;
  s.id = id != 0 ? id : allocate_id();
  s.text = text;
  s.start = start;
  if (frames) s.end = start + std::max<FrameIndex>(1, *frames);
  s.idle = idle;
  segs_.push_back(std::move(s));
  return segs_.back();
}

void Timeline::truncate_at(FrameIndex f) {
  while (!segs_.empty() && segs_.back().start >= f) segs_.pop_back();
  if (!segs_.empty()) {
    auto& b = segs_.back();
    if (!b.end || *b.end > f) b.end = f;
  }
}

void Timeline::fill_to(FrameIndex to) {
  if (segs_.empty()) {
    append(idle_text_, 0, std::nullopt, true, 0);
    return;
  }
  const auto& b = segs_.back();
  if (b.end && *b.end <= to) append(idle_text_, *b.end, std::nullopt, true, 0);
}

const Segment& Timeline::say_now(const std::string& text, std::optional<FrameIndex> frames,
                                 FrameIndex commit, uint64_t id) {
  fill_to(commit);
  truncate_at(commit);
  return append(text, commit, frames, false, id);
}

const Segment& Timeline::queue(const std::string& text, std::optional<FrameIndex> frames,
                               FrameIndex commit, uint64_t id) {
  fill_to(commit);
  auto& b = segs_.back();
  if (!b.end) {
    // An idle that has not begun is the automatic one after a bounded segment: the queued
    // segment takes its place, so the bounded one keeps its full length.
    if (b.idle) return say_now(text, frames, std::max(commit, b.start), id);
    b.end = std::max(commit, b.start + queue_after_open_);
  }
  // fill_to(commit) guarantees a bounded tail ends after commit, so starting at its end never
  // touches committed frames.
  return append(text, *segs_.back().end, frames, false, id);
}

const Segment& Timeline::stop(FrameIndex commit, uint64_t id) {
  fill_to(commit);
  truncate_at(commit);
  return append(idle_text_, commit, std::nullopt, true, id);
}

std::vector<Segment> Timeline::covering(FrameIndex from, FrameIndex to) {
  fill_to(to);
  std::vector<Segment> out;
  for (const auto& s : segs_) {
    const FrameIndex e = s.end.value_or(INT64_MAX);
    if (e > from && s.start < to) out.push_back(s);
  }
  return out;
}

const Segment* Timeline::at(FrameIndex f) {
  fill_to(f + 1);
  for (auto it = segs_.rbegin(); it != segs_.rend(); ++it)
    if (it->start <= f) return &*it;
  return nullptr;
}

void Timeline::prune(FrameIndex before) {
  while (segs_.size() > 1 && segs_.front().end && *segs_.front().end < before) segs_.pop_front();
}

}  // namespace anim::stream
