#pragma once
// Jerk statistics of real motion: our j_avg (the constant AUJ is measured against) and the
// distribution of per-frame jerk / per-window PJ that the safety layer scales its threshold from.
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/metrics/jerk.hpp"

namespace anim::data {
class MotionDataset;
}

namespace anim::eval {

// Normalised features of clip -> joint positions [T, J, 3] (denormalise + recover_positions).
Result<std::vector<float>> clip_joints(const data::MotionDataset& ds, size_t clip,
                                       int64_t* joints_out = nullptr);
// Same for any normalised feature block in the dataset's layout.
Result<std::vector<float>> features_to_joints(const data::MotionDataset& ds,
                                              const float* normalised, int64_t frames,
                                              int64_t* joints_out = nullptr);

struct Percentiles {
  double p50 = 0, p90 = 0, p99 = 0, p999 = 0, max = 0;
};
Percentiles percentiles(std::vector<double> v);

struct RealJerkStats {
  std::string split;
  int64_t clips = 0;
  int64_t frames = 0;        // jerk values (T-3 per clip)
  double j_avg = 0;          // mean per-frame jerk (max over joints, L1 xyz), m/frame^3
  Percentiles per_frame;     // m/frame^3
  Percentiles per_clip_max;  // max per-frame jerk of each clip
  // Random L_tr-frame windows of real clips scored like transitions: the "GT" row of PJ/AUJ.
  int windows = 0;
  TransitionJerk windows_jerk;
  Percentiles window_pj;  // PJ of single windows (max of that window's curve)
  int fps = 30;
};

Result<RealJerkStats> measure_real_jerk(const data::MotionDataset& ds, const std::string& split,
                                        int windows, uint64_t seed,
                                        int transition_len = kDefaultTransitionLen);

}  // namespace anim::eval
