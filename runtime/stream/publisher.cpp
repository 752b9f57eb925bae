#include "runtime/stream/publisher.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>

#include "runtime/core/clock.hpp"
#include "runtime/stream/align.hpp"
#include "runtime/stream/interpolate.hpp"

namespace anim::stream {
Publisher::Publisher(PublisherParams p, CommittedBuffer& buf) : p_(p), buf_(buf) {
  const size_t n = static_cast<size_t>(buf.joints()) * 3;
  for (auto& f : cache_) f.joints.assign(n, 0.f);
  scratch_.joints.assign(n, 0.f);
  pose_frame_.joints.assign(n, 0.f);
}

void Publisher::settle(double seconds) {
  settle_len_ns_ = static_cast<int64_t>(std::max(0.0, seconds) * 1e9);
  settle_start_ns_ = clock_ns(CLOCK_MONOTONIC);
}

void Publisher::resume() { settle_start_ns_ = -1; }

bool Publisher::fetch(FrameIndex i, int slot) noexcept {
  if (cache_idx_[slot] == i) return true;
  for (int s = 0; s < 4; ++s) {
    if (cache_idx_[s] == i && s != slot) {
      cache_[slot].index = cache_[s].index;
      cache_[slot].segment_id = cache_[s].segment_id;
      std::copy(cache_[s].joints.begin(), cache_[s].joints.end(), cache_[slot].joints.begin());
      cache_[slot].root_pos = cache_[s].root_pos;
      cache_[slot].root_yaw = cache_[s].root_yaw;
      cache_text_[slot] = cache_text_[s];
      cache_idx_[slot] = i;
      return true;
    }
  }
  if (!buf_.read(i, cache_[slot], &cache_text_[slot])) {
    cache_idx_[slot] = -1;
    return false;
  }
  cache_idx_[slot] = i;
  return true;
}

const PoseFrame* Publisher::advance(int64_t mono, int64_t wall) noexcept {
  // The publisher may use the provisional plan up to the writer's freeze point; reading a frame
  // commits it.
  const FrameIndex b = buf_.begin(), e = buf_.readable_end();
  bump(ticks_n_);
  if (!started_) {
    if (e - b < 3) return nullptr;
    started_ = true;
    playhead_ = static_cast<double>(b);
    emitted_ = b - 1;
  }
  const double dp = p_.fps / p_.rate_hz;
  double speed = 1.0;
  bool settling = false, settled = false;
  const int64_t ss = settle_start_ns_.load();
  if (ss >= 0) {
    settling = true;
    const double len = static_cast<double>(settle_len_ns_.load());
    const double x = len <= 0 ? 1.0 : std::clamp((mono - ss) / len, 0.0, 1.0);
    speed = 0.5 * (1.0 + std::cos(x * 3.14159265358979));  // smooth ramp 1 -> 0
    settled = x >= 1.0;
  }
  const double limit = static_cast<double>(e - 2);
  const double avail = limit - playhead_;
  const double data_speed = std::clamp(avail / std::max(p_.soft_frames, 1e-3), 0.0, 1.0);
  const bool limited = data_speed < speed * 0.999 && !settled;
  const double step = dp * std::min(speed, data_speed);
  double p = std::min(playhead_ + step, limit);
  p = std::max(p, playhead_);

  const FrameIndex i = static_cast<FrameIndex>(std::floor(p));
  const float u = static_cast<float>(p - static_cast<double>(i));
  auto clampf = [&](FrameIndex k) { return std::clamp<FrameIndex>(k, b, e - 1); };
  bool ok = fetch(clampf(i - 1), 0) && fetch(clampf(i), 1) && fetch(clampf(i + 1), 2) &&
            fetch(clampf(i + 2), 3);
  if (ok) {
    playhead_ = p;
    buf_.playhead.store(p, std::memory_order_release);
    const size_t n = pose_frame_.joints.size();
    catmull_rom(cache_[0].joints.data(), cache_[1].joints.data(), cache_[2].joints.data(),
                cache_[3].joints.data(), u, pose_frame_.joints.data(), n);
    for (int k = 0; k < 3; ++k)
      pose_frame_.root_pos[k] = catmull_rom_scalar(cache_[0].root_pos[k], cache_[1].root_pos[k],
                                                   cache_[2].root_pos[k], cache_[3].root_pos[k], u);
    // As offsets from frame i: the unwrapped yaw grows without bound, and a float cubic of values
    // in the tens of thousands of radians rounds to mrad.
    const double y1 = cache_[1].root_yaw;
    const float dyaw = catmull_rom_scalar(static_cast<float>(cache_[0].root_yaw - y1), 0.f,
                                          static_cast<float>(cache_[2].root_yaw - y1),
                                          static_cast<float>(cache_[3].root_yaw - y1), u);
    pose_frame_.root_quat = yaw_quaternion(y1 + dyaw);
    const int near = u < 0.5f ? 1 : 2;
    pose_frame_.segment_id = cache_[near].segment_id;
    pose_frame_.segment_text = cache_text_[near];
    pose_frame_.frame = p;
  }
  pose_frame_.t_mono_ns = mono;
  pose_frame_.t_wall_ns = wall;
  pose_frame_.holding = limited || settled;
  ++pose_frame_.seq;

  bump(published_);
  if (!ok) bump(lock_misses_);
  if (limited) {
    bump(underrun_ticks_);
    if (!was_limited_) bump(underrun_events_);
  }
  was_limited_ = limited;
  holding_.store(limited || settled, std::memory_order_relaxed);
  settling_.store(settling, std::memory_order_relaxed);
  settled_.store(settled, std::memory_order_relaxed);
  playhead_out_.store(playhead_, std::memory_order_relaxed);
  return &pose_frame_;
}

const ModelFrame* Publisher::next_passed_frame() noexcept {
  if (!started_ || emitted_ >= static_cast<FrameIndex>(std::floor(playhead_))) return nullptr;
  if (!buf_.read(emitted_ + 1, scratch_, &scratch_text_)) return nullptr;
  ++emitted_;
  bump(model_frames_);
  return &scratch_;
}

void Publisher::tick(int64_t mono, int64_t wall) noexcept {
  const PoseFrame* pose = advance(mono, wall);
  if (!pose) return;
  for (auto& c : pose_) c(*pose);
  while (const ModelFrame* f = next_passed_frame())
    for (auto& c : frames_) c(*f, scratch_text_);
}

PublisherStats Publisher::stats() const {
  constexpr auto r = std::memory_order_relaxed;
  PublisherStats s;
  s.ticks = ticks_n_.load(r);
  s.published = published_.load(r);
  s.model_frames = model_frames_.load(r);
  s.underrun_ticks = underrun_ticks_.load(r);
  s.underrun_events = underrun_events_.load(r);
  s.lock_misses = lock_misses_.load(r);
  s.holding = holding_.load(r);
  s.settling = settling_.load(r);
  s.settled = settled_.load(r);
  s.playhead = playhead_out_.load(r);
  return s;
}

}  // namespace anim::stream
