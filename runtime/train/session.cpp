#include "runtime/train/session.hpp"

#include <ATen/CPUGeneratorImpl.h>
#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "runtime/model/parameterisation.hpp"
#include "runtime/train/file_io.hpp"

namespace anim::train {

namespace fs = std::filesystem;

SpeedAugment speed_augment_of(const OptimConfig& o) {
  SpeedAugment a;
  a.prob = o.speed_prob;
  a.max_speed = o.speed_max;
  a.contents = o.speed_contents;
  return a;
}

Composition composition_of(const OptimConfig& o) {
  Composition c;
  c.prob = o.composition_prob;
  c.blend = o.composition_blend;
  c.min_segment = std::max<int64_t>(15, (o.composition_blend + 1) / 2);
  return c;
}

namespace {

std::vector<torch::Tensor> all_parameters(model::FlowMDM& m, text::LearnedTextEncoder& e) {
  auto p = m->parameters();
  for (auto& q : e.trainable_parameters()) p.push_back(q);
  return p;
}

// AdamW's moments onto `to`, or back onto each parameter's device (nullopt). A checkpoint
// holds CPU tensors whatever the device, and a loaded one must sit where its parameter is.
void move_adam_state(torch::optim::AdamW& opt, const std::vector<torch::Tensor>& params,
                     const std::optional<torch::Device>& to) {
  for (const auto& p : params) {
    auto it = opt.state().find(c10::guts::to_string(p.unsafeGetTensorImpl()));
    if (it == opt.state().end()) continue;
    auto& s = static_cast<torch::optim::AdamWParamState&>(*it->second);
    const torch::Device d = to ? *to : p.device();
    s.exp_avg(s.exp_avg().to(d));
    s.exp_avg_sq(s.exp_avg_sq().to(d));
    if (s.max_exp_avg_sq().defined()) s.max_exp_avg_sq(s.max_exp_avg_sq().to(d));
  }
}

// Moves the optimiser state to the CPU for the lifetime of the guard (nothing on the CPU).
struct AdamStateOnCpu {
  torch::optim::AdamW& opt;
  const std::vector<torch::Tensor>& params;
  bool moved;
  AdamStateOnCpu(torch::optim::AdamW& o, const std::vector<torch::Tensor>& p, bool on_device)
      : opt(o), params(p), moved(on_device) {
    if (moved) move_adam_state(opt, params, torch::Device(torch::kCPU));
  }
  ~AdamStateOnCpu() {
    if (moved) move_adam_state(opt, params, std::nullopt);
  }
  AdamStateOnCpu(const AdamStateOnCpu&) = delete;
  AdamStateOnCpu& operator=(const AdamStateOnCpu&) = delete;
};

torch::Tensor generator_state(const torch::Device& d) {
  auto gen = at::globalContext().defaultGenerator(d);
  std::lock_guard<std::mutex> lock(gen.mutex());
  return gen.get_state();
}

void set_generator_state(const torch::Device& d, const torch::Tensor& state) {
  auto gen = at::globalContext().defaultGenerator(d);
  std::lock_guard<std::mutex> lock(gen.mutex());
  gen.set_state(state);
}

}  // namespace

TrainingSession::TrainingSession(const TrainConfig& cfg, text::Vocabulary vocab,
                                 const ClipSet& train, const ClipSet* val, torch::Device device)
    : cfg_(cfg),
      device_(device),
      train_(train),
      sampler_(train, cfg.optim.min_crop, cfg.optim.max_crop, cfg.optim.content_balance),
      schedule_(diffusion::Schedule::cosine(cfg.model.diffusion_steps)),
      rng_(cfg.optim.seed) {
  // run_training checks these settings against the clip set first (speed_augment_of).
  if (auto st = sampler_.set_speed_augment(speed_augment_of(cfg.optim)); !st)
    throw std::invalid_argument(st.message());
  if (auto st = sampler_.set_composition(composition_of(cfg.optim)); !st)
    throw std::invalid_argument(st.message());
  torch::manual_seed(cfg.optim.seed);
  model_ = model::FlowMDM(cfg.model);
  auto tcfg = cfg.text;
  tcfg.out_dim = cfg.model.clip_dim;
  encoder_ = std::make_unique<text::LearnedTextEncoder>(std::move(vocab), tcfg);
  // Before the optimiser sees the parameters; a no-op on the CPU.
  model_->to(device_);
  encoder_->to(device_);
  params_ = all_parameters(model_, *encoder_);
  opt_ = std::make_unique<torch::optim::AdamW>(
      params_, torch::optim::AdamWOptions(cfg.optim.lr).weight_decay(cfg.optim.weight_decay));

  sampler_.set_batch_length(cfg.optim.crop_length == "batch");
  {
    const auto w = edm_weights(model::output_coefficients(cfg.model), cfg.optim.min_snr_gamma);
    edm_weight_ = torch::tensor(w, torch::kDouble).to(torch::kFloat).to(device_);
  }
  if (cfg.optim.ema_decay > 0) ema_reset();

  if (val != nullptr && !val->clips.empty() && cfg.optim.val_batches > 0) {
    // Fixed validation batches: same crops, timesteps and noise at every evaluation (drawn and
    // kept on the CPU, moved per use like the training batches).
    std::mt19937_64 vrng(cfg.optim.seed ^ 0x5eed5eedULL);
    auto gen = at::detail::createCPUGenerator(cfg.optim.seed + 7);
    CropSampler vs(*val, cfg.optim.min_crop, cfg.optim.max_crop);
    for (int64_t i = 0; i < cfg.optim.val_batches; ++i) {
      ValBatch vb;
      vb.batch = vs.next(cfg.optim.batch_size, vrng);
      const int64_t B = vb.batch.x0.size(0);
      vb.t = torch::randint(0, cfg.model.diffusion_steps, {B}, gen, torch::kLong);
      vb.noise = torch::randn(vb.batch.x0.sizes(), gen, torch::kFloat);
      vb.rpe = (torch::rand({B}, gen) < cfg.optim.rpe_ratio).to(torch::kFloat);
      val_.push_back(std::move(vb));
    }
  }
}

int64_t TrainingSession::num_parameters() const {
  int64_t n = 0;
  for (const auto& p : model_->parameters()) n += p.numel();
  for (const auto& p : encoder_->net()->parameters()) n += p.numel();
  return n;
}

torch::Tensor TrainingSession::masked_l2_per_sample(const torch::Tensor& x, const torch::Tensor& y,
                                                    const torch::Tensor& mask) {
  auto m = mask.to(torch::kFloat).unsqueeze(-1);  // [B,T,1]
  auto se = ((x - y).pow(2) * m).sum({1, 2});
  auto n = m.sum({1, 2}) * static_cast<double>(x.size(2));
  return se / n.clamp_min(1.0);
}

torch::Tensor TrainingSession::masked_l2(const torch::Tensor& x, const torch::Tensor& y,
                                         const torch::Tensor& mask) {
  return masked_l2_per_sample(x, y, mask).mean();
}

torch::Tensor TrainingSession::loss_weights(const diffusion::Schedule& s, const torch::Tensor& t,
                                            const std::string& weighting, double gamma) {
  const int64_t B = t.size(0);
  auto w = torch::ones({B}, torch::kFloat);
  if (weighting != "min_snr" && weighting != "v") return w.to(t.device());
  // Read and written on the CPU (accessors), returned on t's device.
  const auto tc = t.to(torch::kCPU);
  auto acc = tc.accessor<int64_t, 1>();
  for (int64_t i = 0; i < B; ++i) {
    const double ab = s.alphas_cumprod[static_cast<size_t>(acc[i])];
    const double snr = ab / (1.0 - ab);
    w[i] = static_cast<float>(weighting == "v" ? 1.0 + snr : std::min(snr, gamma));
  }
  return w.to(t.device());
}

std::vector<double> TrainingSession::edm_weights(const model::OutputCoefficients& k, double cap) {
  std::vector<double> w(k.out.size());
  for (size_t i = 0; i < w.size(); ++i)
    w[i] = k.out[i] > 0 ? std::min(1.0 / (k.out[i] * k.out[i]), cap) : cap;
  return w;
}

void TrainingSession::ema_reset() {
  torch::NoGradGuard ng;
  ema_.clear();
  for (const auto& p : params_) ema_.push_back(p.detach().clone());
  ema_updates_ = 0;
}

void TrainingSession::ema_update() {
  if (ema_.empty()) return;
  torch::NoGradGuard ng;
  const double n = static_cast<double>(ema_updates_++);
  const double d = std::min(cfg_.optim.ema_decay, (1.0 + n) / (10.0 + n));
  for (size_t i = 0; i < ema_.size(); ++i) ema_[i].mul_(d).add_(params_[i].detach(), 1.0 - d);
}

void TrainingSession::swap_ema() {
  if (ema_.empty()) return;
  torch::NoGradGuard ng;
  for (size_t i = 0; i < ema_.size(); ++i) {
    auto live = params_[i].detach().clone();
    params_[i].detach().copy_(ema_[i]);
    ema_[i].copy_(live);
  }
}

model::Conditions two_segment_conditions(const torch::Tensor& first, const torch::Tensor& second,
                                         const std::vector<int64_t>& splits, int64_t T,
                                         const torch::Tensor& cond_drop) {
  // As the sampler's compositions (make_composition_conditions), one batch row each: every
  // frame its own segment's text, APE positions restarting at the split, and APE rows
  // attending inside their own segment only. A row whose split is >= T has one segment.
  // On the embeddings' device.
  const auto B = static_cast<int64_t>(splits.size());
  const auto lopt = first.options().dtype(torch::kLong);
  const auto fopt = first.options().dtype(torch::kFloat);
  model::Conditions c;
  c.text_embeddings = torch::stack({first, second});  // [2,B,clip]
  auto frame = torch::arange(T, lopt).view({1, T});
  auto split = torch::tensor(splits, torch::kLong).to(first.device()).view({B, 1});
  auto in_second = frame >= split;  // [B,T]
  c.conditions_mask = torch::stack({in_second.logical_not(), in_second}).permute({0, 2, 1});
  c.pos_pe_abs = torch::where(in_second, frame - split, frame).to(torch::kFloat);
  auto same = in_second.unsqueeze(2) == in_second.unsqueeze(1);  // [B,T,T]
  // Finite, unlike the sampler's -inf: a padded query row of a single-text row has no key in
  // its "segment" and must stay finite (its keys and values meet the others' weights of 0).
  c.pe_bias = torch::where(same, torch::zeros({}, fopt), torch::full({}, -1e9f, fopt));
  if (cond_drop.defined()) c.cond_drop = cond_drop.to(first.device()).view({1, B}).expand({2, B});
  return c;
}

model::Conditions TrainingSession::composition_conditions(const Batch& b, int64_t T,
                                                          const torch::Tensor& cond_drop) {
  std::vector<std::string> second(b.texts2);
  for (size_t i = 0; i < second.size(); ++i)
    if (b.splits[i] >= b.lengths[i]) second[i] = b.texts[i];
  return two_segment_conditions(encoder_->encode(b.texts), encoder_->encode(second), b.splits, T,
                                cond_drop);
}

torch::Tensor TrainingSession::loss_on(const Batch& b, const torch::Tensor& t_in,
                                       const torch::Tensor& noise_in, const torch::Tensor& rpe_in,
                                       const torch::Tensor& cond_drop_in) {
  // Batches and draws are made on the CPU (the seeded generators); the step runs on device_.
  // On the CPU every .to() here returns its input.
  const auto x0 = b.x0.to(device_);
  const auto mask = b.mask.to(device_);
  const auto t = t_in.to(device_);
  const auto noise = noise_in.to(device_);
  const auto rpe = rpe_in.to(device_);
  const auto cond_drop = cond_drop_in.defined() ? cond_drop_in.to(device_) : cond_drop_in;
  auto x_t = diffusion::q_sample(schedule_, x0, t, noise);
  model::Conditions c = b.has_compositions() ? composition_conditions(b, x_t.size(1), cond_drop)
                                             : model::Conditions{};
  if (!c.text_embeddings.defined()) {
    c.text_embeddings = encoder_->encode(b.texts);  // [B, clip] single text per sequence
    c.cond_drop = cond_drop;
  }
  c.mask = mask;
  auto x0_hat = model_->forward(x_t, t, c, rpe);
  auto per = masked_l2_per_sample(x0_hat, x0, mask);
  // Training only: validation stays the plain x0 error, comparable across recipes.
  if (!model_->is_training()) return per.mean();
  if (cfg_.optim.velocity_loss > 0 && x0.size(1) > 1) {
    // MDM's velocity term, on the features: frame-to-frame differences of the estimate against
    // the data's. An error that flickers from frame to frame (noise the skip term passes
    // through) costs twice its x0 error here, a slowly varying one almost nothing.
    const int64_t T = x0.size(1);
    auto d_hat = x0_hat.narrow(1, 1, T - 1) - x0_hat.narrow(1, 0, T - 1);
    auto d = x0.narrow(1, 1, T - 1) - x0.narrow(1, 0, T - 1);
    auto m = mask.narrow(1, 1, T - 1).logical_and(mask.narrow(1, 0, T - 1));
    per = per + cfg_.optim.velocity_loss * masked_l2_per_sample(d_hat, d, m);
  }
  if (cfg_.optim.loss_weighting == "none") return per.mean();
  if (cfg_.optim.loss_weighting == "edm") return (per * edm_weight_.index_select(0, t)).mean();
  return (per * loss_weights(schedule_, t, cfg_.optim.loss_weighting, cfg_.optim.min_snr_gamma))
      .mean();
}

StepStats TrainingSession::step() {
  Batch b = sampler_.next(cfg_.optim.batch_size, rng_);
  const int64_t B = b.x0.size(0);
  auto t = torch::empty({B}, torch::kLong);
  auto rpe = torch::empty({B}, torch::kFloat);
  auto drop = torch::empty({B}, torch::kBool);
  for (int64_t i = 0; i < B; ++i) {
    t[i] = static_cast<int64_t>(rng_() % static_cast<uint64_t>(cfg_.model.diffusion_steps));
    rpe[i] = uniform01(rng_) < cfg_.optim.rpe_ratio ? 1.0f : 0.0f;
    drop[i] = uniform01(rng_) < cfg_.model.cond_mask_prob;
  }
  // Noise, dropout and stochastic depth use torch's global generator (restored on resume).
  // The noise is drawn on the CPU whatever the device (loss_on moves it): the same run draws
  // the same noise everywhere. Dropout on a GPU draws from that device's generator.
  auto noise = torch::randn(b.x0.sizes());
  return step_on(b, t, noise, rpe, drop);
}

StepStats TrainingSession::step_on(const Batch& b, const torch::Tensor& t,
                                   const torch::Tensor& noise, const torch::Tensor& rpe,
                                   const torch::Tensor& drop) {
  model_->train();
  encoder_->set_training(true);
  auto loss = loss_on(b, t, noise, rpe, drop);
  if (cfg_.optim.warmup_steps > 0) {
    const double ramp = std::min(
        1.0, static_cast<double>(step_ + 1) / static_cast<double>(cfg_.optim.warmup_steps));
    for (auto& g : opt_->param_groups())
      static_cast<torch::optim::AdamWOptions&>(g.options()).lr(cfg_.optim.lr * ramp);
  }
  opt_->zero_grad();
  loss.backward();
  StepStats st{loss.item<double>(), b.valid_frames};
  if (group_ != nullptr && group_->world_size() > 1) average_gradients(&st);
  opt_->step();
  if (cfg_.optim.double_step) opt_->step();  // the reference's second update, same gradients
  ema_update();
  ++step_;
  frames_seen_ += st.valid_frames;
  return st;
}

void TrainingSession::average_gradients(StepStats* st) {
  torch::NoGradGuard ng;
  // One all-reduce per step: every gradient, then one "defined" count per parameter, the loss
  // and the valid frames. Gloo's latency, not its bandwidth, dominates for 3.4M floats. The
  // buffer is host memory whatever the device: gradients are copied to it and back (what
  // Gloo's own CUDA path does through pinned memory), and the accessor below reads it.
  const size_t n = params_.size();
  int64_t total = 0;
  for (const auto& p : params_) total += p.numel();
  auto flat = torch::zeros({total + static_cast<int64_t>(n) + 2}, torch::kFloat);
  int64_t off = 0;
  for (size_t i = 0; i < n; ++i) {
    const auto& p = params_[i];
    const auto& g = p.grad();
    if (g.defined()) {
      flat.narrow(0, off, p.numel()).copy_(g.reshape({-1}));
      flat[total + static_cast<int64_t>(i)] = 1.0f;
    }
    off += p.numel();
  }
  flat[total + static_cast<int64_t>(n)] = static_cast<float>(st->loss);
  flat[total + static_cast<int64_t>(n) + 1] = static_cast<float>(st->valid_frames);
  group_->all_reduce_sum(flat);
  const double world = group_->world_size();
  flat.narrow(0, 0, total).div_(world);
  auto acc = flat.accessor<float, 1>();
  off = 0;
  for (size_t i = 0; i < n; ++i) {
    auto& p = params_[i];
    const auto numel = p.numel();
    if (acc[total + static_cast<int64_t>(i)] > 0) {
      auto avg = flat.narrow(0, off, numel).view(p.sizes());
      if (p.grad().defined())
        p.mutable_grad().copy_(avg);
      else
        p.mutable_grad() = avg.to(p.device(), /*non_blocking=*/false, /*copy=*/true);
    }
    off += numel;
  }
  st->loss = acc[total + static_cast<int64_t>(n)] / world;
  st->valid_frames = static_cast<int64_t>(std::llround(acc[total + static_cast<int64_t>(n) + 1]));
}

void TrainingSession::sync_from_root() {
  if (group_ == nullptr || group_->world_size() <= 1) return;
  torch::NoGradGuard ng;
  const bool root = group_->rank() == 0;
  // Which parameters have optimiser state, and its step: rank 0's (doubles keep steps exact).
  const size_t n = params_.size();
  auto meta = torch::zeros({static_cast<int64_t>(2 * n + 3)}, torch::kDouble);
  auto key = [](const torch::Tensor& p) { return c10::guts::to_string(p.unsafeGetTensorImpl()); };
  if (root) {
    for (size_t i = 0; i < n; ++i) {
      auto it = opt_->state().find(key(params_[i]));
      if (it == opt_->state().end()) continue;
      meta[static_cast<int64_t>(2 * i)] = 1.0;
      meta[static_cast<int64_t>(2 * i + 1)] =
          static_cast<double>(static_cast<torch::optim::AdamWParamState&>(*it->second).step());
    }
    meta[static_cast<int64_t>(2 * n)] = static_cast<double>(step_);
    meta[static_cast<int64_t>(2 * n + 1)] = static_cast<double>(frames_seen_);
    meta[static_cast<int64_t>(2 * n + 2)] = static_cast<double>(ema_updates_);
  }
  group_->broadcast_from_root(meta);
  auto m = meta.accessor<double, 1>();
  std::vector<torch::Tensor> tensors;  // weights, EMA, then each state's two moments
  for (const auto& p : params_) tensors.push_back(p.detach());
  for (const auto& e : ema_) tensors.push_back(e);
  for (size_t i = 0; i < n; ++i) {
    if (m[static_cast<int64_t>(2 * i)] == 0) continue;
    const auto k = key(params_[i]);
    auto it = opt_->state().find(k);
    if (it == opt_->state().end()) {
      auto s = std::make_unique<torch::optim::AdamWParamState>();
      s->exp_avg(torch::zeros_like(params_[i]));
      s->exp_avg_sq(torch::zeros_like(params_[i]));
      it = opt_->state().emplace(k, std::move(s)).first;
    }
    auto& s = static_cast<torch::optim::AdamWParamState&>(*it->second);
    s.step(static_cast<int64_t>(m[static_cast<int64_t>(2 * i + 1)]));
    tensors.push_back(s.exp_avg());
    tensors.push_back(s.exp_avg_sq());
  }
  std::vector<torch::Tensor> views;
  views.reserve(tensors.size());
  for (const auto& t : tensors) views.push_back(t.reshape({-1}));
  auto flat = torch::cat(views).to(torch::kCPU);  // the collective takes host memory
  group_->broadcast_from_root(flat);
  int64_t off = 0;
  for (auto& t : tensors) {
    t.copy_(flat.narrow(0, off, t.numel()).view(t.sizes()));
    off += t.numel();
  }
  step_ = static_cast<int64_t>(m[static_cast<int64_t>(2 * n)]);
  frames_seen_ = static_cast<int64_t>(m[static_cast<int64_t>(2 * n + 1)]);
  ema_updates_ = static_cast<int64_t>(m[static_cast<int64_t>(2 * n + 2)]);
  // Different batches, noise and dropout on every rank: from (seed, step, rank), so the same
  // world size resumes the same way.
  const uint64_t s = cfg_.optim.seed ^ (0x9e3779b97f4a7c15ULL * static_cast<uint64_t>(step_ + 1)) ^
                     (0xbf58476d1ce4e5b9ULL * static_cast<uint64_t>(group_->rank() + 1));
  rng_.seed(s);
  torch::manual_seed(s);
}

double TrainingSession::validate() {
  if (ema_.empty()) return validate_current();
  swap_ema();
  double v = std::nan("");
  try {
    v = validate_current();
  } catch (...) {
    swap_ema();
    throw;
  }
  swap_ema();
  return v;
}

double TrainingSession::validate_live() { return validate_current(); }

double TrainingSession::validate_current() {
  if (val_.empty()) return std::nan("");
  torch::NoGradGuard ng;
  model_->eval();
  encoder_->set_training(false);
  double sum = 0;
  for (const auto& v : val_) {
    auto none = torch::zeros({v.batch.x0.size(0)}, torch::kBool);
    sum += loss_on(v.batch, v.t, v.noise, v.rpe, none).item<double>();
  }
  return sum / static_cast<double>(val_.size());
}

Status TrainingSession::save_state(const std::string& dir) {
  try {
    fs::create_directories(dir);
    // With EMA the bundle files (denoiser.animw, text_encoder.pt) hold the averaged weights,
    // which is what ships; the live weights the optimiser continues from sit beside them.
    const std::string live = ema_.empty() ? "" : "live_";
    if (auto st = model::save_weights(model_, dir + "/" + live + "denoiser.animw"); !st) return st;
    if (auto st = encoder_->save_weights(dir + "/" + live + "text_encoder.pt"); !st) return st;
    if (!ema_.empty()) {
      swap_ema();  // and back before returning
      Status st = model::save_weights(model_, dir + "/denoiser.animw");
      if (st) st = encoder_->save_weights(dir + "/text_encoder.pt");
      swap_ema();
      if (!st) return st;
    }
    {
      AdamStateOnCpu on_cpu(*opt_, params_, !device_.is_cpu());
      torch::save(*opt_, dir + "/optimizer.pt");
    }
    torch::save(generator_state(torch::kCPU), dir + "/torch_rng.pt");
    // A GPU's dropout draws from its own generator: kept beside the CPU's, so a resume on the
    // same kind of device continues it (not checked here: CPU-only LibTorch).
    if (device_.is_cuda()) torch::save(generator_state(device_), dir + "/torch_rng_cuda.pt");
    std::ostringstream r;
    r << rng_;
    if (auto w = write_text_file(dir + "/rng.txt", r.str()); !w) return w;
    std::ostringstream s;
    s << toml::table{{"step", step_},
                     {"seed", static_cast<int64_t>(cfg_.optim.seed)},
                     {"frames_seen", frames_seen_},
                     {"ema_updates", ema_updates_}}
      << "\n";
    if (auto w = write_text_file(dir + "/state.toml", s.str()); !w) return w;
    if (auto w = write_text_file(dir + "/train_config.toml", to_toml_string(cfg_)); !w) return w;
  } catch (const std::exception& e) {
    return error(Errc::kIoError, "cannot save checkpoint " + dir + ": " + e.what());
  }
  return Status::ok();
}

Status TrainingSession::load_weights(const std::string& dir) {
  try {
    if (auto st = model::load_weights(model_, dir + "/denoiser.animw"); !st) return st;
    if (auto st = encoder_->load_weights(dir + "/text_encoder.pt"); !st) return st;
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    return error(Errc::kParseError, "cannot load weights from " + dir + ": " + msg);
  }
  if (!ema_.empty()) ema_reset();  // the average starts at the weights it starts from
  return Status::ok();
}

Status TrainingSession::load_state(const std::string& dir) {
  try {
    // denoiser.animw holds the EMA when the run had one (save_state): it seeds this run's EMA,
    // then the live weights replace it in the model. A checkpoint without live_* files had no
    // EMA, and its weights are both.
    if (auto st = model::load_weights(model_, dir + "/denoiser.animw"); !st) return st;
    if (auto st = encoder_->load_weights(dir + "/text_encoder.pt"); !st) return st;
    const bool has_live = fs::exists(dir + "/live_denoiser.animw");
    if (!ema_.empty()) ema_reset();
    if (has_live) {
      if (auto st = model::load_weights(model_, dir + "/live_denoiser.animw"); !st) return st;
      if (auto st = encoder_->load_weights(dir + "/live_text_encoder.pt"); !st) return st;
    }
    // Read onto the CPU (what save_state writes on every device), then moved next to each
    // parameter.
    torch::load(*opt_, dir + "/optimizer.pt", torch::Device(torch::kCPU));
    if (!device_.is_cpu()) move_adam_state(*opt_, params_, std::nullopt);
    torch::Tensor torch_state;
    torch::load(torch_state, dir + "/torch_rng.pt", torch::Device(torch::kCPU));
    set_generator_state(torch::kCPU, torch_state);
    if (device_.is_cuda() && fs::exists(dir + "/torch_rng_cuda.pt")) {
      torch::Tensor cuda_state;
      torch::load(cuda_state, dir + "/torch_rng_cuda.pt", torch::Device(torch::kCPU));
      set_generator_state(device_, cuda_state);
    }
    std::ifstream r(dir + "/rng.txt");
    if (!(r >> rng_)) return error(Errc::kParseError, dir + "/rng.txt: bad RNG state");
    auto st = toml::parse_file(dir + "/state.toml");
    auto s = st["step"].value<int64_t>();
    if (!s || *s < 0) return error(Errc::kParseError, dir + "/state.toml: missing 'step'");
    step_ = *s;
    frames_seen_ = st["frames_seen"].value_or(int64_t{0});
    ema_updates_ = st["ema_updates"].value_or(*s);
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError, dir + "/state.toml: " + std::string(e.description()));
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    return error(Errc::kParseError, "cannot load checkpoint " + dir + ": " + msg);
  }
  return Status::ok();
}

}  // namespace anim::train
