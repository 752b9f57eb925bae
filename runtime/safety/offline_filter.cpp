#include "runtime/safety/offline_filter.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/safety/limiter.hpp"

namespace anim::safety {

TrajectoryStats trajectory_stats(const float* x, std::int64_t frames, std::size_t n, double dt) {
  TrajectoryStats s;
  double sum = 0;
  std::int64_t cnt = 0;
  auto at = [&](std::int64_t t, std::size_t i) {
    return static_cast<double>(x[static_cast<std::size_t>(t) * n + i]);
  };
  for (std::int64_t t = 1; t < frames; ++t) {
    double frame_max = 0;
    bool have_j = false;
    for (std::size_t i = 0; i < n; ++i) {
      const double d1 = at(t, i) - at(t - 1, i);
      if (!std::isfinite(d1)) continue;
      s.max_abs_v = std::max(s.max_abs_v, std::fabs(d1) / dt);
      if (t >= 2) {
        const double d2 = d1 - (at(t - 1, i) - at(t - 2, i));
        if (std::isfinite(d2)) s.max_abs_a = std::max(s.max_abs_a, std::fabs(d2) / (dt * dt));
      }
      if (t >= 3) {
        const double d3 = at(t, i) - 3 * at(t - 1, i) + 3 * at(t - 2, i) - at(t - 3, i);
        if (std::isfinite(d3)) {
          s.max_abs_j = std::max(s.max_abs_j, std::fabs(d3) / (dt * dt * dt));
          frame_max = std::max(frame_max, std::fabs(d3));
          have_j = true;
        }
      }
    }
    if (have_j) {
      s.pj = std::max(s.pj, frame_max);
      sum += frame_max;
      ++cnt;
    }
  }
  s.mean_jerk = cnt ? sum / static_cast<double>(cnt) : 0.0;
  return s;
}

Result<FilterReport> filter_trajectory(const SafetyParams& params, const float* in,
                                       std::int64_t frames, std::vector<float>& out) {
  if (auto st = validate(params); !st) return st;
  const std::size_t n = params.joints.size();
  const double dt = 1.0 / params.rate_hz;
  Limiter lim;
  if (auto st = lim.configure(params.joints, dt); !st) return st;
  FilterReport rep;
  rep.frames = frames;
  out.assign(static_cast<std::size_t>(std::max<std::int64_t>(frames, 0)) * n, 0.0f);
  if (frames <= 0) return rep;
  std::vector<double> start(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double v = in[i];
    const auto& j = params.joints[i];
    start[i] = std::isfinite(v)
                   ? v
                   : (j.has_position_limits ? 0.5 * (j.min_position + j.max_position) : 0.0);
  }
  lim.reset(start.data());
  for (std::int64_t t = 0; t < frames; ++t) {
    const float* row = in + static_cast<std::size_t>(t) * n;
    const auto info = lim.step(row);
    rep.clamped_targets += info.clamped_targets;
    rep.nonfinite_targets += info.nonfinite_targets;
    rep.interventions += info.interventions;
    rep.fallbacks += info.fallbacks;
    for (std::size_t i = 0; i < n; ++i) {
      const double p = lim.positions()[i];
      out[static_cast<std::size_t>(t) * n + i] = static_cast<float>(p);
      if (std::isfinite(row[i]))
        rep.max_abs_deviation = std::max(rep.max_abs_deviation, std::fabs(p - row[i]));
    }
  }
  rep.in = trajectory_stats(in, frames, n, dt);
  // Stats of the output from the double state would be exact; float32 rounding of the written
  // file adds ~1e-7 rad noise that the third difference amplifies, so report the file as written.
  rep.out = trajectory_stats(out.data(), frames, n, dt);
  return rep;
}

}  // namespace anim::safety
