#include "runtime/diffusion/sampler.hpp"

#include <ATen/CPUGeneratorImpl.h>

#include <cmath>
#include <optional>
#include <string>

namespace anim::diffusion {

namespace {

torch::Tensor extract(const std::vector<double>& a, const torch::Tensor& t, int64_t ndim,
                      const torch::Device& device) {
  // As the reference: index the float64 array, then cast to float32 before use. The table is
  // host memory: indexed on the CPU, the [B] result moved to the data's device.
  auto arr = torch::from_blob(const_cast<double*>(a.data()), {static_cast<int64_t>(a.size())},
                              torch::kDouble);
  auto v = arr.index_select(0, t.to(torch::kCPU, torch::kLong)).to(torch::kFloat).to(device);
  std::vector<int64_t> shape(static_cast<size_t>(ndim), 1);
  shape[0] = t.size(0);
  return v.view(shape);
}

float f32(double v) { return static_cast<float>(v); }

// Stacks a B=1 Conditions twice: element 0 conditional, element 1 null condition.
model::Conditions cfg_pair(const model::Conditions& c) {
  model::Conditions p;
  const auto& E = c.text_embeddings;
  const bool multi = E.dim() == 3;
  p.text_embeddings = torch::cat({E, E}, multi ? 1 : 0);
  const auto bopt = E.options().dtype(torch::kBool);
  if (c.conditions_mask.defined())
    p.conditions_mask = torch::cat({c.conditions_mask, c.conditions_mask}, 2);
  if (c.pos_pe_abs.defined()) p.pos_pe_abs = torch::cat({c.pos_pe_abs, c.pos_pe_abs}, 0);
  if (c.pe_bias.defined())
    p.pe_bias = c.pe_bias.dim() == 2 ? c.pe_bias : torch::cat({c.pe_bias, c.pe_bias}, 0);
  if (c.mask.defined()) p.mask = torch::cat({c.mask, c.mask}, 0);
  p.attention_window = c.attention_window;
  p.boundary_zone = c.boundary_zone;
  const int64_t S = multi ? E.size(0) : 1;
  auto drop0 = c.cond_drop.defined() ? c.cond_drop.to(torch::kBool).reshape({S, 1})
                                     : torch::zeros({S, 1}, bopt);
  p.cond_drop = torch::cat({drop0.to(E.device()), torch::ones({S, 1}, bopt)}, 1);
  if (!multi) p.cond_drop = p.cond_drop.reshape({2});
  return p;
}

struct ModeGuard {
  model::FlowMDM& m;
  bool was_training;
  explicit ModeGuard(model::FlowMDM& mm) : m(mm), was_training(mm->is_training()) { m->eval(); }
  ~ModeGuard() {
    if (was_training) m->train();
  }
};

}  // namespace

torch::Tensor q_sample(const Schedule& s, const torch::Tensor& x0, const torch::Tensor& t,
                       const torch::Tensor& noise) {
  return extract(s.sqrt_alphas_cumprod, t, x0.dim(), x0.device()) * x0 +
         extract(s.sqrt_one_minus_alphas_cumprod, t, x0.dim(), x0.device()) * noise;
}

torch::Tensor p_sample_step(const Schedule& s, const torch::Tensor& x_t, int64_t t,
                            const torch::Tensor& x0_hat, const torch::Tensor& noise) {
  const auto i = static_cast<size_t>(t);
  auto mean = f32(s.posterior_mean_coef1[i]) * x0_hat + f32(s.posterior_mean_coef2[i]) * x_t;
  if (t == 0) return mean;
  auto sd = torch::exp(0.5 * torch::full({}, f32(s.posterior_log_variance_clipped[i]),
                                         x_t.options().dtype(torch::kFloat)));
  return mean + sd * noise;
}

std::vector<int64_t> respaced_timesteps(int steps, int total) {
  std::vector<int64_t> ts;
  if (steps >= total) {
    for (int t = total - 1; t >= 0; --t) ts.push_back(t);
    return ts;
  }
  if (steps <= 1) return {total - 1};
  for (int i = steps - 1; i >= 0; --i)
    ts.push_back(std::llround(double(i) * (total - 1) / double(steps - 1)));
  return ts;
}

bool step_uses_rpe(const SampleOptions& opt, int64_t t, int diffusion_steps) {
  switch (opt.pe_mode) {
    case PeMode::kApe:
      return false;
    case PeMode::kRpe:
      return true;
    case PeMode::kBpe:
    default:
      return !model::bpe_use_ape(network_timestep(t, diffusion_steps), opt.bpe_denoising_step);
  }
}

int64_t step_attention_window(const SampleOptions& opt, int64_t t, int diffusion_steps) {
  return opt.attention_window > 0 &&
                 network_timestep(t, diffusion_steps) >= opt.attention_window_min_t
             ? opt.attention_window
             : 0;
}

Result<torch::Tensor> guided_x0(model::FlowMDM& m, const model::Conditions& c,
                                const torch::Tensor& x_t, int64_t t, bool rpe, double guidance) {
  const int64_t T = x_t.size(0), F = x_t.size(1);
  torch::Tensor out;
  try {
    const float w = rpe ? 1.f : 0.f;
    // On the model's device (moves are no-ops for what sample() has put there already).
    const auto dev = m->device();
    const auto lopt = torch::TensorOptions().dtype(torch::kLong).device(dev);
    const auto fopt = lopt.dtype(torch::kFloat);
    const model::Conditions cd = model::to_device(c, dev);
    const auto xd = x_t.to(dev);
    if (guidance == 1.0 || guidance == 0.0) {
      auto x = xd.unsqueeze(0);
      out = m->forward(x, torch::full({1}, t, lopt), cd, torch::full({1}, w, fopt), guidance == 0.0)
                .squeeze(0);
    } else {
      auto pair = cfg_pair(cd);
      auto x = xd.unsqueeze(0).expand({2, T, F});
      auto both = m->forward(x, torch::full({2}, t, lopt), pair, torch::full({2}, w, fopt));
      auto cnd = both[0], unc = both[1];
      out = unc + static_cast<float>(guidance) * (cnd - unc);
    }
  } catch (const c10::Error& e) {
    return error(Errc::kInvalidArgument,
                 std::string("model forward failed: ") + e.what_without_backtrace());
  }
  if (!torch::isfinite(out).all().item<bool>())
    return error(Errc::kInternal, "model produced NaN/inf at t=" + std::to_string(t));
  return out;
}

Result<torch::Tensor> sample(model::FlowMDM& m, const model::Conditions& c, int64_t frames,
                             int64_t feats, const SampleOptions& opt, const Inpainting* inpaint,
                             const torch::Tensor* initial_noise) {
  if (frames <= 0 || feats != m->config().input_feats)
    return error(Errc::kInvalidArgument,
                 "sample: frames must be > 0 and feats must equal the model's "
                 "input_feats (" +
                     std::to_string(m->config().input_feats) + ")");
  if (opt.steps <= 0) return error(Errc::kInvalidArgument, "sample: steps must be > 0");
  const int T_steps = m->config().diffusion_steps;
  if (opt.steps > T_steps)
    return error(Errc::kInvalidArgument,
                 "sample: " + std::to_string(opt.steps) + " sampler steps exceed the model's " +
                     std::to_string(T_steps) + " diffusion steps ([model] diffusion_steps)");
  torch::Tensor known, kmask;
  if (inpaint) {
    if (!inpaint->known.defined() || !inpaint->known_mask.defined() ||
        inpaint->known.sizes() != torch::IntArrayRef({frames, feats}) ||
        inpaint->known_mask.numel() != frames)
      return error(Errc::kInvalidArgument,
                   "sample: inpainting needs known [T,F] and known_mask [T]");
    known = inpaint->known.to(torch::kFloat);
    kmask = inpaint->known_mask.to(torch::kBool).reshape({frames, 1});
  }
  // The chain runs on the model's device. Every random draw comes from the seeded CPU
  // generator and is moved there, so a seed gives the same noise on every device.
  const auto dev = m->device();
  if (inpaint) {
    known = known.to(dev);
    kmask = kmask.to(dev);
  }
  ModeGuard mode(m);
  torch::NoGradGuard no_grad;
  static const Schedule reference = Schedule::cosine(kReferenceSteps);
  std::optional<Schedule> own;  // another T: ~T cosines, nothing next to the model's forward
  const Schedule& sched =
      T_steps == kReferenceSteps ? reference : own.emplace(Schedule::cosine(T_steps));
  auto gen = at::detail::createCPUGenerator(opt.seed);
  auto noise = [&] { return torch::randn({frames, feats}, gen, torch::kFloat).to(dev); };
  torch::Tensor x;
  if (initial_noise) {
    if (initial_noise->sizes() != torch::IntArrayRef({frames, feats}))
      return error(Errc::kInvalidArgument, "sample: initial_noise must be [T,F]");
    x = initial_noise->to(torch::kFloat).clone().to(dev);
  } else {
    x = noise();
  }
  const auto ts = respaced_timesteps(opt.steps, T_steps);
  const bool ddpm = opt.steps == T_steps;
  const int total = static_cast<int>(ts.size());
  // Moved once; the steps share the tensors and change only the window.
  model::Conditions cw = model::to_device(c, dev);
  for (int i = 0; i < total; ++i) {
    const int64_t t = ts[static_cast<size_t>(i)];
    cw.attention_window = step_attention_window(opt, t, T_steps);
    cw.boundary_zone = opt.attention_full_zone;
    auto x0r = guided_x0(m, cw, x, t, step_uses_rpe(opt, t, T_steps), opt.guidance);
    if (!x0r) return x0r.status();
    auto x0 = *x0r;
    if (inpaint) x0 = torch::where(kmask, known, x0);
    if (ddpm) {
      auto z = t > 0 ? noise() : torch::zeros_like(x);
      x = p_sample_step(sched, x, t, x0, z);
    } else {
      const int64_t tp = i + 1 < total ? ts[static_cast<size_t>(i + 1)] : -1;
      if (tp < 0) {
        x = x0;
      } else {
        const double ac = sched.alphas_cumprod[static_cast<size_t>(t)];
        const double acp = sched.alphas_cumprod[static_cast<size_t>(tp)];
        auto eps = (x - f32(std::sqrt(ac)) * x0) / f32(std::sqrt(1.0 - ac));
        const double sigma =
            opt.eta * std::sqrt((1.0 - acp) / (1.0 - ac)) * std::sqrt(1.0 - ac / acp);
        x = f32(std::sqrt(acp)) * x0 +
            f32(std::sqrt(std::max(0.0, 1.0 - acp - sigma * sigma))) * eps;
        if (sigma > 0) x = x + f32(sigma) * noise();
      }
    }
    if (opt.progress) opt.progress(i + 1, total);
  }
  if (inpaint) x = torch::where(kmask, known, x);
  if (!torch::isfinite(x).all().item<bool>())
    return error(Errc::kInternal, "sample: result contains NaN/inf");
  return x.to(torch::kCPU);
}

}  // namespace anim::diffusion
