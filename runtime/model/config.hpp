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

  int64_t ff_inner() const;
  int64_t attn_inner() const { return heads * dim_head; }
  Status validate(const std::string& where) const;
};

// Reads keys of [model] style table (all optional, defaults above); unknown keys are an error.
Result<FlowMDMConfig> config_from_toml(const toml::table& t, const std::string& where);
toml::table to_toml(const FlowMDMConfig& c);

}  // namespace anim::model
