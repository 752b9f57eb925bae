#include "runtime/train/session.hpp"

#include <ATen/CPUGeneratorImpl.h>
#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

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

namespace {

std::vector<torch::Tensor> all_parameters(model::FlowMDM& m, text::LearnedTextEncoder& e) {
  auto p = m->parameters();
  for (auto& q : e.trainable_parameters()) p.push_back(q);
  return p;
}

}  // namespace

TrainingSession::TrainingSession(const TrainConfig& cfg, text::Vocabulary vocab,
                                 const ClipSet& train, const ClipSet* val)
    : cfg_(cfg),
      train_(train),
      sampler_(train, cfg.optim.min_crop, cfg.optim.max_crop, cfg.optim.content_balance),
      schedule_(diffusion::Schedule::cosine(1000)),
      rng_(cfg.optim.seed) {
  // run_training checks these settings against the clip set first (speed_augment_of).
  if (auto st = sampler_.set_speed_augment(speed_augment_of(cfg.optim)); !st)
    throw std::invalid_argument(st.message());
  torch::manual_seed(cfg.optim.seed);
  model_ = model::FlowMDM(cfg.model);
  auto tcfg = cfg.text;
  tcfg.out_dim = cfg.model.clip_dim;
  encoder_ = std::make_unique<text::LearnedTextEncoder>(std::move(vocab), tcfg);
  opt_ = std::make_unique<torch::optim::AdamW>(
      all_parameters(model_, *encoder_),
      torch::optim::AdamWOptions(cfg.optim.lr).weight_decay(cfg.optim.weight_decay));

  if (val != nullptr && !val->clips.empty() && cfg.optim.val_batches > 0) {
    // Fixed validation batches: same crops, timesteps and noise at every evaluation.
    std::mt19937_64 vrng(cfg.optim.seed ^ 0x5eed5eedULL);
    auto gen = at::detail::createCPUGenerator(cfg.optim.seed + 7);
    CropSampler vs(*val, cfg.optim.min_crop, cfg.optim.max_crop);
    for (int64_t i = 0; i < cfg.optim.val_batches; ++i) {
      ValBatch vb;
      vb.batch = vs.next(cfg.optim.batch_size, vrng);
      const int64_t B = vb.batch.x0.size(0);
      vb.t = torch::randint(0, 1000, {B}, gen, torch::kLong);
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

torch::Tensor TrainingSession::masked_l2(const torch::Tensor& x, const torch::Tensor& y,
                                         const torch::Tensor& mask) {
  auto m = mask.to(torch::kFloat).unsqueeze(-1);  // [B,T,1]
  auto se = ((x - y).pow(2) * m).sum({1, 2});
  auto n = m.sum({1, 2}) * static_cast<double>(x.size(2));
  return (se / n.clamp_min(1.0)).mean();
}

torch::Tensor TrainingSession::loss_on(const Batch& b, const torch::Tensor& t,
                                       const torch::Tensor& noise, const torch::Tensor& rpe,
                                       const torch::Tensor& cond_drop) {
  auto x_t = diffusion::q_sample(schedule_, b.x0, t, noise);
  model::Conditions c;
  c.text_embeddings = encoder_->encode(b.texts);  // [B, clip] single text per sequence
  c.mask = b.mask;
  c.cond_drop = cond_drop;
  auto x0_hat = model_->forward(x_t, t, c, rpe);
  return masked_l2(x0_hat, b.x0, b.mask);
}

StepStats TrainingSession::step() {
  model_->train();
  encoder_->set_training(true);
  Batch b = sampler_.next(cfg_.optim.batch_size, rng_);
  const int64_t B = b.x0.size(0);
  auto t = torch::empty({B}, torch::kLong);
  auto rpe = torch::empty({B}, torch::kFloat);
  auto drop = torch::empty({B}, torch::kBool);
  for (int64_t i = 0; i < B; ++i) {
    t[i] = static_cast<int64_t>(rng_() % 1000);
    rpe[i] = uniform01(rng_) < cfg_.optim.rpe_ratio ? 1.0f : 0.0f;
    drop[i] = uniform01(rng_) < cfg_.model.cond_mask_prob;
  }
  // Noise, dropout and stochastic depth use torch's global generator (restored on resume).
  auto noise = torch::randn(b.x0.sizes());
  auto loss = loss_on(b, t, noise, rpe, drop);
  opt_->zero_grad();
  loss.backward();
  opt_->step();
  if (cfg_.optim.double_step) opt_->step();  // the reference's second update, same gradients
  ++step_;
  return {loss.item<double>(), b.valid_frames};
}

double TrainingSession::validate() {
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

Status TrainingSession::save_state(const std::string& dir) const {
  try {
    fs::create_directories(dir);
    if (auto st = model::save_weights(model_, dir + "/denoiser.animw"); !st) return st;
    if (auto st = encoder_->save_weights(dir + "/text_encoder.pt"); !st) return st;
    torch::save(*opt_, dir + "/optimizer.pt");
    auto gen = at::detail::getDefaultCPUGenerator();
    torch::Tensor torch_state;
    {
      std::lock_guard<std::mutex> lock(gen.mutex());
      torch_state = gen.get_state();
    }
    torch::save(torch_state, dir + "/torch_rng.pt");
    std::ostringstream r;
    r << rng_;
    if (auto w = write_text_file(dir + "/rng.txt", r.str()); !w) return w;
    std::ostringstream s;
    s << toml::table{{"step", step_}, {"seed", static_cast<int64_t>(cfg_.optim.seed)}} << "\n";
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
  return Status::ok();
}

Status TrainingSession::load_state(const std::string& dir) {
  try {
    if (auto st = model::load_weights(model_, dir + "/denoiser.animw"); !st) return st;
    if (auto st = encoder_->load_weights(dir + "/text_encoder.pt"); !st) return st;
    torch::load(*opt_, dir + "/optimizer.pt");
    torch::Tensor torch_state;
    torch::load(torch_state, dir + "/torch_rng.pt");
    auto gen = at::detail::getDefaultCPUGenerator();
    {
      std::lock_guard<std::mutex> lock(gen.mutex());
      gen.set_state(torch_state);
    }
    std::ifstream r(dir + "/rng.txt");
    if (!(r >> rng_)) return error(Errc::kParseError, dir + "/rng.txt: bad RNG state");
    auto st = toml::parse_file(dir + "/state.toml");
    auto s = st["step"].value<int64_t>();
    if (!s || *s < 0) return error(Errc::kParseError, dir + "/state.toml: missing 'step'");
    step_ = *s;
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
