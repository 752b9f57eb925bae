#pragma once
// A model bundle: one folder with everything needed to generate motion from text.
//
//   bundle.toml      format version, fps, feature layout, model + text encoder config,
//                    sampling defaults, training provenance
//   denoiser.animw   FlowMDM weights (ANIMW1 format, runtime/model)
//   text_encoder.pt  learned text encoder weights
//   vocab.txt        text vocabulary (runtime/text/vocabulary.hpp format)
//   mean.npy std.npy feature normalisation [F] float32
//   skeleton.toml    joint names, parents, rest offsets (metres) of the feature layout
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/model/flowmdm.hpp"
#include "runtime/skeleton/decode.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/skeleton/skeleton.hpp"
#include "runtime/text/learned_encoder.hpp"

namespace anim::generate {

inline constexpr int kBundleFormat = 1;

struct SamplingDefaults {
  int steps = 20;
  double guidance = 1.5;
  double eta = 0.0;  // fast-sampler stochasticity; bundles written before it existed: 0
  int bpe_denoising_step = 125;
  // k of model::blend_segment_boundaries: the 2k frames after a segment boundary mix the two
  // texts; 0 = the reference's hard switch, also for bundles written before the key existed.
  int condition_blend = 0;
  // diffusion::SampleOptions::attention_window / attention_window_min_t; 0 = the model's
  // horizon on every step, also for bundles written before the keys existed.
  int attention_window = 0;
  int attention_window_min_t = 0;
  int attention_full_zone = 0;
  // JumpGuardOptions::max_joint_speed (m/s) for what the bundle generates; 0 = off, also for
  // bundles written before the key existed.
  double jump_guard_speed = 0.0;
  // JumpGuardOptions::max_joint_deviation (m), used while the guard is on; 0 = no flicker
  // smoothing, also for bundles written before the key existed.
  double jump_guard_deviation = 0.0;
  // How features become joints ([sampling] decode, decode_velocity_weight; see
  // runtime/generate/decode_key.hpp); ric, the reference path, for bundles without the keys.
  skeleton::DecodeOptions decode{};
};

struct Bundle {
  std::string dir;
  std::string name;
  int fps = 30;
  std::string layout_name;
  skeleton::FeatureLayout layout;  // from layout_by_name(layout_name)
  skeleton::Skeleton skeleton;     // as stored in skeleton.toml
  std::vector<float> mean, std;
  model::FlowMDM model{nullptr};                      // eval mode
  std::shared_ptr<text::LearnedTextEncoder> encoder;  // eval mode
  SamplingDefaults sampling;
  std::map<std::string, std::string> training;  // provenance, free-form (see MODEL_CARD.md)

  int64_t feature_dim() const { return static_cast<int64_t>(mean.size()); }
};

// Every file is checked; errors name the file (and key/line for TOML). The model and the text
// encoder are put on `device` (refused as model::check_device does when it cannot be used).
Result<std::shared_ptr<Bundle>> load_bundle(const std::string& dir,
                                            torch::Device device = torch::kCPU);

struct BundleContents {
  std::string name = "default";
  int fps = 30;
  std::string layout_name;
  const skeleton::Skeleton* skeleton = nullptr;
  const std::vector<float>* mean = nullptr;
  const std::vector<float>* std = nullptr;
  const model::FlowMDM* model = nullptr;
  const text::LearnedTextEncoder* encoder = nullptr;
  SamplingDefaults sampling;
  std::map<std::string, std::string> training;
};
// Writes into `dir` (created); files are written under temporary names first and renamed, so a
// crash never leaves a half-written bundle that looks complete.
Status write_bundle(const std::string& dir, const BundleContents& c);

// The default bundle location: $ANIM_MODEL_DIR, else <source dir>/models/default when it exists,
// else <install prefix>/share/flowmotion/models/default. `source_dir` is usually ANIM_SOURCE_DIR.
std::string default_bundle_dir(const std::string& source_dir);

// skeleton.toml helpers (exposed for tests).
std::string skeleton_to_toml(const skeleton::Skeleton& s);
Result<skeleton::Skeleton> skeleton_from_toml(const std::string& text, const std::string& where);

}  // namespace anim::generate
