// Issue #19's recipe keys: v-prediction, loss weights, EMA, warm-up and one crop length per
// batch. Each default keeps the reference behaviour; these check what each does when on.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>

#include "runtime/diffusion/sampler.hpp"
#include "runtime/model/flowmdm.hpp"
#include "runtime/model/parameterisation.hpp"
#include "runtime/model/schedule.hpp"
#include "runtime/train/session.hpp"
#include "tests/runtime/train/test_train_helpers.hpp"

namespace anim::train {
namespace {

namespace fs = std::filesystem;

model::FlowMDMConfig tiny_model(const std::string& prediction) {
  auto c = testing::tiny_config().model;
  c.prediction = prediction;
  return c;
}

// Same architecture, another parameterisation: the weights of `from` into `to`.
void copy_weights(model::FlowMDM& from, model::FlowMDM& to) {
  torch::NoGradGuard ng;
  auto src = from->named_parameters();
  for (auto& p : to->named_parameters()) p.value().copy_(src[p.key()]);
}

// The v model's x0 is sqrt(abar) x_t + sqrt(1 - abar) F with F the x0 model's output for the
// same weights; and for the exact v target it gives back x0 to float tolerance.
TEST(VPrediction, X0FromTheHeadWithTheSkipTerm) {
  torch::manual_seed(1);
  model::FlowMDM mx(tiny_model("x0"));
  model::FlowMDM mv(tiny_model("v"));
  copy_weights(mx, mv);
  mx->eval();
  mv->eval();
  const auto s = diffusion::Schedule::cosine(1000);
  auto x_t = torch::randn({3, 20, 12});
  auto t = torch::tensor({0, 500, 999}, torch::kLong);
  model::Conditions c;
  c.text_embeddings = torch::randn({3, 32});
  auto w = torch::zeros({3});
  torch::NoGradGuard ng;
  auto head = mx->forward(x_t, t, c, w);
  auto x0 = mv->forward(x_t, t, c, w);
  for (int64_t i = 0; i < 3; ++i) {
    const auto ti = static_cast<size_t>(t[i].item<int64_t>());
    auto want = static_cast<float>(s.sqrt_alphas_cumprod[ti]) * x_t[i] +
                static_cast<float>(s.sqrt_one_minus_alphas_cumprod[ti]) * head[i];
    EXPECT_TRUE(torch::allclose(x0[i], want, 1e-5, 1e-5)) << "t " << ti;
  }
  // Round trip: with F = -v exactly, the skip term recovers x0.
  auto x0_true = torch::randn({20, 12}), eps = torch::randn({20, 12});
  for (size_t ti : {0u, 100u, 500u, 999u}) {
    const auto a = static_cast<float>(s.sqrt_alphas_cumprod[ti]);
    const auto b = static_cast<float>(s.sqrt_one_minus_alphas_cumprod[ti]);
    auto xt = a * x0_true + b * eps;
    auto v = a * eps - b * x0_true;
    EXPECT_TRUE(torch::allclose(a * xt + b * (-v), x0_true, 1e-5, 1e-5)) << "t " << ti;
  }
}

// x0_skip: x0 = c x_t / sqrt(abar) + (1 - c) F, c = s^2 / (sigma^2 + s^2): the head alone at
// t = 999, the trivial estimate x_t / sqrt(abar) as t -> 0.
TEST(VPrediction, X0SkipBlendsTheHeadWithTheTrivialEstimate) {
  torch::manual_seed(2);
  model::FlowMDM mx(tiny_model("x0"));
  auto cfg = tiny_model("x0_skip");
  cfg.skip_sigma = 0.3;
  model::FlowMDM ms(cfg);
  copy_weights(mx, ms);
  mx->eval();
  ms->eval();
  const auto s = diffusion::Schedule::cosine(1000);
  auto x_t = torch::randn({4, 16, 12});
  auto t = torch::tensor({0, 100, 600, 999}, torch::kLong);
  model::Conditions c;
  c.text_embeddings = torch::randn({4, 32});
  auto w = torch::ones({4});
  torch::NoGradGuard ng;
  auto head = mx->forward(x_t, t, c, w);
  auto x0 = ms->forward(x_t, t, c, w);
  for (int64_t i = 0; i < 4; ++i) {
    const auto ti = static_cast<size_t>(t[i].item<int64_t>());
    const double ab = s.alphas_cumprod[ti];
    const double k = 0.09 / ((1 - ab) / ab + 0.09);
    auto want =
        static_cast<float>(k / std::sqrt(ab)) * x_t[i] + static_cast<float>(1 - k) * head[i];
    EXPECT_TRUE(torch::allclose(x0[i], want, 1e-4, 1e-5)) << "t " << ti;
    EXPECT_TRUE(torch::isfinite(x0[i]).all().item<bool>());
  }
  EXPECT_TRUE(torch::allclose(x0[3], head[3], 1e-4, 1e-4));  // t = 999: the head
  auto trivial = x_t[0] / static_cast<float>(std::sqrt(s.alphas_cumprod[0]));
  EXPECT_LT((x0[0] - trivial).abs().max().item<float>(), 0.01f);  // t = 0: x_t / sqrt(abar)
  auto bad = cfg;
  bad.skip_sigma = 0;
  EXPECT_FALSE(bad.validate("test").is_ok());
}

TEST(VPrediction, ConfigKeyIsCheckedAndWrittenOnlyWhenNotX0) {
  auto bad = tiny_model("eps");
  EXPECT_FALSE(bad.validate("test").is_ok());
  EXPECT_FALSE(model::to_toml(tiny_model("x0")).contains("prediction"));
  auto t = model::to_toml(tiny_model("v"));
  ASSERT_TRUE(t.contains("prediction"));
  auto back = model::config_from_toml(t, "test");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->prediction, "v");
}

TEST(LossWeights, MinSnrAndV) {
  const auto s = diffusion::Schedule::cosine(1000);
  auto t = torch::tensor({0, 100, 400, 999}, torch::kLong);
  auto none = TrainingSession::loss_weights(s, t, "none", 5.0);
  EXPECT_TRUE(torch::equal(none, torch::ones({4})));
  auto ms = TrainingSession::loss_weights(s, t, "min_snr", 5.0);
  auto v = TrainingSession::loss_weights(s, t, "v", 5.0);
  for (int64_t i = 0; i < 4; ++i) {
    const double ab = s.alphas_cumprod[static_cast<size_t>(t[i].item<int64_t>())];
    const double snr = ab / (1 - ab);
    EXPECT_NEAR(ms[i].item<double>(), std::min(snr, 5.0), 1e-5 * std::max(1.0, snr));
    EXPECT_NEAR(v[i].item<double>(), 1 + snr, 1e-3 * (1 + snr));
  }
  EXPECT_FLOAT_EQ(ms[0].item<float>(), 5.0f);  // capped at low noise
  EXPECT_LT(ms[3].item<float>(), 1e-3f);       // ~SNR at high noise
}

// edm: 1 / out^2 capped; x0 -> 1 everywhere, x0_skip -> (1 + s^2 / sigma^2)^2 up to the cap.
TEST(LossWeights, EdmWeighsTheHeadEquallyUpToTheCap) {
  const auto s = diffusion::Schedule::cosine(1000);
  auto x0 = TrainingSession::edm_weights(model::output_coefficients(tiny_model("x0")), 100.0);
  for (double w : x0) EXPECT_DOUBLE_EQ(w, 1.0);
  auto cfg = tiny_model("x0_skip");
  cfg.skip_sigma = 0.3;
  auto w = TrainingSession::edm_weights(model::output_coefficients(cfg), 100.0);
  for (size_t t : {300u, 600u, 999u}) {
    const double ab = s.alphas_cumprod[t], sig2 = (1 - ab) / ab;
    EXPECT_NEAR(w[t], std::min(std::pow(1 + 0.09 / sig2, 2), 100.0), 1e-6 * w[t]) << t;
  }
  EXPECT_DOUBLE_EQ(w[0], 100.0);  // capped at low noise
  EXPECT_NEAR(w[999], 1.0, 1e-6);
}

struct ThreeClips {
  std::vector<std::vector<float>> store;
  ClipSet set;
  explicit ThreeClips(int64_t F) {
    set.feature_dim = F;
    for (int c = 0; c < 3; ++c) store.push_back(testing::synthetic_features(c, 25 + 40 * c, F));
    for (int c = 0; c < 3; ++c)
      set.clips.push_back({"c" + std::to_string(c),
                           store[static_cast<size_t>(c)].data(),
                           25 + 40 * c,
                           {"walk"},
                           "walk"});
  }
};

// One length per batch: every crop is min(L, clip), its frames are the clip's frames at its
// offset in order, the mask covers exactly them and valid_frames counts them all.
TEST(CropSampler, BatchLengthKeepsEveryFrame) {
  const ThreeClips c(4);
  CropSampler s(c.set, 30, 60);
  s.set_batch_length(true);
  std::mt19937_64 rng(7);
  int64_t padded = 0, valid = 0;
  for (int it = 0; it < 50; ++it) {
    auto b = s.next(8, rng);
    int64_t longest = 0, sum = 0;
    for (size_t i = 0; i < 8; ++i) {
      const auto& clip = c.set.clips[b.clips[i]];
      const int64_t L = b.lengths[i];
      longest = std::max(longest, L);
      sum += L;
      EXPECT_TRUE(L == std::min<int64_t>(clip.length, b.x0.size(1)) || L == b.x0.size(1))
          << "crop " << L << " of a " << clip.length << "-frame clip in a " << b.x0.size(1)
          << "-frame batch";
      const auto row = static_cast<int64_t>(i);
      EXPECT_EQ(b.mask[row].sum().item<int64_t>(), L);
      auto want = torch::from_blob(const_cast<float*>(clip.features) + b.offsets[i] * 4, {L, 4});
      EXPECT_TRUE(torch::equal(b.x0[row].narrow(0, 0, L), want));
    }
    EXPECT_EQ(longest, b.x0.size(1));
    EXPECT_EQ(b.valid_frames, sum);
    padded += 8 * b.x0.size(1);
    valid += sum;
  }
  // Only the 25-frame clip is ever padded, so most of the batch tensor is real frames.
  EXPECT_GT(static_cast<double>(valid) / static_cast<double>(padded), 0.7);
}

TEST(Ema, UpdateSwapAndResume) {
  auto cfg = testing::tiny_config();
  cfg.optim.ema_decay = 0.9;
  const ThreeClips c(cfg.model.input_feats);
  TrainingSession s(cfg, testing::tiny_vocabulary(), c.set, &c.set);
  ASSERT_TRUE(s.has_ema());
  auto first = s.model()->parameters()[0].detach().clone();
  s.step();  // update 0: d = min(0.9, 1/10) = 0.1
  auto live1 = s.model()->parameters()[0].detach().clone();
  s.swap_ema();
  auto ema1 = s.model()->parameters()[0].detach().clone();
  s.swap_ema();
  EXPECT_TRUE(torch::equal(s.model()->parameters()[0], live1));  // swap twice = unchanged
  EXPECT_TRUE(torch::allclose(ema1, 0.1 * first + 0.9 * live1, 1e-6, 1e-6));
  s.step();  // update 1: d = min(0.9, 2/11)
  auto live2 = s.model()->parameters()[0].detach().clone();
  s.swap_ema();
  auto ema2 = s.model()->parameters()[0].detach().clone();
  s.swap_ema();
  const double d = 2.0 / 11.0;
  EXPECT_TRUE(torch::allclose(ema2, d * ema1 + (1 - d) * live2, 1e-6, 1e-6));

  // The checkpoint's bundle files hold the EMA, live_* the live weights; resume continues both.
  const auto dir = (fs::temp_directory_path() / "anim_train_ema_test").string();
  fs::remove_all(dir);
  ASSERT_TRUE(s.save_state(dir).is_ok());
  EXPECT_TRUE(fs::exists(dir + "/live_denoiser.animw"));
  const double next = s.step().loss;
  // (Loaded only now: building a model draws from torch's global RNG, which the step uses.)
  auto shipped = model::load_model(dir + "/denoiser.animw");
  ASSERT_TRUE(shipped.ok()) << shipped.message();
  EXPECT_TRUE(torch::equal((*shipped)->parameters()[0], ema2));
  s.swap_ema();
  auto ema3 = s.model()->parameters()[0].detach().clone();
  TrainingSession r(cfg, testing::tiny_vocabulary(), c.set, &c.set);
  ASSERT_TRUE(r.load_state(dir).is_ok());
  EXPECT_TRUE(torch::equal(r.model()->parameters()[0], live2));
  EXPECT_DOUBLE_EQ(r.step().loss, next);
  r.swap_ema();
  EXPECT_TRUE(torch::allclose(r.model()->parameters()[0], ema3, 1e-7, 1e-7));
  fs::remove_all(dir);
}

// The velocity term adds the error of frame-to-frame differences: zero for an estimate off by
// a constant, positive for one that flickers; validation leaves it out.
TEST(LossWeights, VelocityLossPenalisesFlicker) {
  auto cfg = testing::tiny_config();
  cfg.optim.velocity_loss = 1.0;
  cfg.optim.val_batches = 1;
  const ThreeClips c(cfg.model.input_feats);
  TrainingSession with(cfg, testing::tiny_vocabulary(), c.set, &c.set);
  cfg.optim.velocity_loss = 0.0;
  TrainingSession without(cfg, testing::tiny_vocabulary(), c.set, &c.set);
  EXPECT_DOUBLE_EQ(with.validate(), without.validate());
  const double a = with.step().loss, b = without.step().loss;  // same batch, noise and weights
  EXPECT_GT(a, b);
}

// Validation is the plain x0 error whatever the training weights, so recipes compare.
TEST(LossWeights, ValidationStaysUnweighted) {
  auto cfg = testing::tiny_config();
  const ThreeClips c(cfg.model.input_feats);
  TrainingSession plain(cfg, testing::tiny_vocabulary(), c.set, &c.set);
  cfg.optim.loss_weighting = "min_snr";
  TrainingSession weighted(cfg, testing::tiny_vocabulary(), c.set, &c.set);
  EXPECT_DOUBLE_EQ(plain.validate(), weighted.validate());
}

// Issue #19 item 3: [model] diffusion_steps T.
TEST(DiffusionSteps, ConfigKeyIsCheckedAndWrittenOnlyWhenNot1000) {
  auto c = tiny_model("x0");
  EXPECT_EQ(c.diffusion_steps, 1000);
  EXPECT_FALSE(model::to_toml(c).contains("diffusion_steps"));  // reference headers unchanged
  c.diffusion_steps = 50;
  auto t = model::to_toml(c);
  ASSERT_TRUE(t.contains("diffusion_steps"));
  auto back = model::config_from_toml(t, "test");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->diffusion_steps, 50);
  for (int bad : {0, 1, 1001}) {
    c.diffusion_steps = bad;
    EXPECT_FALSE(c.validate("test").is_ok()) << bad;
  }
  // The bundle defaults of a training config cannot ask for more steps than the model has.
  const char* text = "[model]\ndiffusion_steps = 50\n[sampling]\nsteps = 60\n";
  auto r = parse_train_config(text, "t50.toml");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("sampling.steps 60 exceeds model.diffusion_steps 50"),
            std::string::npos)
      << r.message();
  auto v2 = load_train_config(std::string(ANIM_SOURCE_DIR) + "/config/train/v2-t50.toml");
  ASSERT_TRUE(v2.ok()) << v2.message();
  EXPECT_EQ(v2->model.diffusion_steps, 50);
}

// The parameterisation and loss-weight tables have one entry per step of the model's schedule.
TEST(DiffusionSteps, ParameterisationTablesAreSizedT) {
  auto cfg = tiny_model("v");
  cfg.diffusion_steps = 50;
  const auto k = model::output_coefficients(cfg);
  const auto s = diffusion::Schedule::cosine(50);
  ASSERT_EQ(k.skip.size(), 50u);
  ASSERT_EQ(k.out.size(), 50u);
  for (size_t i = 0; i < 50; ++i) {
    EXPECT_DOUBLE_EQ(k.skip[i], s.sqrt_alphas_cumprod[i]);
    EXPECT_DOUBLE_EQ(k.out[i], std::sqrt(1 - s.alphas_cumprod[i]));
  }
  EXPECT_EQ(TrainingSession::edm_weights(k, 100.0).size(), 50u);
  auto x0 = tiny_model("x0");
  x0.diffusion_steps = 50;
  EXPECT_EQ(model::output_coefficients(x0).out.size(), 50u);
}

// One training step of a tiny T = 50 model, for the x0 head and for the v head under the edm
// weights (the tables indexed by t), with validation on t in [0, 50).
TEST(DiffusionSteps, TrainingStepsOnFiftySteps) {
  for (const char* pred : {"x0", "v"}) {
    auto cfg = testing::tiny_config();
    cfg.model.prediction = pred;
    cfg.model.diffusion_steps = 50;
    cfg.optim.loss_weighting = std::string(pred) == "v" ? "edm" : "none";
    const ThreeClips c(cfg.model.input_feats);
    TrainingSession s(cfg, testing::tiny_vocabulary(), c.set, &c.set);
    EXPECT_EQ(s.model()->config().diffusion_steps, 50);
    const double v0 = s.validate();
    EXPECT_TRUE(std::isfinite(v0)) << pred;
    for (int i = 0; i < 3; ++i) {
      const auto st = s.step();
      EXPECT_TRUE(std::isfinite(st.loss)) << pred;
    }
    EXPECT_TRUE(std::isfinite(s.validate())) << pred;
  }
}

}  // namespace
}  // namespace anim::train
