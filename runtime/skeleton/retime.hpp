#pragma once
// Plays a feature sequence back at another pace: the same motion, `speed` times as fast.
// Training uses it to show the model short versions of gestures the capture only has slowly
// (every captured bow takes 2.3 s or more, so a 2 s "bow" request met only partial bows).
#include <cstdint>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/features.hpp"

namespace anim::skeleton {

// Longest output (feature frames) `frames` input frames give at `speed`.
int64_t retimed_length(int64_t frames, double speed);

// Unnormalised features [frames, F] -> [out_frames, F] of the same motion sampled at
// t = k * speed input frames (k = 0..out_frames; needs out_frames <= retimed_length). The
// features are decoded to joint positions and local rotations, those are interpolated (linear,
// slerp) and encoded again, rather than the velocity channels scaled in place, so every channel
// (foot contacts, the facing frame, root-relative positions) keeps the layout's definition.
// speed 1 reproduces the input up to the decode/encode round trip.
Result<std::vector<float>> retime_features(const FeatureLayout& layout, const float* features,
                                           int64_t frames, double speed, int64_t out_frames);

}  // namespace anim::skeleton
