#pragma once
// Hyper-parameters of the FlowMDM denoiser; kept free of torch so configs can be handled cheaply.
#include <toml++/toml.h>

#include <cstdint>
#include <string>

#include "runtime/core/status.hpp"

namespace anim::model {

struct FlowMDMConfig {
  int64_t input_feats = 263;
  int64_t latent_dim = 512;
  int64_t num_layers = 8;  // (A,f) pairs -> 2*num_layers blocks
  int64_t heads = 4;
  int64_t dim_head = 64;  // attention inner width = heads*dim_head (256 in the reference)
  // Reference semantics: FF inner width = round(ff_size / latent_dim) * latent_dim (>= 1 x d).
  int64_t ff_size = 1024;
  int64_t clip_dim = 512;  // width of the text embeddings fed in
  int64_t rotary_dim = 32;
  int64_t rpe_horizon = 100;     // H: key j visible from query i iff |i-j| <= H
  double ape_scale_init = -1;    // -1 => latent_dim^-0.5
  double dropout = 0.1;          // embedding dropout after the APE addition (training only)
  double layer_dropout = 0.1;    // stochastic depth per block (training only)
  double cond_mask_prob = 0.1;   // used by the trainer to draw Conditions::cond_drop
  int bpe_denoising_step = 125;  // inference: APE iff t > 1000 - s (s=-1 APE always, 0 RPE always)
  // What the output head F predicts; forward() always returns x0. "x0": x0 = F (the reference).
  // "v": v-prediction (Salimans & Ho 2022) on the cosine schedule, written with the head
  // predicting -v: x0 = sqrt(abar_t) x_t + sqrt(1 - abar_t) F. The skip term makes low-noise
  // denoising the identity by construction, and at t = 999 -v ~ x0, so an x0-trained head is a
  // warm start (docs/training.md, "Parameterisation").
  // "x0_skip": EDM-style preconditioning (Karras et al. 2022) written for an x0 head,
  // x0 = c_skip(t) x_t / sqrt(abar_t) + (1 - c_skip(t)) F with c_skip = s^2 / (sigma_t^2 + s^2),
  // sigma_t^2 = (1 - abar_t) / abar_t the noise variance of the trivial estimate x_t/sqrt(abar)
  // and s = skip_sigma. EDM takes s = the data's std (1 here), which is the v form above up to
  // the scale of F; s is instead the error an x0 head is expected to have, so the blend weighs
  // the trivial estimate where it is better than the head (low noise) and the head elsewhere,
  // and an x0-trained head is a warm start at every t.
  std::string prediction = "x0";
  double skip_sigma = 1.0;  // s of "x0_skip"
  // T, the number of diffusion steps: the schedule is cosine(T), training draws t in [0, T),
  // the samplers respace from T. 1000 = the reference. The network always sees its timestep on
  // the reference's 0..999 scale, t_net = (t + 1) * 1000 / T - 1 (diffusion::network_timestep),
  // where cosine(1000) has the same alpha_bar as step t of cosine(T), so the weights of a
  // T = 1000 model are a warm start for any T (docs/model.md, "Number of diffusion steps").
  int diffusion_steps = 1000;

  int64_t ff_inner() const;
  int64_t attn_inner() const { return heads * dim_head; }
  Status validate(const std::string& where) const;
};

// Reads keys of [model] style table (all optional, defaults above); unknown keys are an error.
Result<FlowMDMConfig> config_from_toml(const toml::table& t, const std::string& where);
toml::table to_toml(const FlowMDMConfig& c);

}  // namespace anim::model
