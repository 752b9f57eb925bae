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
#include "runtime/text/learned_encoder.hpp"
#include "runtime/train/batch_sampler.hpp"
#include "runtime/train/train_config.hpp"

namespace anim::train {

struct StepStats {
  double loss = 0;
  int64_t valid_frames = 0;
};

// The sampler's speed augmentation from the [train] speed_* keys.
SpeedAugment speed_augment_of(const OptimConfig& o);

class TrainingSession {
 public:
  // `train`/`val` must outlive the session. model.input_feats must equal train.feature_dim.
  TrainingSession(const TrainConfig& cfg, text::Vocabulary vocab, const ClipSet& train,
                  const ClipSet* val);

  StepStats step();   // one optimisation iteration
  double validate();  // mean masked L2 over the fixed validation batches (NaN if none)
  int64_t steps_done() const { return step_; }

  // Checkpoint = model + encoder weights, optimiser state, step, RNG states (files in `dir`).
  Status save_state(const std::string& dir) const;
  Status load_state(const std::string& dir);
  // Only the denoiser and text-encoder weights of `dir` (a checkpoint or a bundle): fine-tuning
  // starts there with a fresh optimiser, step 0 and the config's seed.
  Status load_weights(const std::string& dir);

  model::FlowMDM& model() { return model_; }
  text::LearnedTextEncoder& encoder() { return *encoder_; }
  const TrainConfig& config() const { return cfg_; }
  int64_t num_parameters() const;

  // Masked L2 on x0 exactly as the reference (per-sample mean over valid frames and features,
  // then batch mean). x, y [B,T,F]; mask [B,T].
  static torch::Tensor masked_l2(const torch::Tensor& x, const torch::Tensor& y,
                                 const torch::Tensor& mask);

 private:
  struct ValBatch {
    Batch batch;
    torch::Tensor t, noise, rpe;
    std::vector<uint8_t> drop;
  };
  torch::Tensor loss_on(const Batch& b, const torch::Tensor& t, const torch::Tensor& noise,
                        const torch::Tensor& rpe, const torch::Tensor& cond_drop);

  TrainConfig cfg_;
  const ClipSet& train_;
  CropSampler sampler_;
  diffusion::Schedule schedule_;
  model::FlowMDM model_{nullptr};
  std::unique_ptr<text::LearnedTextEncoder> encoder_;
  std::unique_ptr<torch::optim::AdamW> opt_;
  std::mt19937_64 rng_;
  int64_t step_ = 0;
  std::vector<ValBatch> val_;
};

}  // namespace anim::train
