#pragma once
// Online version of FlowMDM's jerk / PJ metric (flowmdm-reference section 5.1): per frame the
// third forward difference of every component (no division by dt -> units per frame^3), L1 over
// a joint's components, max over joints; PJ = max of that over a sliding window.
// configure() allocates; update() is RT-safe (no allocation, no locks, no throw).
#include <cstddef>
#include <vector>

#include "runtime/safety/safety_params.hpp"

namespace anim::safety {

struct JerkSample {
  bool valid = false;          // false until 4 frames have been seen since reset
  double jerk = 0.0;           // this frame, stream units / frame^3 (paper's units)
  double jerk_physical = 0.0;  // jerk / dt^3, stream units / s^3
  double pj = 0.0;             // max of `jerk` over the window
  double pj_physical = 0.0;
  double window_mean = 0.0;  // mean of `jerk` over the window (paper's j_avg analogue)
  int worst_joint = -1;      // joint that gave `jerk`
  double threshold = 0.0;    // in stream units / frame^3 at this stream's rate; 0 = none
  bool violation = false;    // pj > threshold (threshold > 0)
};

class JerkMonitor {
 public:
  // n_joints joints of params.components_per_joint values each, frames every dt seconds.
  Status configure(std::size_t n_joints, double dt, const JerkMonitorParams& params);
  void reset() noexcept;  // forget history (after a discontinuity the layer itself caused)
  // `values` has n_joints * components_per_joint entries. Non-finite values reset the history.
  JerkSample update(const double* values) noexcept;
  const JerkSample& last() const noexcept { return last_; }
  std::size_t violations() const noexcept { return violations_; }
  double threshold() const noexcept { return threshold_; }

 private:
  std::size_t n_values_ = 0, n_joints_ = 0, comps_ = 1;
  double dt_ = 0.02, threshold_ = 0.0;
  std::vector<double> hist_;     // 4 frames ring: [slot][value]
  std::size_t frames_seen_ = 0;  // frames in hist_ (saturates at 4)
  std::size_t head_ = 0;         // slot of the newest frame
  std::vector<double> window_;   // ring of per-frame jerk values
  std::size_t win_count_ = 0, win_head_ = 0;
  double win_sum_ = 0.0;
  std::size_t violations_ = 0;
  JerkSample last_;
};

}  // namespace anim::safety
