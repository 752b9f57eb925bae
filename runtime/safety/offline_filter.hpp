#pragma once
// Offline use of the limiter on a whole joint trajectory (the `motion safety filter` command and
// tests): runs the frames through Limiter exactly as the daemon would at `params.rate_hz`, and
// reports what the limiter did and the paper-style jerk before and after. Not RT (allocates).
#include <cstdint>
#include <vector>

#include "runtime/safety/safety_params.hpp"

namespace anim::safety {

struct TrajectoryStats {
  double max_abs_v = 0, max_abs_a = 0, max_abs_j = 0;  // physical units, from differences
  double pj = 0;                                       // max per-frame jerk, rad/frame^3
  double mean_jerk = 0;                                // mean per-frame jerk, rad/frame^3
};

struct FilterReport {
  std::int64_t frames = 0;
  std::uint64_t clamped_targets = 0, nonfinite_targets = 0, interventions = 0, fallbacks = 0;
  double max_abs_deviation = 0;  // max |out - in| over finite inputs
  TrajectoryStats in, out;
};

// `frames` rows of `params.joints.size()` values (row-major). The limiter starts at rest at the
// first row's finite values. Output has the same shape.
Result<FilterReport> filter_trajectory(const SafetyParams& params, const float* in,
                                       std::int64_t frames, std::vector<float>& out);

TrajectoryStats trajectory_stats(const float* x, std::int64_t frames, std::size_t joints,
                                 double dt);

}  // namespace anim::safety
