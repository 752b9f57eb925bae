#include "runtime/safety/jerk_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace anim::safety {

Status JerkMonitor::configure(std::size_t n_joints, double dt, const JerkMonitorParams& p) {
  if (n_joints == 0) return error(Errc::kInvalidArgument, "jerk monitor: no joints");
  if (!(dt > 0.0)) return error(Errc::kInvalidArgument, "jerk monitor: dt must be > 0");
  if (p.window_frames < 1)
    return error(Errc::kInvalidArgument, "jerk monitor: window_frames must be >= 1");
  if (p.components_per_joint < 1) {
    return error(Errc::kInvalidArgument, "jerk monitor: components_per_joint must be >= 1");
  }
  n_joints_ = n_joints;
  comps_ = static_cast<std::size_t>(p.components_per_joint);
  n_values_ = n_joints_ * comps_;
  dt_ = dt;
  // The reference is per frame^3 at the reference rate; jerk per frame^3 scales with dt^3, so
  // the same physical jerk at our rate is reference * (dt / dt_ref)^3.
  threshold_ = 0.0;
  if (p.reference_per_frame3 > 0.0) {
    const double dt_ref = p.reference_fps > 0.0 ? 1.0 / p.reference_fps : dt;
    const double r = dt / dt_ref;
    threshold_ = p.threshold_multiple * p.reference_per_frame3 * r * r * r;
  }
  hist_.assign(4 * n_values_, 0.0);
  window_.assign(static_cast<std::size_t>(p.window_frames), 0.0);
  violations_ = 0;
  reset();
  return Status::ok();
}

void JerkMonitor::reset() noexcept {
  frames_seen_ = 0;
  head_ = 0;
  win_count_ = 0;
  win_head_ = 0;
  win_sum_ = 0.0;
  last_ = JerkSample{};
  last_.threshold = threshold_;
}

JerkSample JerkMonitor::update(const double* values) noexcept {
  for (std::size_t k = 0; k < n_values_; ++k) {
    if (!std::isfinite(values[k])) {
      reset();
      return last_;
    }
  }
  head_ = (head_ + 1) & 3u;
  std::copy(values, values + n_values_,
            hist_.begin() + static_cast<std::ptrdiff_t>(head_ * n_values_));
  if (frames_seen_ < 4) ++frames_seen_;
  JerkSample s;
  s.threshold = threshold_;
  if (frames_seen_ < 4) {
    last_ = s;
    return s;
  }
  // Third forward difference over frames t-3..t: x3 - 3 x2 + 3 x1 - x0.
  const double* x3 = &hist_[head_ * n_values_];
  const double* x2 = &hist_[((head_ + 3) & 3u) * n_values_];
  const double* x1 = &hist_[((head_ + 2) & 3u) * n_values_];
  const double* x0 = &hist_[((head_ + 1) & 3u) * n_values_];
  double best = -1.0;
  int worst = -1;
  for (std::size_t j = 0; j < n_joints_; ++j) {
    double l1 = 0.0;
    for (std::size_t c = 0; c < comps_; ++c) {
      const std::size_t k = j * comps_ + c;
      l1 += std::fabs(x3[k] - 3.0 * x2[k] + 3.0 * x1[k] - x0[k]);
    }
    if (l1 > best) {
      best = l1;
      worst = static_cast<int>(j);
    }
  }
  // Sliding window; the peak is a plain scan (window is tens of frames, cheaper than a deque).
  const std::size_t w = window_.size();
  if (win_count_ == w) win_sum_ -= window_[win_head_];
  window_[win_head_] = best;
  win_sum_ += best;
  win_head_ = (win_head_ + 1) % w;
  if (win_count_ < w) ++win_count_;
  double pk = 0.0;
  for (std::size_t i = 0; i < win_count_; ++i) pk = std::max(pk, window_[i]);
  const double dt3 = dt_ * dt_ * dt_;
  s.valid = true;
  s.jerk = best;
  s.jerk_physical = best / dt3;
  s.pj = pk;
  s.pj_physical = pk / dt3;
  s.window_mean = win_sum_ / static_cast<double>(win_count_);
  s.worst_joint = worst;
  s.violation = threshold_ > 0.0 && pk > threshold_;
  if (s.violation) ++violations_;
  last_ = s;
  return s;
}

}  // namespace anim::safety
