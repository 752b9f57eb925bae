// Schedule, q_sample, samplers (DDPM-1000 and respaced), BPE modes, batched CFG, inpainting,
// NaN guard and determinism, on the fixture's small model.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>

#include "runtime/diffusion/sampler.hpp"
#include "runtime/reference/reference_check.hpp"

namespace {

namespace dif = anim::diffusion;
const std::string kFix = std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference";

class SamplerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    at::set_num_threads(1);
    auto m = dif::load_fixture_model(kFix);
    ASSERT_TRUE(m.ok()) << m.message();
    model = *m;
    F = model->config().input_feats;
    torch::manual_seed(11);
    cond = anim::model::make_composition_conditions({10, 14, 12},
                                                    torch::randn({3, model->config().clip_dim}));
  }
  anim::model::FlowMDM model{nullptr};
  anim::model::Conditions cond;
  int64_t F = 0;
  const int64_t T = 36;
};

TEST(Schedule, CheckValuesOfTheSpec) {
  auto s = dif::Schedule::cosine(1000);
  ASSERT_EQ(s.betas.size(), 1000u);
  EXPECT_NEAR(s.betas[0], 4.128422482196914e-05, 1e-17);
  EXPECT_NEAR(s.betas[499], 0.0031458862304780677, 1e-15);
  EXPECT_DOUBLE_EQ(s.betas[999], 0.999);
  EXPECT_NEAR(s.alphas_cumprod[499], 0.4938435904406382, 1e-15);
  EXPECT_NEAR(s.alphas_cumprod[999], 2.4287669070348567e-09, 1e-20);
  EXPECT_EQ(s.posterior_log_variance_clipped[0], s.posterior_log_variance_clipped[1]);
  EXPECT_EQ(s.alphas_cumprod_prev[0], 1.0);
}

TEST(Schedule, QSampleFormula) {
  auto s = dif::Schedule::cosine(1000);
  auto x0 = torch::randn({2, 5, 3});
  auto n = torch::randn({2, 5, 3});
  auto t = torch::tensor({0, 700}, torch::kLong);
  auto xt = dif::q_sample(s, x0, t, n);
  for (int b = 0; b < 2; ++b) {
    const auto ti = static_cast<size_t>(t[b].item<int64_t>());
    auto want = float(s.sqrt_alphas_cumprod[ti]) * x0[b] +
                float(s.sqrt_one_minus_alphas_cumprod[ti]) * n[b];
    EXPECT_TRUE(torch::allclose(xt[b], want, 0, 1e-6));
  }
}

TEST(Schedule, RespacedTimesteps) {
  auto all = dif::respaced_timesteps(1000);
  ASSERT_EQ(all.size(), 1000u);
  EXPECT_EQ(all.front(), 999);
  EXPECT_EQ(all.back(), 0);
  for (int k : {1, 2, 10, 20, 50, 999}) {
    auto ts = dif::respaced_timesteps(k);
    ASSERT_EQ(ts.size(), static_cast<size_t>(k));
    EXPECT_EQ(ts.front(), 999);
    if (k > 1) {
      EXPECT_EQ(ts.back(), 0);
    }
    for (size_t i = 1; i < ts.size(); ++i) EXPECT_LT(ts[i], ts[i - 1]);
  }
  dif::SampleOptions o;  // BPE s=125 on original t: APE t>=876
  EXPECT_FALSE(dif::step_uses_rpe(o, 876));
  EXPECT_TRUE(dif::step_uses_rpe(o, 875));
  o.pe_mode = dif::PeMode::kApe;
  EXPECT_FALSE(dif::step_uses_rpe(o, 0));
  o.pe_mode = dif::PeMode::kRpe;
  EXPECT_TRUE(dif::step_uses_rpe(o, 999));
}

TEST_F(SamplerTest, BatchedCfgEqualsTwoSeparatePasses) {
  torch::NoGradGuard ng;
  auto x = torch::randn({T, F});
  for (bool rpe : {false, true}) {
    auto g = dif::guided_x0(model, cond, x, 900, rpe, 2.5);
    ASSERT_TRUE(g.ok()) << g.message();
    auto tt = torch::full({1}, 900, torch::kLong);
    auto w = torch::full({1}, rpe ? 1.f : 0.f);
    auto c = model->forward(x.unsqueeze(0), tt, cond, w)[0];
    auto u = model->forward(x.unsqueeze(0), tt, cond, w, true)[0];
    EXPECT_TRUE(torch::allclose(*g, u + 2.5f * (c - u), 1e-5, 1e-5));
    auto only_c = dif::guided_x0(model, cond, x, 900, rpe, 1.0);
    EXPECT_TRUE(torch::equal(*only_c, c));
  }
}

TEST_F(SamplerTest, SeededDeterministicAndSeedSensitive) {
  dif::SampleOptions o;
  o.steps = 10;
  o.seed = 5;
  o.eta = 0.5;
  auto a = dif::sample(model, cond, T, F, o);
  auto b = dif::sample(model, cond, T, F, o);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(torch::equal(*a, *b));
  o.seed = 6;
  auto c = dif::sample(model, cond, T, F, o);
  EXPECT_FALSE(torch::equal(*a, *c));
  EXPECT_EQ(a->sizes(), torch::IntArrayRef({T, F}));
}

TEST_F(SamplerTest, PeModesMatchBpeExtremes) {
  dif::SampleOptions o;
  o.steps = 8;
  o.seed = 1;
  o.pe_mode = dif::PeMode::kApe;
  auto ape = dif::sample(model, cond, T, F, o);
  o.pe_mode = dif::PeMode::kRpe;
  auto rpe = dif::sample(model, cond, T, F, o);
  o.pe_mode = dif::PeMode::kBpe;
  o.bpe_denoising_step = -1;
  auto bpe_ape = dif::sample(model, cond, T, F, o);
  o.bpe_denoising_step = 0;
  auto bpe_rpe = dif::sample(model, cond, T, F, o);
  o.bpe_denoising_step = 125;
  auto bpe = dif::sample(model, cond, T, F, o);
  ASSERT_TRUE(ape.ok() && rpe.ok() && bpe_ape.ok() && bpe_rpe.ok() && bpe.ok());
  EXPECT_TRUE(torch::equal(*ape, *bpe_ape));
  EXPECT_TRUE(torch::equal(*rpe, *bpe_rpe));
  EXPECT_FALSE(torch::equal(*ape, *rpe));
  EXPECT_FALSE(torch::equal(*bpe, *rpe));
  EXPECT_FALSE(torch::equal(*bpe, *ape));
}

// The narrowed window applies to the steps with t >= attention_window_min_t only, and reaches
// the model: min_t above every visited step is the plain sampler, min_t 0 changes the result.
TEST_F(SamplerTest, AttentionWindowFollowsItsSchedule) {
  dif::SampleOptions o;
  o.attention_window = 3;
  o.attention_window_min_t = 400;
  EXPECT_EQ(dif::step_attention_window(o, 999), 3);
  EXPECT_EQ(dif::step_attention_window(o, 400), 3);
  EXPECT_EQ(dif::step_attention_window(o, 399), 0);
  o.attention_window = 0;
  EXPECT_EQ(dif::step_attention_window(o, 999), 0);

  o.steps = 6;
  o.seed = 2;
  auto plain = dif::sample(model, cond, T, F, o);
  o.attention_window = 3;
  o.attention_window_min_t = 999;  // above every step but the first (t = 999)
  auto first_only = dif::sample(model, cond, T, F, o);
  o.attention_window_min_t = 0;
  auto all = dif::sample(model, cond, T, F, o);
  o.attention_full_zone = 1000;  // every query near a boundary: the full window again
  auto zoned = dif::sample(model, cond, T, F, o);
  ASSERT_TRUE(plain.ok() && first_only.ok() && all.ok() && zoned.ok());
  EXPECT_FALSE(torch::equal(*plain, *first_only));
  EXPECT_FALSE(torch::equal(*first_only, *all));
  EXPECT_TRUE(torch::equal(*plain, *zoned));
}

// The reference chain: 1000 ancestral steps, x_{t-1} = c1 x0 + c2 x_t + sigma z, with the
// fixture's one-step value reproduced by p_sample_step (parity test) — here: the full loop runs,
// reports progress, is finite and deterministic.
TEST_F(SamplerTest, Ddpm1000RunsWithProgress) {
  dif::SampleOptions o;
  o.steps = 1000;
  o.seed = 2;
  int calls = 0, last = 0;
  o.progress = [&](int step, int total) {
    ++calls;
    last = step;
    EXPECT_EQ(total, 1000);
  };
  auto c20 =
      anim::model::make_composition_conditions({20}, torch::randn({1, model->config().clip_dim}));
  auto a = dif::sample(model, c20, 20, F, o);
  ASSERT_TRUE(a.ok()) << a.message();
  EXPECT_EQ(calls, 1000);
  EXPECT_EQ(last, 1000);
  EXPECT_TRUE(torch::isfinite(*a).all().item<bool>());
}

TEST_F(SamplerTest, InpaintedFramesComeBackBitIdentical) {
  dif::Inpainting ip;
  ip.known = torch::randn({T, F}) * 3.0;
  ip.known_mask = torch::zeros({T}, torch::kBool);
  ip.known_mask.narrow(0, 0, 12).fill_(true);  // committed context at the start
  ip.known_mask[20] = true;
  for (int steps : {1000, 10}) {
    dif::SampleOptions o;
    o.steps = steps;
    o.seed = 9;
    auto r = dif::sample(model, cond, T, F, o, &ip);
    ASSERT_TRUE(r.ok()) << r.message();
    auto m = ip.known_mask;
    EXPECT_TRUE(torch::equal(r->index({m}), ip.known.index({m}))) << steps;
    // Unknown frames are generated, not copied.
    EXPECT_FALSE(torch::equal(r->index({m.logical_not()}), ip.known.index({m.logical_not()})));
    // And the known frames influence the rest (they are imposed during the chain, not after).
    if (steps == 1000) continue;  // one long chain is enough for this test's run time
    auto free = dif::sample(model, cond, T, F, o);
    EXPECT_GT((r->narrow(0, 12, 3) - free->narrow(0, 12, 3)).abs().max().item<float>(), 1e-4);
  }
}

TEST_F(SamplerTest, NanInModelIsAnErrorNotSilentData) {
  {
    torch::NoGradGuard ng;
    model->named_parameters()["output_process.poseFinal.bias"][0] = NAN;
  }
  dif::SampleOptions o;
  o.steps = 5;
  auto r = dif::sample(model, cond, T, F, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("NaN"), std::string::npos) << r.message();
  auto g = dif::guided_x0(model, cond, torch::randn({T, F}), 500, true, 1.5);
  EXPECT_FALSE(g.ok());
}

TEST_F(SamplerTest, BadArgumentsAreErrors) {
  dif::SampleOptions o;
  o.steps = 5;
  EXPECT_FALSE(dif::sample(model, cond, T, F + 1, o).ok());
  EXPECT_FALSE(dif::sample(model, cond, 0, F, o).ok());
  o.steps = 0;
  EXPECT_FALSE(dif::sample(model, cond, T, F, o).ok());
  o.steps = 5;
  dif::Inpainting ip{torch::zeros({T - 1, F}), torch::zeros({T}, torch::kBool)};
  EXPECT_FALSE(dif::sample(model, cond, T, F, o, &ip).ok());
  // Conditions for a different length: a clear error from the forward, not a crash.
  auto r = dif::sample(model, cond, T + 4, F, o);
  EXPECT_FALSE(r.ok());
  auto noise = torch::zeros({T, F + 2});
  EXPECT_FALSE(dif::sample(model, cond, T, F, o, nullptr, &noise).ok());
}

TEST_F(SamplerTest, InitialNoiseIsUsed) {
  dif::SampleOptions o;
  o.steps = 4;
  auto n1 = torch::randn({T, F});
  auto n2 = n1.clone();
  o.seed = 1;
  auto a = dif::sample(model, cond, T, F, o, nullptr, &n1);
  o.seed = 2;  // eta = 0: the seed no longer matters once x_T is given
  auto b = dif::sample(model, cond, T, F, o, nullptr, &n2);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(torch::equal(*a, *b));
}

}  // namespace
