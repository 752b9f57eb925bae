#pragma once
// The timeline of text segments fed by commands. Segments are contiguous: each one ends where
// the next starts; the last may be open ("until replaced"). When a bounded tail runs out the
// idle action is appended automatically. Not thread-safe: the stream core owns it.
#include <atomic>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "runtime/stream/types.hpp"

namespace anim::stream {

class Timeline {
 public:
  // idle_text: fallback action; queue_after_open_frames: how long an open (non-idle) segment
  // keeps playing before a queued one takes over.
  Timeline(std::string idle_text, FrameIndex queue_after_open_frames);
  // Copies keep their own id counter: StreamCore forecasts replies on a copy, whose idle
  // fillers must not use up real ids.
  Timeline(const Timeline& o);
  Timeline& operator=(const Timeline& o);

  // Interrupt: drops everything at or after `commit` and starts `text` there.
  // `id` 0 allocates one; otherwise an id from allocate_id() (so a reply can name it early).
  const Segment& say_now(const std::string& text, std::optional<FrameIndex> frames,
                         FrameIndex commit, uint64_t id = 0);
  // Append after the last bounded segment; an open idle tail is replaced at `commit` (at its
  // start when it has not begun yet: the automatic idle after a bounded segment), an open
  // non-idle tail is closed at max(commit, its start + queue_after_open_frames).
  const Segment& queue(const std::string& text, std::optional<FrameIndex> frames, FrameIndex commit,
                       uint64_t id = 0);
  // Settle to rest: the idle action from `commit` on, queue cleared.
  const Segment& stop(FrameIndex commit, uint64_t id = 0);
  // Thread-safe.
  uint64_t allocate_id() { return next_id_.fetch_add(1); }

  // Segments overlapping [from, to), idle-filled so the range is fully covered.
  std::vector<Segment> covering(FrameIndex from, FrameIndex to);
  // Segment containing frame f (idle-filled); nullptr only before the first segment.
  const Segment* at(FrameIndex f);
  // Drops segments that ended before `before` (keeps memory bounded in a forever stream).
  void prune(FrameIndex before);

  const std::deque<Segment>& segments() const { return segs_; }
  void set_idle_text(std::string t) { idle_text_ = std::move(t); }
  const std::string& idle_text() const { return idle_text_; }

 private:
  void truncate_at(FrameIndex f);
  void fill_to(FrameIndex to);
  const Segment& append(const std::string& text, FrameIndex start, std::optional<FrameIndex> frames,
                        bool idle, uint64_t id);

  std::string idle_text_;
  FrameIndex queue_after_open_;
  std::deque<Segment> segs_;
  std::atomic<uint64_t> next_id_{1};
};

}  // namespace anim::stream
