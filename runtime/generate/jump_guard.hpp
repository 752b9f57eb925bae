#pragma once
// Jump guard: spreads one-frame steps of generated motion over a short ramp.
//
// The sampler now and then puts two neighbouring frames in different modes (the hand at the hip
// in one frame and above the head in the next: 0.76 m in 1/30 s, where no real clip moves any
// joint more than 0.343 m per frame). Re-sampling does not guarantee a cure and costs a second
// chain, which a stream cannot afford, so the step is removed in feature space instead: the pose
// channels (root height, ric, rot6d) get a ramp that takes the step's excess over the local
// velocity away on both sides of it, and, when the root itself jumped, the root velocity spike is
// spread over the same frames: the same travel, moved to frames whose facing can differ by a few
// degrees. A single frame out of line (there and straight back) is replaced by the mean of its
// neighbours instead. local_vel and contacts of the changed rows are recomputed from the result.
//
// Flickers come first: frames that alternate between two poses (a bow in every other frame, for
// eight frames) or a single frame out of line, with steps below the speed limit. Their rows get
// a [1 2 1]/4 filter, which removes an alternation completely and halves a lone spike, in a few
// passes; no real clip has a joint more than 0.108 m from its neighbours' mean.
// Frames before `first_mutable` (committed stream frames) are never changed.
#include <cstdint>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/decode.hpp"
#include "runtime/skeleton/features.hpp"

namespace anim::generate {

struct JumpGuardOptions {
  // A joint moving faster than this between two frames is a jump (m/s). 0 = guard off.
  double max_joint_speed = 0.0;
  double fps = 30.0;
  // Frames on each side of a jump that share the step (the ramp is up to 2x this long).
  int ramp_frames = 8;
  // Detect-and-spread rounds; a ramp can leave a smaller step next to a second jump.
  int max_passes = 3;
  // A joint farther than this from the mean of its two neighbouring frames, and going there and
  // back, is a flicker (m; 0 = no flicker smoothing). Only with max_joint_speed > 0.
  double max_joint_deviation = 0.0;
  // How the guard (and the caller, through `joints`) turns features into joints: the bundle's
  // [sampling] decode. The guard measures the motion that is shown.
  skeleton::DecodeOptions decode{};
};

struct JumpGuardReport {
  // Frame pairs above the limit before the guard: faster than max_joint_speed or, with
  // max_joint_deviation, a one-sided step that far off its neighbouring steps.
  int jumps_found = 0;
  // ... after it: a root step out of the committed frames (their velocity rows are history),
  // or what the passes did not reach.
  int jumps_left = 0;
  double max_step_before = 0.0;  // largest joint displacement between two frames (m)
  double max_step_after = 0.0;
  int flickers_found = 0;  // frames above max_joint_deviation before the guard
  int flickers_left = 0;   // ... after it
  // Whether the features may differ from the input (otherwise they are bit-identical).
  bool changed() const { return jumps_found > 0 || flickers_found > 0; }
};

// `features` is denormalised [frames, layout.dim], changed in place (frames >= first_mutable
// only). `joints` receives the positions of the result ([frames, J, 3], as decode_positions
// with options.decode), so callers need not recover them again. Non-finite features are an
// error (the callers reject or sanitise them before).
Result<JumpGuardReport> smooth_jumps(const skeleton::FeatureLayout& layout,
                                     std::vector<float>& features, int64_t frames,
                                     int64_t first_mutable, const JumpGuardOptions& options,
                                     std::vector<float>& joints);

}  // namespace anim::generate
