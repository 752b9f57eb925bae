#pragma once
// Offline generation of one seamless composition from (text, frames) segments with a bundle:
// text encoding, the diffusion sampler (BPE by default), denormalisation and joint recovery.
#include <memory>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/diffusion/sampler.hpp"
#include "runtime/generate/bundle.hpp"
#include "runtime/generate/jump_guard.hpp"
#include "runtime/text/understanding.hpp"

namespace anim::generate {

struct SegmentRequest {
  std::string text;
  int64_t frames = 0;
};

// "walk:4" / "wave right hand:2.5" -> text and frames (seconds * fps, rounded). The text may
// itself contain ':'; the last one separates the seconds.
Result<SegmentRequest> parse_segment_arg(const std::string& arg, int fps);

struct Composition {
  int64_t frames = 0;
  int64_t feature_dim = 0;
  int num_joints = 0;
  std::vector<float> features_normalised;  // [frames, F]
  std::vector<float> features;             // denormalised [frames, F]
  std::vector<float> joints;               // [frames, J, 3] metres, y up
  std::vector<int64_t> segment_starts;     // first frame of each segment (+ frames at the end)
  std::vector<text::Understanding> understood;
  JumpGuardReport jump_guard;  // what the guard found and spread (features/joints are after it)
  double seconds_taken = 0;    // wall time of encoding + sampling + recovery
};

class Generator {
 public:
  explicit Generator(std::shared_ptr<Bundle> bundle)
      : bundle_(std::move(bundle)),
        condition_blend_(bundle_ ? bundle_->sampling.condition_blend : 0),
        jump_guard_speed_(bundle_ ? bundle_->sampling.jump_guard_speed : 0.0),
        jump_guard_deviation_(bundle_ ? bundle_->sampling.jump_guard_deviation : 0.0) {}
  // Options with the bundle's sampling defaults (steps, guidance, BPE step).
  diffusion::SampleOptions default_options() const;
  // Errors: a segment whose text has no known action (message lists the known actions), empty or
  // too short segments, non-finite model output.
  Result<Composition> compose(const std::vector<SegmentRequest>& segments,
                              const diffusion::SampleOptions& options);
  const Bundle& bundle() const { return *bundle_; }
  // Overrides the bundle's [sampling] condition_blend (0 = the reference's hard switch).
  void set_condition_blend(int frames) { condition_blend_ = frames; }
  int condition_blend() const { return condition_blend_; }
  // Overrides the bundle's [sampling] jump_guard_speed (m/s; 0 = off: the sampler's output as is).
  void set_jump_guard_speed(double metres_per_second) { jump_guard_speed_ = metres_per_second; }
  double jump_guard_speed() const { return jump_guard_speed_; }
  // Overrides the bundle's [sampling] jump_guard_deviation (m; 0 = no flicker smoothing).
  void set_jump_guard_deviation(double metres) { jump_guard_deviation_ = metres; }
  double jump_guard_deviation() const { return jump_guard_deviation_; }

 private:
  std::shared_ptr<Bundle> bundle_;
  int condition_blend_ = 0;
  double jump_guard_speed_ = 0.0;
  double jump_guard_deviation_ = 0.0;
};

// Denormalise + recover joint positions [T, J, 3] (the same path compose() uses).
Result<std::vector<float>> joints_from_normalised(const Bundle& b, const float* feats,
                                                  int64_t frames);

}  // namespace anim::generate
