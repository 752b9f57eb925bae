#pragma once
// FlowMDM denoiser (Barquero et al., CVPR 2024) re-implemented in LibTorch so that its outputs
// match the authors' reference (see docs/model.md and the shared reference spec, sections 1-3, 8).
// Parameter names are the reference state-dict names, so authors' checkpoints convert 1:1.
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/model/config.hpp"

namespace anim::model {

// The reference y-dict for a batch of B sequences of T frames.
struct Conditions {
  torch::Tensor text_embeddings;  // [S,B,clip_dim] float (multi-text) or [B,clip_dim] single text
  torch::Tensor conditions_mask;  // [S,T,B] bool: frame t belongs to segment s (multi-text only)
  torch::Tensor pos_pe_abs;       // [B,T] float: index inside own segment (undefined => 0..T-1)
  torch::Tensor pe_bias;          // [T,T] or [B,T,T] float: 0 in own segment block, -inf elsewhere
  torch::Tensor mask;             // [B,T] bool valid frames (undefined => all valid)
  torch::Tensor cond_drop;        // optional [S,B] (or [B] single-text) bool: text -> null cond
  // Keys visible from query i: |i-j| <= W. 0 (or anything >= H) = the trained rpe_horizon H.
  // Set per step by the sampler (SampleOptions::attention_window): with H = 100 a 3 s segment
  // after a walk attends mostly to walking frames under RPE and loses its own action.
  int64_t attention_window = 0;
  // With a narrowed window: queries within this many frames of a segment boundary (a frame
  // whose pos_pe_abs does not increase) keep the full H, so the transition is still formed
  // from both sides while the inside of each segment keeps its own action. 0 = none.
  int64_t boundary_zone = 0;
};

// Optional capture of intermediate tensors (all [B,T,d] unless noted) for parity checks.
struct Trace {
  torch::Tensor time_emb;       // [B,d]
  torch::Tensor cond_tokens;    // [B,T,d]
  torch::Tensor pose_emb;       // [B,T,d]
  torch::Tensor ape_term;       // [B,T,d]
  torch::Tensor h_in;           // [B,T,d]
  torch::Tensor attn0_out;      // [B,T,d]
  torch::Tensor block_outputs;  // [num_blocks,B,T,d]
  torch::Tensor final_norm_out;
};

class FlowMDMImpl : public torch::nn::Module {
 public:
  explicit FlowMDMImpl(FlowMDMConfig cfg);

  // x_t [B,T,F] frame-major; t [B] int64 (0..diffusion_steps-1; the timestep embedding reads
  // diffusion::network_timestep(t, diffusion_steps)); rpe_weight [B] float, 1 = RPE element,
  // 0 = APE element. APE elements use pe_bias (own segment) + the APE term; RPE elements get no
  // pe_bias and rotary on. The |i-j| <= H window always applies. uncond=true: null condition
  // for every element. Returns the x0 prediction [B,T,F] whatever config().prediction is. In
  // training mode stochastic depth (one draw per block per forward, torch's CPU generator on
  // every device) and the embedding dropout apply. Inputs on another device than the model's
  // are moved to it (a no-op when they are there already); the result is on the model's device.
  torch::Tensor forward(const torch::Tensor& x_t, const torch::Tensor& t, const Conditions& c,
                        const torch::Tensor& rpe_weight, bool uncond = false,
                        Trace* trace = nullptr);

  const FlowMDMConfig& config() const { return cfg_; }
  int64_t num_parameters() const;
  // Where the parameters live. A model is built on the CPU (the same initial weights whatever
  // the device) and moved with ->to(device), which also moves the parameterisation tables.
  torch::Device device() const { return ape_scale.device(); }
  using torch::nn::Module::to;
  void to(torch::Device device, torch::Dtype dtype, bool non_blocking = false) override;
  void to(torch::Device device, bool non_blocking = false) override;

  // Attention is computed in query blocks of this many frames against the keys within H of
  // each block (within each query's own window when a boundary zone narrows it), whenever that
  // band is well below T (long offline compositions). The result is the dense masked
  // attention's up to float summation order: keys outside the window get weight exactly 0
  // there. -1 = automatic (block = max(H, 16); 2W, at least 32, in narrowed runs), 0 = always
  // dense.
  void set_attention_block(int64_t frames) { attn_block_ = frames; }

 private:
  struct AttnBlock {
    torch::nn::LayerNorm norm{nullptr};
    torch::nn::Linear query_fn{nullptr}, to_q{nullptr}, to_k{nullptr}, to_v{nullptr},
        to_out{nullptr};
  };
  struct FFBlock {
    torch::nn::LayerNorm norm{nullptr};
    torch::nn::Linear lin1{nullptr}, lin2{nullptr};
  };
  // One query block [q0, q0+nq) and the key range [k0, k0+nk) it can see, with the additive
  // term [B,nq,nk] of its logits: the segment bias where a key is allowed, -FLT_MAX elsewhere.
  struct Band {
    int64_t q0, nq, k0, nk;
    torch::Tensor additive;
  };
  std::vector<Band> attention_bands(int64_t B, int64_t T, const torch::Tensor& valid,
                                    const torch::Tensor& pe_bias, const torch::Tensor& ape_elem,
                                    int64_t window, const torch::Tensor& query_window) const;
  torch::Tensor attention(AttnBlock& a, const torch::Tensor& h, const torch::Tensor& c,
                          const torch::Tensor& cos, const torch::Tensor& sin,
                          const std::vector<Band>& bands, const torch::Tensor& valid);

  FlowMDMConfig cfg_;
  int64_t attn_block_ = -1;
  torch::nn::Sequential time_embed{nullptr};
  torch::nn::Linear embed_text{nullptr}, pose_embedding{nullptr}, project_in{nullptr},
      project_out{nullptr}, pose_final{nullptr};
  torch::nn::LayerNorm final_norm{nullptr};
  torch::Tensor ape_scale, rotary_inv_freq;
  torch::Tensor skip_coef_, out_coef_;  // [diffusion_steps] float; undefined for "x0"
  std::vector<AttnBlock> attn_;
  std::vector<FFBlock> ff_;
};
TORCH_MODULE(FlowMDM);

// Loads params/<state-dict name>.npy (the shared fixtures layout). Every missing or unexpected
// name and every shape mismatch is listed in the error.
Status load_reference_npy_params(FlowMDM& m, const std::string& params_dir);
// Named float32 tensors plus the config (TOML) in one file (format in docs/model.md).
Status save_weights(const FlowMDM& m, const std::string& path);
Status load_weights(FlowMDM& m, const std::string& path);  // config in file must match m's
Result<FlowMDMConfig> read_weights_config(const std::string& path);
// Config + weights, eval mode, on `device` (weight files hold CPU tensors whatever device wrote
// them; see model/device.hpp for checking a device first).
Result<FlowMDM> load_model(const std::string& path, torch::Device device = torch::kCPU);

// The same conditions with every tensor on `device` (a no-op for tensors already there). The
// make_*_conditions builders below work on the CPU; the sampler moves their result once.
Conditions to_device(const Conditions& c, const torch::Device& device);

// Exactly as DiffusionWrapper_FlowMDM builds the y-dict for one composition (B=1):
// text_embeddings [S,1,clip], conditions_mask [S,T,1], pos_pe_abs [1,T], pe_bias [T,T], mask [1,T].
Conditions make_composition_conditions(const std::vector<int64_t>& lengths,
                                       const torch::Tensor& segment_embeddings /*[S,clip_dim]*/);

// Not in the reference: the 2k frames after a boundary between segments s and s+1 take a
// linear mix of the two segments' text embeddings instead of switching in one frame (a middle
// segment shorter than 2k gets a ramp as long as itself). The model never sees a text switch
// in training (one label per clip) and can answer a hard switch with a one-frame pop of the
// pose; the mix removes most of it (docs/model.md). k = 0 leaves `c` unchanged, i.e. the
// reference. `c.conditions_mask` becomes float [S,T,B] with weights summing to 1 per frame.
void blend_segment_boundaries(Conditions& c, const std::vector<int64_t>& lengths, int64_t k);

// General B=1 window (streaming): frame t belongs to segment segment_of_frame[t] (index into
// segment_embeddings; -1 = no text, token 0) at position pos_in_segment[t] (may start > 0 when
// the window begins inside a segment). pe_bias is 0 between frames of the same segment.
Conditions make_window_conditions(const std::vector<int64_t>& segment_of_frame,
                                  const std::vector<float>& pos_in_segment,
                                  const torch::Tensor& segment_embeddings /*[S,clip_dim]*/);

// Reference inference BPE rule on the original 0..999 timestep. A model with T != 1000 steps
// passes diffusion::network_timestep(t, T): the rule then picks the same noise range.
inline bool bpe_use_ape(double t, int s) {
  if (s < 0) return true;
  if (s == 0) return false;
  return t > 1000 - s;
}

}  // namespace anim::model
