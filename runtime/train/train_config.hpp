#pragma once
// Training configuration (config/train/*.toml): data location, denoiser and text encoder sizes,
// optimisation recipe and bookkeeping intervals. Every key is checked; errors name file, key
// and line.
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/model/config.hpp"
#include "runtime/skeleton/decode.hpp"
#include "runtime/text/learned_encoder.hpp"

namespace anim::train {

struct OptimConfig {
  uint64_t seed = 10;
  int64_t steps = 100000;
  int64_t batch_size = 32;
  double lr = 1e-4;
  double weight_decay = 0.0;
  // The reference calls opt.step() twice per batch (reference doc section 9.1); false = one
  // step per iteration, the textbook recipe (see docs/training.md for the choice).
  bool double_step = false;
  int64_t min_crop = 30;
  int64_t max_crop = 200;
  double rpe_ratio = 0.5;        // probability that a batch element trains in RPE mode
  double content_balance = 0.0;  // CropSampler: 0 = clips uniform, 1 = content labels uniform
  // Speed augmentation (CropSampler::SpeedAugment): probability, fastest playback, contents it
  // applies to (empty = all). speed_prob 0 = off.
  double speed_prob = 0.0;
  double speed_max = 1.0;
  std::vector<std::string> speed_contents;
  // Two-segment crops (CropSampler's Composition): probability and cross-fade frames; 0 = off
  // (the reference trains on single-text crops).
  double composition_prob = 0.0;
  int64_t composition_blend = 10;
  int threads = 2;  // LibTorch intra-op threads
  // Per-timestep loss weight, applied to the x0 error whatever the model predicts: "none" = 1
  // (the reference's plain x0 loss); "min_snr" = min(SNR_t, gamma) (Hang et al. 2023, the same
  // weight as min(SNR, gamma) / (SNR + 1) on a v loss); "v" = 1 + SNR_t, the plain MSE on v
  // (for prediction = "v": on an x0 head it weights t = 0 by ~25,000); "edm" = 1 / out_t^2 of
  // the model's parameterisation (model/parameterisation.hpp) capped at min_snr_gamma: the
  // head's error weighs the same at every t up to the cap (x0: 1; v: "v" capped).
  std::string loss_weighting = "none";
  double min_snr_gamma = 5.0;
  // Weight of the velocity loss (MDM's L_vel, on the features' frame-to-frame differences),
  // added to each sample's x0 error before the timestep weight; 0 = off (the reference).
  double velocity_loss = 0.0;
  // Exponential moving average of the weights, updated every step (0 = off). With it on, a
  // checkpoint's bundle holds the averaged weights and the live ones sit beside them.
  double ema_decay = 0.0;
  // Linear learning-rate ramp over the first steps of this run (0 = none): a run initialised
  // from a bundle (--init) starts with a fresh optimiser, whose first Adam steps are large.
  int64_t warmup_steps = 0;
  // "clip": each crop draws its own length (the reference). "batch": one target length per
  // batch, each crop min(target, clip): the same length distribution per target without the
  // padding of mixing 30- and 200-frame crops in one batch.
  std::string crop_length = "clip";
  int64_t log_every = 50;
  int64_t val_every = 1000;
  int64_t val_batches = 4;
  double checkpoint_minutes = 5.0;
  int64_t keep_checkpoints = 2;
};

struct SamplingDefaults {  // stored in the bundle; used by `motion generate` and the daemon
  int steps = 20;
  double guidance = 1.5;
  double eta = 0.0;              // fast-sampler stochasticity (0 = DDIM, 1 = ancestral)
  int64_t condition_blend = 0;   // k: texts mixed over 2k frames after a boundary (0 = reference)
  int64_t attention_window = 0;  // narrowed attention window (0 = rpe_horizon)
  int64_t attention_window_min_t = 0;  // ... on the steps with t >= this
  int64_t attention_full_zone = 0;     // queries this close to a boundary keep the horizon
  double jump_guard_speed = 0.0;       // m/s; one-frame steps faster than this are spread (0 = off)
  double jump_guard_deviation = 0.0;   // m; frames this far out of line are smoothed (0 = off)
  skeleton::DecodeOptions decode;      // decode, decode_velocity_weight (absent: ric)
};

struct TrainConfig {
  std::string source;                  // file it was read from (for messages and provenance)
  std::string data_dir;                // dataset cache folder (contains dataset.bin)
  bool model_input_feats_set = false;  // else taken from the dataset
  model::FlowMDMConfig model;
  text::LearnedEncoderConfig text;  // out_dim is forced to model.clip_dim
  OptimConfig optim;
  SamplingDefaults sampling;
};

Result<TrainConfig> load_train_config(const std::string& path);
Result<TrainConfig> parse_train_config(const std::string& text, const std::string& source);
// TOML text of the whole configuration (stored in checkpoints and bundles).
std::string to_toml_string(const TrainConfig& c);

}  // namespace anim::train
