#pragma once
// One training run's state: denoiser + text encoder, AdamW, diffusion schedule, crop sampler and
// every RNG, so that a checkpoint written here and loaded into a fresh session continues the run
// exactly (same batches, same noise, same stochastic depth draws).
#include <torch/torch.h>

#include <memory>
#include <random>
#include <string>

#include "runtime/core/status.hpp"
#include "runtime/diffusion/sampler.hpp"
#include "runtime/model/flowmdm.hpp"
#include "runtime/model/parameterisation.hpp"
#include "runtime/text/learned_encoder.hpp"
#include "runtime/train/batch_sampler.hpp"
#include "runtime/train/collective.hpp"
#include "runtime/train/train_config.hpp"

namespace anim::train {

struct StepStats {
  double loss = 0;
  int64_t valid_frames = 0;
};

// The sampler's speed augmentation from the [train] speed_* keys.
SpeedAugment speed_augment_of(const OptimConfig& o);
Composition composition_of(const OptimConfig& o);
// Conditions for rows of one or two text segments (Batch::splits; first/second [B,clip]).
model::Conditions two_segment_conditions(const torch::Tensor& first, const torch::Tensor& second,
                                         const std::vector<int64_t>& splits, int64_t T,
                                         const torch::Tensor& cond_drop);

class TrainingSession {
 public:
  // `train`/`val` must outlive the session. model.input_feats must equal train.feature_dim.
  // The denoiser and encoder are initialised on the CPU (the same weights whatever the device),
  // then moved to `device` (a usable one: model::check_device); batches, optimiser state and
  // EMA live there, checkpoints hold CPU tensors and load onto the session's device.
  TrainingSession(const TrainConfig& cfg, text::Vocabulary vocab, const ClipSet& train,
                  const ClipSet* val, torch::Device device = torch::kCPU);

  StepStats step();  // one optimisation iteration
  // The same on given inputs (t [B] long, noise like b.x0, rpe [B] float, drop [B] bool), on any
  // device (moved to the session's).
  StepStats step_on(const Batch& b, const torch::Tensor& t, const torch::Tensor& noise,
                    const torch::Tensor& rpe, const torch::Tensor& drop);

  // Data-parallel training (`group` outlives the session; nullptr = one process). Each step's
  // gradients are averaged over the ranks before the update, as PyTorch DDP does (a parameter
  // unused on some ranks counts as zero there, one unused on every rank keeps no gradient), so
  // every rank applies the same update; the returned loss is the ranks' mean and valid_frames
  // their sum. Call sync_from_root() once after loading, before the first step.
  void set_group(Collective* group) { group_ = group; }
  // Every rank takes rank 0's weights, EMA, optimiser state, step and frame count; then each
  // rank's batch and noise RNGs are re-seeded from (seed, step, rank) so ranks draw different
  // batches (a multi-rank run resumes reproducibly for the same world size, not bit-exactly).
  void sync_from_root();
  double validate();  // mean masked L2 over the fixed validation batches (NaN if none)
  int64_t steps_done() const { return step_; }

  // Checkpoint = model + encoder weights, optimiser state, step, RNG states (files in `dir`).
  Status save_state(const std::string& dir);
  Status load_state(const std::string& dir);
  // Only the denoiser and text-encoder weights of `dir` (a checkpoint or a bundle): fine-tuning
  // starts there with a fresh optimiser, step 0 and the config's seed.
  Status load_weights(const std::string& dir);

  model::FlowMDM& model() { return model_; }
  text::LearnedTextEncoder& encoder() { return *encoder_; }
  const TrainConfig& config() const { return cfg_; }
  const torch::Device& device() const { return device_; }
  int64_t num_parameters() const;

  // Masked L2 on x0 exactly as the reference (per-sample mean over valid frames and features,
  // then batch mean). x, y [B,T,F]; mask [B,T] (same device).
  static torch::Tensor masked_l2(const torch::Tensor& x, const torch::Tensor& y,
                                 const torch::Tensor& mask);
  // The same error per sample [B] (mean over its valid frames and features).
  static torch::Tensor masked_l2_per_sample(const torch::Tensor& x, const torch::Tensor& y,
                                            const torch::Tensor& mask);
  // Loss weight of each timestep [B] float on the x0 error for [train] loss_weighting ("none":
  // ones; "min_snr": min(SNR_t, gamma); "v": 1 + SNR_t, the plain MSE on v), with
  // SNR_t = abar_t / (1 - abar_t).
  static torch::Tensor loss_weights(const diffusion::Schedule& s, const torch::Tensor& t,
                                    const std::string& weighting, double gamma);
  // "edm": 1 / out[t]^2 capped at `cap`, so the head's own error counts the same at every t
  // (Karras et al. 2022's lambda for their c_out) until the cap, where the skip term takes over.
  static std::vector<double> edm_weights(const model::OutputCoefficients& k, double cap);

  // EMA of the weights ([train] ema_decay > 0). ema_update: ema <- d ema + (1 - d) live, with
  // d = min(decay, (1 + n) / (10 + n)) for the n-th update, so early averages are not dominated
  // by the initial weights. swap_ema exchanges live and averaged weights (twice = unchanged).
  bool has_ema() const { return !ema_.empty(); }
  void ema_update();
  void swap_ema();
  int64_t frames_seen() const { return frames_seen_; }
  double validate_live();  // validate() of the live weights (validate() uses the EMA if on)

 private:
  struct ValBatch {
    Batch batch;
    torch::Tensor t, noise, rpe;
    std::vector<uint8_t> drop;
  };
  torch::Tensor loss_on(const Batch& b, const torch::Tensor& t, const torch::Tensor& noise,
                        const torch::Tensor& rpe, const torch::Tensor& cond_drop);
  model::Conditions composition_conditions(const Batch& b, int64_t T,
                                           const torch::Tensor& cond_drop);

  TrainConfig cfg_;
  torch::Device device_;
  const ClipSet& train_;
  CropSampler sampler_;
  diffusion::Schedule schedule_;
  model::FlowMDM model_{nullptr};
  std::unique_ptr<text::LearnedTextEncoder> encoder_;
  std::unique_ptr<torch::optim::AdamW> opt_;
  std::mt19937_64 rng_;
  int64_t step_ = 0;
  int64_t frames_seen_ = 0;
  std::vector<torch::Tensor> params_;  // denoiser then encoder, the optimiser's order
  std::vector<torch::Tensor> ema_;     // same order; empty = EMA off
  int64_t ema_updates_ = 0;
  torch::Tensor edm_weight_;  // [diffusion_steps], loss_weighting = "edm"
  double validate_current();
  void ema_reset();  // ema <- live
  std::vector<ValBatch> val_;
  Collective* group_ = nullptr;
  void average_gradients(StepStats* st);
};

}  // namespace anim::train
