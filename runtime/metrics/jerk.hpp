#pragma once
// Transition jerk metrics exactly as FlowMDM computes them (utils/metrics.py evaluate_jerk ->
// calculate_jerk): jerk is the third forward difference of joint positions in metres per frame^3
// (no dt), L1 over xyz, max over joints; windows of L_tr frames around every boundary are
// averaged into a curve; PJ = max(curve), AUJ = sum |curve - j_avg|.
// Pure C++ (no torch) so the daemon and the safety layer can score live motion with the same code.
// Arithmetic is float32 in the reference's order, so results match the fixture bit-for-bit-ish.
#include <cstdint>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::eval {

// Babel constant of the reference (utils/metrics.py); our own data's value lives in
// config/eval/constants.toml (see docs/evaluation.md).
inline constexpr double kReferenceBabelJAvg = 0.016383045;
inline constexpr int kDefaultTransitionLen = 30;

// A [T, J, 3] float32 joint-position array (metres), frame-major, not owned.
struct JointsView {
  const float* data = nullptr;
  int64_t T = 0;
  int64_t J = 0;
};

// Per-frame jerk of a whole sequence: T-3 values (empty if T < 4), m/frame^3.
// value[k] = max_j sum_xyz |p[k+3]-3p[k+2]+3p[k+1]-p[k]| computed as three forward differences.
std::vector<double> jerk_per_frame(const float* joints, int64_t T, int64_t J);
// Same, float32 result (the reference dtype).
std::vector<float> jerk_per_frame_f32(const float* joints, int64_t T, int64_t J);

// First frame of the transition window around boundary tau: tau - L_tr/2 (floor).
inline int64_t window_start(int64_t tau, int transition_len) { return tau - transition_len / 2; }

struct TransitionJerk {
  int transition_len = kDefaultTransitionLen;
  double j_avg = kReferenceBabelJAvg;
  // One row of (L_tr - 3) values per window, windows ordered composition by composition,
  // boundary by boundary.
  std::vector<std::vector<double>> per_window;
  // (composition index, first frame, tau) of every window, same order as per_window.
  struct Window {
    int64_t composition = 0;
    int64_t first_frame = 0;
    int64_t tau = 0;
  };
  std::vector<Window> windows;
  std::vector<double> curve;  // mean over windows, L_tr - 3 values, m/frame^3
  double pj = 0.0;            // max(curve), m/frame^3
  double auj = 0.0;           // sum |curve - j_avg|, m/frame^3 (summed over frames, no dt)
};

// boundaries[c] = the taus of composition c (tau_i = L_1 + ... + L_i, the first frame of segment
// i+1). Every window must lie inside its composition; otherwise kOutOfRange naming it.
// A composition with no boundaries contributes nothing; no window at all is kInvalidArgument.
Result<TransitionJerk> transition_jerk(const std::vector<JointsView>& comps,
                                       const std::vector<std::vector<int64_t>>& boundaries,
                                       int transition_len = kDefaultTransitionLen,
                                       double j_avg = kReferenceBabelJAvg);

// Boundaries from segment lengths: running sums without the last (tau_i = L_1 + ... + L_i).
std::vector<int64_t> boundaries_from_lengths(const std::vector<int64_t>& lengths);

// Physical units: a per-frame jerk value (m/frame^3) times fps^3 is m/s^3.
inline double to_m_per_s3(double per_frame3, double fps) { return per_frame3 * fps * fps * fps; }
inline double to_m_per_frame3(double per_s3, double fps) { return per_s3 / (fps * fps * fps); }

}  // namespace anim::eval
