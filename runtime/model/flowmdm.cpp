#include "runtime/model/flowmdm.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>

#include "runtime/model/parameterisation.hpp"
#include "runtime/model/schedule.hpp"

namespace anim::model {

namespace nn = torch::nn;

namespace {

// Plain container so that the submodule tree spells the reference state-dict names.
std::shared_ptr<nn::Module> container() { return std::make_shared<nn::Module>(); }

nn::Linear linear(int64_t in, int64_t out, bool bias = true) {
  return nn::Linear(nn::LinearOptions(in, out).bias(bias));
}

nn::LayerNorm layer_norm(int64_t d) {
  return nn::LayerNorm(nn::LayerNormOptions({d}).eps(1e-5).elementwise_affine(true));
}

torch::Tensor rotate_half(const torch::Tensor& x) {
  const int64_t h = x.size(-1) / 2;
  return torch::cat({-x.narrow(-1, h, h), x.narrow(-1, 0, h)}, -1);
}

}  // namespace

FlowMDMImpl::FlowMDMImpl(FlowMDMConfig cfg) : cfg_(cfg) {
  const int64_t d = cfg_.latent_dim;
  const int64_t inner = cfg_.attn_inner();

  auto embed_timestep = register_module("embed_timestep", container());
  time_embed = nn::Sequential(linear(d, d), nn::SiLU(), linear(d, d));
  embed_timestep->register_module("time_embed", time_embed);

  embed_text = register_module("embed_text", linear(cfg_.clip_dim, d));

  auto input_process = register_module("input_process", container());
  pose_embedding = input_process->register_module("poseEmbedding", linear(cfg_.input_feats, d));

  auto enc = register_module("seqTransEncoder", container());
  auto pos_emb = enc->register_module("pos_emb", container());
  auto absolute = pos_emb->register_module("absolute", container());
  const double scale0 = cfg_.ape_scale_init > 0 ? cfg_.ape_scale_init : std::pow(double(d), -0.5);
  ape_scale = absolute->register_parameter("scale", torch::full({1}, scale0, torch::kFloat));
  project_in = enc->register_module("project_in", linear(d, d));

  auto attn_layers = enc->register_module("attn_layers", container());
  auto layers = attn_layers->register_module("layers", nn::ModuleList());
  for (int64_t k = 0; k < cfg_.num_layers; ++k) {
    // x-transformers layout: layers[L] = [norms[pre, -, -], block, residual].
    AttnBlock a;
    a.norm = layer_norm(d);
    auto attn = container();
    a.query_fn = attn->register_module("custom_query_fn", linear(2 * d, d));
    a.to_q = attn->register_module("to_q", linear(d, inner, false));
    a.to_k = attn->register_module("to_k", linear(d, inner, false));
    a.to_v = attn->register_module("to_v", linear(d, inner, false));
    a.to_out = attn->register_module("to_out", linear(inner, d, false));
    nn::ModuleList la;
    la->push_back(nn::ModuleList(a.norm));
    la->push_back(attn);
    layers->push_back(la);
    attn_.push_back(a);

    FFBlock f;
    f.norm = layer_norm(d);
    f.lin1 = linear(d, cfg_.ff_inner());
    f.lin2 = linear(cfg_.ff_inner(), d);
    auto ffm = container();
    // ff = [[Linear, GELU], Identity, Dropout(0), Linear] as in x-transformers FeedForward.
    ffm->register_module("ff", nn::ModuleList(nn::ModuleList(f.lin1, nn::GELU()), nn::Identity(),
                                              nn::Dropout(0.0), f.lin2));
    nn::ModuleList lf;
    lf->push_back(nn::ModuleList(f.norm));
    lf->push_back(ffm);
    layers->push_back(lf);
    ff_.push_back(f);
  }
  auto rotary = attn_layers->register_module("rotary_pos_emb", container());
  auto relative = rotary->register_module("relative", container());
  const int64_t r = cfg_.rotary_dim;
  rotary_inv_freq = relative->register_buffer(
      "inv_freq",
      1.0 / torch::pow(10000.0, torch::arange(0, r, 2, torch::kFloat) / static_cast<double>(r)));
  final_norm = attn_layers->register_module("final_norm", layer_norm(d));
  project_out = enc->register_module("project_out", linear(d, d));

  auto output_process = register_module("output_process", container());
  pose_final = output_process->register_module("poseFinal", linear(d, cfg_.input_feats));

  if (cfg_.prediction != "x0") {
    // Plain tensors, not buffers: the weight files hold learned parameters only.
    const auto k = output_coefficients(cfg_);
    skip_coef_ = torch::tensor(k.skip, torch::kDouble).to(torch::kFloat);
    out_coef_ = torch::tensor(k.out, torch::kDouble).to(torch::kFloat);
  }
}

void FlowMDMImpl::to(torch::Device device, torch::Dtype dtype, bool non_blocking) {
  torch::nn::Module::to(device, dtype, non_blocking);
  if (skip_coef_.defined()) {
    skip_coef_ = skip_coef_.to(device, dtype, non_blocking);
    out_coef_ = out_coef_.to(device, dtype, non_blocking);
  }
}

void FlowMDMImpl::to(torch::Device device, bool non_blocking) {
  torch::nn::Module::to(device, non_blocking);
  // Plain tensors (not buffers, see the constructor): Module::to does not see them.
  if (skip_coef_.defined()) {
    skip_coef_ = skip_coef_.to(device, non_blocking);
    out_coef_ = out_coef_.to(device, non_blocking);
  }
}

Conditions to_device(const Conditions& c, const torch::Device& device) {
  Conditions o = c;
  for (torch::Tensor* t :
       {&o.text_embeddings, &o.conditions_mask, &o.pos_pe_abs, &o.pe_bias, &o.mask, &o.cond_drop})
    if (t->defined()) *t = t->to(device);
  return o;
}

int64_t FlowMDMImpl::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : parameters()) n += p.numel();
  return n;
}

namespace {
// [T] int64: H for queries within `zone` frames of a segment boundary, W elsewhere. Boundaries
// are read from the in-segment positions of the first batch element (every element of a
// sampling batch shares them). Worked out on the CPU, returned on pos_pe_abs's device.
torch::Tensor boundary_query_window(const torch::Tensor& pos_pe_abs, int64_t T, int64_t W,
                                    int64_t H, int64_t zone) {
  auto pos = pos_pe_abs.reshape({-1, T})[0].to(torch::kCPU, torch::kFloat).contiguous();
  const float* p = pos.data_ptr<float>();
  std::vector<int64_t> starts;  // first frame of every segment after the first
  for (int64_t t = 1; t < T; ++t)
    if (p[t] <= p[t - 1]) starts.push_back(t);
  auto out = torch::full({T}, W, torch::kLong);
  auto* o = out.data_ptr<int64_t>();
  for (int64_t b : starts)
    for (int64_t t = std::max<int64_t>(0, b - zone); t < std::min(T, b + zone); ++t) o[t] = H;
  return out.to(pos_pe_abs.device());
}
}  // namespace

std::vector<FlowMDMImpl::Band> FlowMDMImpl::attention_bands(
    int64_t B, int64_t T, const torch::Tensor& valid, const torch::Tensor& pe_bias,
    const torch::Tensor& ape_elem, int64_t window, const torch::Tensor& query_window) const {
  const int64_t H = cfg_.rpe_horizon;
  const int64_t Hw = !query_window.defined() && window > 0 && window < H ? window : H;
  torch::Tensor pb;
  // The segment bias only matters when some element of the batch uses APE.
  if (pe_bias.defined() && ape_elem.any().item<bool>()) {
    pb = pe_bias.to(torch::kFloat);
    if (pb.dim() == 2) pb = pb.unsqueeze(0);
    TORCH_CHECK(pb.size(-1) == T && pb.size(-2) == T, "FlowMDM: pe_bias must be [T,T] or [B,T,T]");
  }
  const auto lopt = torch::TensorOptions().dtype(torch::kLong).device(valid.device());
  const auto fopt = lopt.dtype(torch::kFloat);
  std::vector<Band> bands;
  // Queries [q0, q0+nq) against the keys within `reach` of them. The mask and the segment bias
  // are folded into one additive term here, once per forward instead of once per layer: 0 or
  // the bias where a key is allowed, -FLT_MAX (weight exactly 0, and a fully masked padded row
  // stays finite) where it is not, which gives the logits masked_fill would.
  auto add_band = [&](int64_t q0, int64_t nq, int64_t reach, bool dense) {
    Band b;
    b.q0 = q0;
    b.nq = nq;
    b.k0 = dense ? 0 : std::max<int64_t>(0, q0 - reach);
    b.nk = (dense ? T : std::min(T, q0 + nq + reach)) - b.k0;
    auto qi = torch::arange(b.q0, b.q0 + b.nq, lopt);
    auto ki = torch::arange(b.k0, b.k0 + b.nk, lopt);
    auto dist = (qi.unsqueeze(1) - ki.unsqueeze(0)).abs();  // [nq,nk]
    auto in_window = query_window.defined()
                         ? dist <= query_window.narrow(0, b.q0, b.nq).unsqueeze(1)
                         : dist <= Hw;
    auto allowed = in_window.unsqueeze(0) & valid.narrow(1, b.k0, b.nk).unsqueeze(1);
    torch::Tensor inside = torch::zeros({}, fopt);
    if (pb.defined()) {
      auto slice = pb.narrow(1, b.q0, b.nq).narrow(2, b.k0, b.nk).expand({B, b.nq, b.nk});
      inside = torch::where(ape_elem.view({B, 1, 1}), slice, inside);
    }
    b.additive =
        torch::where(allowed, inside, torch::full({}, -FLT_MAX, fopt)).expand({B, b.nq, b.nk});
    bands.push_back(std::move(b));
  };
  const int64_t max_reach = query_window.defined() ? query_window.max().item<int64_t>() : Hw;
  if (attn_block_ == 0 || (attn_block_ < 0 && std::max<int64_t>(max_reach, 16) * 3 > T / 2)) {
    // Banding only pays when the keys a block sees are well below T.
    add_band(0, T, max_reach, true);
  } else if (query_window.defined()) {
    // Runs of queries with the same window (boundary zones at H, the rest at W), each cut into
    // blocks that see only their own reach: the narrow runs, most of a long composition, cost
    // a fraction of the full-horizon ones.
    auto qw = query_window.to(torch::kCPU, torch::kLong).contiguous();
    const int64_t* w = qw.data_ptr<int64_t>();
    for (int64_t r0 = 0; r0 < T;) {
      int64_t r1 = r0 + 1;
      while (r1 < T && w[r1] == w[r0]) ++r1;
      const int64_t block = attn_block_ > 0 ? attn_block_ : std::max<int64_t>(2 * w[r0], 32);
      for (int64_t q0 = r0; q0 < r1; q0 += block)
        add_band(q0, std::min(block, r1 - q0), w[r0], false);
      r0 = r1;
    }
  } else {
    const int64_t block = attn_block_ > 0 ? attn_block_ : std::max<int64_t>(Hw, 16);
    for (int64_t q0 = 0; q0 < T; q0 += block) add_band(q0, std::min(block, T - q0), Hw, false);
  }
  return bands;
}

torch::Tensor FlowMDMImpl::attention(AttnBlock& a, const torch::Tensor& h, const torch::Tensor& c,
                                     const torch::Tensor& cos, const torch::Tensor& sin,
                                     const std::vector<Band>& bands, const torch::Tensor& valid) {
  const int64_t B = h.size(0), T = h.size(1), H = cfg_.heads, dh = cfg_.dim_head;
  const int64_t r = cfg_.rotary_dim;
  // PCCAT: the query sees the pose and the condition, keys/values only the poses.
  auto q = a.to_q(a.query_fn(torch::cat({h, c}, -1)));
  auto k = a.to_k(h);
  auto v = a.to_v(h);
  auto heads = [&](const torch::Tensor& x) { return x.view({B, T, H, dh}).transpose(1, 2); };
  q = heads(q);
  k = heads(k);
  v = heads(v);
  auto rot = [&](const torch::Tensor& x) {
    auto xr = x.narrow(-1, 0, r);
    auto xr2 = xr * cos + rotate_half(xr) * sin;
    if (r == dh) return xr2;
    return torch::cat({xr2, x.narrow(-1, r, dh - r)}, -1);
  };
  q = rot(q);
  k = rot(k);
  const double scale = 1.0 / std::sqrt(double(dh));
  std::vector<torch::Tensor> outs;
  outs.reserve(bands.size());
  for (const auto& b : bands) {
    auto kb = k.narrow(2, b.k0, b.nk), vb = v.narrow(2, b.k0, b.nk);
    auto logits = torch::matmul(q.narrow(2, b.q0, b.nq), kb.transpose(-1, -2));
    logits.mul_(scale).add_(b.additive.unsqueeze(1));
    outs.push_back(torch::matmul(torch::softmax(logits, -1), vb));
  }
  auto out = outs.size() == 1 ? outs[0] : torch::cat(outs, 2);
  out = a.to_out(out.transpose(1, 2).reshape({B, T, H * dh}));
  return out * valid.unsqueeze(-1).to(out.scalar_type());
}

torch::Tensor FlowMDMImpl::forward(const torch::Tensor& x_t_in, const torch::Tensor& t_in,
                                   const Conditions& cond_in, const torch::Tensor& rpe_weight,
                                   bool uncond, Trace* trace) {
  TORCH_CHECK(x_t_in.dim() == 3 && x_t_in.size(2) == cfg_.input_feats, "FlowMDM: x_t must be [B,T,",
              cfg_.input_feats, "], got ", x_t_in.sizes());
  const int64_t B = x_t_in.size(0), T = x_t_in.size(1), d = cfg_.latent_dim;
  TORCH_CHECK(t_in.dim() == 1 && t_in.size(0) == B, "FlowMDM: t must be [B]");
  TORCH_CHECK(rpe_weight.dim() == 1 && rpe_weight.size(0) == B, "FlowMDM: rpe_weight must be [B]");
  // Everything on the parameters' device; on the CPU these are the inputs themselves.
  const auto dev = device();
  const auto x_t = x_t_in.to(dev);
  const auto t = t_in.to(dev);
  const Conditions cond = to_device(cond_in, dev);
  const auto fopt = x_t.options().dtype(torch::kFloat);
  const auto w = rpe_weight.to(dev, torch::kFloat);

  // Timestep: fixed float32 interleaved sin/cos table row pe[t], then the MLP. A model with
  // T != 1000 steps reads the row of the same noise level on the 0..999 scale (config.hpp).
  auto div = torch::exp(torch::arange(0, d, 2, fopt) * (-std::log(10000.0) / double(d)));
  auto t_net = t.to(torch::kFloat);
  if (const int T_steps = cfg_.diffusion_steps; T_steps != diffusion::kReferenceSteps)
    t_net = (t.to(torch::kDouble) + 1.0) * (double(diffusion::kReferenceSteps) / T_steps) - 1.0;
  auto ang = t_net.to(torch::kFloat).unsqueeze(1) * div;
  auto pe = torch::stack({torch::sin(ang), torch::cos(ang)}, -1).reshape({B, d});
  auto time_emb = time_embed->forward(pe);

  // Text tokens; the null condition is a zero CLIP vector, i.e. embed_text.bias.
  TORCH_CHECK(cond.text_embeddings.defined(), "FlowMDM: text_embeddings missing");
  torch::Tensor text_tok;
  auto E = cond.text_embeddings.to(torch::kFloat);
  if (uncond) {
    E = torch::zeros_like(E);
  } else if (cond.cond_drop.defined()) {
    auto keep = cond.cond_drop.to(torch::kBool)
                    .logical_not()
                    .reshape(E.dim() == 2 ? std::vector<int64_t>{B, 1}
                                          : std::vector<int64_t>{E.size(0), B, 1});
    E = E * keep.to(torch::kFloat);
  }
  if (E.dim() == 2) {
    TORCH_CHECK(E.size(0) == B && E.size(1) == cfg_.clip_dim, "FlowMDM: text_embeddings [B,clip]");
    text_tok = embed_text(E).unsqueeze(1).expand({B, T, d});
  } else {
    TORCH_CHECK(E.dim() == 3 && E.size(1) == B && E.size(2) == cfg_.clip_dim,
                "FlowMDM: text_embeddings must be [S,B,clip_dim], got ", E.sizes());
    TORCH_CHECK(cond.conditions_mask.defined() && cond.conditions_mask.dim() == 3 &&
                    cond.conditions_mask.size(0) == E.size(0) &&
                    cond.conditions_mask.size(1) == T && cond.conditions_mask.size(2) == B,
                "FlowMDM: conditions_mask must be [S,T,B]");
    // Each frame's token is the sum of the embeddings of the segments it belongs to (one, or
    // none = 0), as one batched product: a [S,T,B,d] broadcast costs ~240 MB for 32 segments.
    auto emb = embed_text(E).transpose(0, 1);                            // [B,S,d]
    auto m = cond.conditions_mask.to(torch::kFloat).permute({2, 1, 0});  // [B,T,S]
    text_tok = torch::bmm(m, emb);                                       // [B,T,d]
  }
  auto c = time_emb.unsqueeze(1) + text_tok;

  auto pose_emb = pose_embedding(x_t.to(torch::kFloat));
  auto x = project_in(pose_emb);

  // APE with per-segment positions, present only for APE elements.
  torch::Tensor pos = cond.pos_pe_abs.defined()
                          ? cond.pos_pe_abs.to(torch::kFloat)
                          : torch::arange(T, fopt).unsqueeze(0).expand({B, T});
  const int64_t half = d / 2;
  auto ape_inv = torch::pow(10000.0, -(torch::arange(half, fopt) / double(half)));
  auto ape_ang = pos.unsqueeze(-1) * ape_inv;
  auto ape = torch::cat({torch::sin(ape_ang), torch::cos(ape_ang)}, -1) * ape_scale;
  ape = ape * (1.0 - w).view({B, 1, 1});
  x = x + ape;
  if (trace) {
    trace->time_emb = time_emb;
    trace->cond_tokens = c;
    trace->pose_emb = pose_emb;
    trace->ape_term = ape;
    trace->h_in = x;
  }
  if (is_training() && cfg_.dropout > 0) x = torch::dropout(x, cfg_.dropout, true);

  // Rotary over the frame index of the whole window, scaled to 0 for APE elements.
  auto frame = torch::arange(T, fopt);
  auto freqs = (w.view({B, 1}) * frame.unsqueeze(0)).unsqueeze(-1) * rotary_inv_freq;  // [B,T,r/2]
  freqs = torch::cat({freqs, freqs}, -1).unsqueeze(1);                                 // [B,1,T,r]
  auto cosf = torch::cos(freqs), sinf = torch::sin(freqs);

  auto valid = cond.mask.defined() ? cond.mask.to(torch::kBool).reshape({B, T})
                                   : torch::ones({B, T}, fopt.dtype(torch::kBool));
  torch::Tensor query_window;
  if (cond.boundary_zone > 0 && cond.attention_window > 0 &&
      cond.attention_window < cfg_.rpe_horizon && cond.pos_pe_abs.defined())
    query_window = boundary_query_window(cond.pos_pe_abs, T, cond.attention_window,
                                         cfg_.rpe_horizon, cond.boundary_zone);
  const auto bands =
      attention_bands(B, T, valid, cond.pe_bias, w < 0.5, cond.attention_window, query_window);

  std::vector<torch::Tensor> blocks;
  for (size_t k = 0; k < attn_.size(); ++k) {
    for (int part = 0; part < 2; ++part) {
      // Stochastic depth as x-transformers: one draw per block and forward, no rescaling.
      // Drawn on the CPU whatever the device: the checkpointed generator, and no device sync.
      const bool skip = is_training() && cfg_.layer_dropout > 0 &&
                        torch::rand({1}).item<double>() < cfg_.layer_dropout;
      if (!skip) {
        if (part == 0) {
          auto& a = attn_[k];
          auto out = attention(a, a.norm(x), c, cosf, sinf, bands, valid);
          if (trace && k == 0) trace->attn0_out = out;
          x = x + out;
        } else {
          auto& f = ff_[k];
          x = x + f.lin2(torch::gelu(f.lin1(f.norm(x))));
        }
      }
      if (trace) blocks.push_back(x);
    }
  }
  auto fn = final_norm(x);
  if (trace) {
    trace->block_outputs = torch::stack(blocks);
    trace->final_norm_out = fn;
  }
  auto head = pose_final(project_out(fn));
  if (!skip_coef_.defined()) return head;
  // v / x0_skip: x0 = skip[t] x_t + out[t] F (config.hpp).
  const auto tt = t.clamp(0, skip_coef_.size(0) - 1);
  return skip_coef_.index_select(0, tt).view({B, 1, 1}) * x_t +
         out_coef_.index_select(0, tt).view({B, 1, 1}) * head;
}

OutputCoefficients output_coefficients(const FlowMDMConfig& c) {
  const auto s = diffusion::Schedule::cosine(c.diffusion_steps);
  const size_t n = s.alphas_cumprod.size();
  OutputCoefficients k{std::vector<double>(n, 0.0), std::vector<double>(n, 1.0)};
  if (c.prediction == "x0") return k;
  const double s2 = c.skip_sigma * c.skip_sigma;
  for (size_t i = 0; i < n; ++i) {
    const double ab = s.alphas_cumprod[i];
    if (c.prediction == "v") {
      k.skip[i] = std::sqrt(ab);
      k.out[i] = std::sqrt(1.0 - ab);
    } else {  // x0_skip, config.hpp: c / sqrt(ab) = s^2 sqrt(ab) / (1 - ab + s^2 ab), finite to ab
              // = 0
      const double blend = s2 * ab / (1.0 - ab + s2 * ab);
      k.skip[i] = s2 * std::sqrt(ab) / (1.0 - ab + s2 * ab);
      k.out[i] = 1.0 - blend;
    }
  }
  return k;
}

Conditions make_composition_conditions(const std::vector<int64_t>& lengths,
                                       const torch::Tensor& segment_embeddings) {
  const int64_t S = static_cast<int64_t>(lengths.size());
  int64_t T = 0;
  for (auto l : lengths) T += l;
  Conditions c;
  c.text_embeddings = segment_embeddings.to(torch::kFloat).reshape({S, 1, -1});
  auto cm = torch::zeros({S, T, 1}, torch::kBool);
  auto pos = torch::zeros({1, T}, torch::kFloat);
  auto pb = torch::full({T, T}, -std::numeric_limits<float>::infinity(), torch::kFloat);
  int64_t start = 0;
  for (int64_t s = 0; s < S; ++s) {
    const int64_t L = lengths[static_cast<size_t>(s)];
    cm.index_put_({s, torch::indexing::Slice(start, start + L), 0}, true);
    pos.index_put_({0, torch::indexing::Slice(start, start + L)}, torch::arange(L, torch::kFloat));
    pb.index_put_(
        {torch::indexing::Slice(start, start + L), torch::indexing::Slice(start, start + L)}, 0.0);
    start += L;
  }
  c.conditions_mask = cm;
  c.pos_pe_abs = pos;
  c.pe_bias = pb;
  c.mask = torch::ones({1, T}, torch::kBool);
  return c;
}

void blend_segment_boundaries(Conditions& c, const std::vector<int64_t>& lengths, int64_t k) {
  if (k <= 0 || lengths.size() < 2 || !c.conditions_mask.defined()) return;
  // Written through an accessor: on the CPU, then back where the mask was.
  const auto dev = c.conditions_mask.device();
  auto m = c.conditions_mask.to(torch::kCPU, torch::kFloat).contiguous();
  TORCH_CHECK(m.dim() == 3 && m.size(0) == static_cast<int64_t>(lengths.size()),
              "blend_segment_boundaries: conditions_mask must be [S,T,B] with S = lengths");
  const int64_t T = m.size(1), B = m.size(2), S = static_cast<int64_t>(lengths.size());
  auto a = m.accessor<float, 3>();
  int64_t b = 0;
  for (int64_t s = 0; s + 1 < S; ++s) {
    b += lengths[static_cast<size_t>(s)];
    // The ramp lies after the boundary: frames before it may already be committed in a stream
    // (generated before the next text was known), so only the new segment's start can change.
    // A segment with a boundary after it must hold its whole ramp; the last one may be cut by
    // a streaming window, so its in-window length says nothing.
    int64_t n = 2 * k;
    if (s + 1 < S - 1) n = std::min(n, lengths[static_cast<size_t>(s + 1)]);
    for (int64_t t = b; t < std::min(T, b + n); ++t) {
      const float w = (static_cast<float>(t - b) + 1.f) / static_cast<float>(n + 1);
      for (int64_t e = 0; e < B; ++e) {
        a[s][t][e] = 1.f - w;
        a[s + 1][t][e] = w;
      }
    }
  }
  c.conditions_mask = m.to(dev);
}

Conditions make_window_conditions(const std::vector<int64_t>& segment_of_frame,
                                  const std::vector<float>& pos_in_segment,
                                  const torch::Tensor& segment_embeddings) {
  TORCH_CHECK(segment_of_frame.size() == pos_in_segment.size(),
              "make_window_conditions: segment_of_frame and pos_in_segment differ in length");
  const auto T = static_cast<int64_t>(segment_of_frame.size());
  const int64_t S = segment_embeddings.size(0);
  auto seg = torch::tensor(segment_of_frame, torch::kLong);
  TORCH_CHECK(T == 0 || (seg.max().item<int64_t>() < S && seg.min().item<int64_t>() >= -1),
              "make_window_conditions: segment index out of range");
  Conditions c;
  c.text_embeddings = segment_embeddings.to(torch::kFloat).reshape({S, 1, -1});
  auto ids = torch::arange(S, torch::kLong).view({S, 1});
  c.conditions_mask = (seg.view({1, T}) == ids).unsqueeze(-1);  // [S,T,1]
  c.pos_pe_abs = torch::tensor(pos_in_segment, torch::kFloat).view({1, T});
  auto same = seg.view({T, 1}) == seg.view({1, T});
  c.pe_bias = torch::where(same, torch::zeros({}, torch::kFloat),
                           torch::full({}, -std::numeric_limits<float>::infinity()));
  c.mask = torch::ones({1, T}, torch::kBool);
  return c;
}

}  // namespace anim::model
