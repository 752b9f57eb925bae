#pragma once
// Gaussian diffusion as the FlowMDM reference uses it (cosine schedule, 1000 steps, x0
// prediction, fixed-small variance) plus a respaced DDIM-style fast sampler and inpainting.
// A model's diffusion_steps T replaces the 1000 (the schedule is cosine(T)); the BPE rule and
// the attention window's lowest t stay on the 0..999 scale through network_timestep.
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/model/flowmdm.hpp"
#include "runtime/model/schedule.hpp"

namespace anim::diffusion {

// x_t = sqrt(abar_t) x0 + sqrt(1-abar_t) noise; t [B] int64; x0/noise [B,...]. float32 math with
// coefficients cast to float32 (as the reference _extract_into_tensor does).
torch::Tensor q_sample(const Schedule& s, const torch::Tensor& x0, const torch::Tensor& t,
                       const torch::Tensor& noise);

// One reference ancestral step: c1[t]*x0_hat + c2[t]*x_t + [t>0]*exp(0.5*logvar[t])*noise.
torch::Tensor p_sample_step(const Schedule& s, const torch::Tensor& x_t, int64_t t,
                            const torch::Tensor& x0_hat, const torch::Tensor& noise);

// Timesteps of a T-step model (T = total) visited by a K-step chain, descending from T-1 to 0
// (K >= T: all).
std::vector<int64_t> respaced_timesteps(int steps, int total = 1000);

enum class PeMode { kBpe, kApe, kRpe };

struct SampleOptions {
  // The model's diffusion_steps T (1000 for the reference) = ancestral DDPM; fewer = respaced
  // DDIM sampler; more is an error (the model has no such steps).
  int steps = 1000;
  double eta = 0.0;       // DDIM stochasticity for the respaced sampler (0 = deterministic)
  double guidance = 1.5;  // CFG scale s: u + s*(c-u); 1 = conditional only (one pass)
  PeMode pe_mode = PeMode::kBpe;
  int bpe_denoising_step = 125;  // APE iff t on the 0..999 scale > 1000 - s, on any chain
  // Narrowed attention window W (keys |i-j| <= W) on the steps with original t >=
  // attention_window_min_t, whatever their PE mode; later steps use the model's H. 0 = H on
  // every step (the reference). With H = 100 a 3 s segment after a walk attends mostly to
  // walking frames under RPE and loses its own action; queries within attention_full_zone
  // frames of a segment boundary keep H, so each transition is still formed from both sides
  // (a narrow window there lets the two sides disagree: one-frame jumps). docs/model.md,
  // "Attention window".
  int attention_window = 0;
  int attention_window_min_t = 0;
  int attention_full_zone = 0;
  uint64_t seed = 0;
  std::function<void(int step, int total)> progress;  // optional, called after each step
};

// Known frames imposed at every step (on the x0 prediction) and copied into the output, so
// they come back bit-identical.
struct Inpainting {
  torch::Tensor known;       // [T,F] float
  torch::Tensor known_mask;  // [T] bool
};

// x0 [T,F] for one composition (Conditions with B=1). CFG runs cond+uncond as ONE batch-2
// forward. Fails (never returns silently bad data) if the model produces NaN/inf.
// initial_noise [T,F] replaces the seeded x_T draw when given. Runs on the model's device
// (m->device()); the inputs may be anywhere, every noise draw comes from the seeded CPU
// generator (the same seed gives the same noise on every device), and the result is on the CPU.
Result<torch::Tensor> sample(model::FlowMDM& m, const model::Conditions& c, int64_t frames,
                             int64_t feats, const SampleOptions& opt,
                             const Inpainting* inpaint = nullptr,
                             const torch::Tensor* initial_noise = nullptr);

// Guided x0 prediction for a single step (B=1 conditions, x_t [T,F]); rpe decided by caller.
// Exposed for the streaming runtime, which may drive its own loop. Error on NaN/inf. The result
// is on the model's device.
Result<torch::Tensor> guided_x0(model::FlowMDM& m, const model::Conditions& c,
                                const torch::Tensor& x_t, int64_t t, bool rpe, double guidance);

// True if step t of a T-step model runs in RPE mode under the options' pe_mode / bpe rule
// (the rule reads t on the 0..999 scale, network_timestep).
bool step_uses_rpe(const SampleOptions& opt, int64_t t, int diffusion_steps = kReferenceSteps);

// The attention window of step t of a T-step model (0 = the model's H); attention_window_min_t
// is on the 0..999 scale.
int64_t step_attention_window(const SampleOptions& opt, int64_t t,
                              int diffusion_steps = kReferenceSteps);

}  // namespace anim::diffusion
