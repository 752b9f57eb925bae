#pragma once
// Features -> joint positions from different channels of the same frames.
//
// The model writes every pose three times over: ric (joint positions in the facing frame),
// rot6d (local rotations) and local_vel (per-frame displacements). recover_positions reads ric
// alone, frame by frame, so each frame's independent error shows as jitter. The decoders here
// also use the other channels:
//
//   kRic    recover_positions (HumanML3D's recover_from_ric); the reference path.
//   kFk     forward kinematics of the rot6d rotations on the layout skeleton's fixed bone
//           offsets, root position from the root channels. The root's own rotation is not in
//           the features (rot6d covers joints 1..J-1), so it is fitted per frame to the ric
//           positions of the root's children (a Kabsch fit of their rest offsets).
//   kFused  per joint and axis, the positions p that minimise
//             sum_k |p_k - ric_k|^2 + w * sum_k |p_{k+1} - p_k - vel_k|^2
//           (ric_k: the kRic position, vel_k: local_vel rotated into the world). One banded
//           (tridiagonal) system shared by every joint and axis. Low frequencies come from ric
//           (no drift), high ones from the velocities: frame-to-frame ric errors are damped by
//           1 / (1 + 4 w sin^2(omega / 2)), i.e. above omega ~ 1 / sqrt(w) rad/frame.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/features.hpp"

namespace anim::skeleton {

enum class Decode { kRic, kFk, kFused };

// "ric" | "fk" | "fused"; anything else is kInvalidArgument naming the known values.
Result<Decode> parse_decode(std::string_view name);
const char* decode_name(Decode d);

// Default velocity weight of kFused; see bench/results/decode.md for how it was chosen.
inline constexpr double kDefaultFusedVelocityWeight = 4.0;

struct DecodeOptions {
  Decode method = Decode::kRic;
  double velocity_weight = kDefaultFusedVelocityWeight;  // kFused only, >= 0 (0 = kRic)
  // kFused only: frames [0, pinned_frames) keep their ric positions and the rest is fitted
  // to them. A stream window's context rows were shown already; without pinning, a two-sided
  // fit would move them (and break the exact context alignment of runtime/stream/align.hpp).
  int64_t pinned_frames = 0;
  // Positions the pinned frames keep instead of their ric ([pinned_frames, J, 3], the decoded
  // frame, not owned; null = ric). For a stream: the joints already shown for the context rows,
  // turned into the window's frame, so the new frames continue what was shown.
  const float* pinned_positions = nullptr;
};

// features [T, F] (denormalised) -> world positions [T, J, 3] (float, metres), the same frame
// and root start as recover_positions. The policy applies as there.
Result<std::vector<float>> decode_positions(const FeatureLayout& layout, const float* features,
                                            int64_t frames, const DecodeOptions& options,
                                            NonFinitePolicy policy = NonFinitePolicy::kError);

Result<std::vector<float>> recover_positions_fk(const FeatureLayout& layout, const float* features,
                                                int64_t frames,
                                                NonFinitePolicy policy = NonFinitePolicy::kError);
Result<std::vector<float>> recover_positions_fused(const FeatureLayout& layout,
                                                   const float* features, int64_t frames,
                                                   double velocity_weight,
                                                   NonFinitePolicy policy = NonFinitePolicy::kError,
                                                   int64_t pinned_frames = 0,
                                                   const float* pinned_positions = nullptr);

}  // namespace anim::skeleton
