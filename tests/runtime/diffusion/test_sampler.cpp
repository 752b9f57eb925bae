// Schedule, q_sample, samplers (DDPM-1000 and respaced), BPE modes, batched CFG, inpainting,
// NaN guard and determinism, on the fixture's small model.
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <array>
#include <cmath>
#include <cstdio>

#include "runtime/diffusion/sampler.hpp"
#include "runtime/model/device.hpp"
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

// Issue #19 item 3: a model of T = 50 diffusion steps.
TEST(Schedule, FiftyStepsIsMonotoneAndEndsNearZero) {
  const auto s = dif::Schedule::cosine(50);
  ASSERT_EQ(s.steps, 50);
  ASSERT_EQ(s.alphas_cumprod.size(), 50u);
  ASSERT_EQ(s.posterior_log_variance_clipped.size(), 50u);
  for (size_t i = 1; i < 50; ++i) EXPECT_LT(s.alphas_cumprod[i], s.alphas_cumprod[i - 1]) << i;
  for (double b : s.betas) EXPECT_TRUE(b > 0 && b <= 0.999) << b;
  EXPECT_GT(s.alphas_cumprod[0], 0.99);   // step 0: little noise
  EXPECT_LT(s.alphas_cumprod[49], 1e-5);  // step T-1: nearly pure noise
  for (double v : s.posterior_log_variance_clipped) EXPECT_TRUE(std::isfinite(v));
}

// The design claim behind a warm start: step k of cosine(T) has the noise level of step
// network_timestep(k, T) of cosine(1000), which is the timestep the network is fed. The plain
// rescale k * 1000 / T (guided-diffusion's rescale_timesteps) is one step of cosine(T) off.
TEST(Schedule, NetworkTimestepHasTheSameNoiseLevelAsTheReference) {
  const auto ref = dif::Schedule::cosine(1000);
  for (int T : {50, 100, 250}) {
    const auto s = dif::Schedule::cosine(T);
    double mapped = 0, rescaled = 0;
    for (int k = 0; k < T; ++k) {
      const double tn = dif::network_timestep(k, T);
      ASSERT_EQ(tn, std::round(tn)) << "T " << T << " k " << k;  // T divides 1000: a table row
      const auto j = static_cast<size_t>(tn);
      ASSERT_LT(j, 1000u);
      const auto kk = static_cast<size_t>(k);
      mapped = std::max(mapped, std::abs(s.alphas_cumprod[kk] - ref.alphas_cumprod[j]));
      rescaled = std::max(
          rescaled, std::abs(s.alphas_cumprod[kk] - ref.alphas_cumprod[kk * 1000 / size_t(T)]));
    }
    std::printf(
        "T = %d: max |alpha_bar_T[k] - alpha_bar_1000[t_net]| = %.3g with t_net = "
        "(k+1)*1000/T-1, %.3g with k*1000/T\n",
        T, mapped, rescaled);
    EXPECT_LT(mapped, 1e-5) << T;
    EXPECT_GT(rescaled, 100 * mapped) << T;
    EXPECT_EQ(dif::network_timestep(T - 1, T), 999.0);
  }
  for (int k : {0, 1, 500, 999}) EXPECT_EQ(dif::network_timestep(k, 1000), double(k));
}

TEST(Schedule, RespacingFiftyToTwentyPicksValidSteps) {
  const auto ts = dif::respaced_timesteps(20, 50);
  ASSERT_EQ(ts.size(), 20u);
  EXPECT_EQ(ts.front(), 49);
  EXPECT_EQ(ts.back(), 0);
  for (size_t i = 1; i < ts.size(); ++i) EXPECT_LT(ts[i], ts[i - 1]);
  for (auto t : ts) EXPECT_TRUE(t >= 0 && t < 50) << t;
  EXPECT_EQ(dif::respaced_timesteps(50, 50).size(), 50u);
  // BPE s = 125 on the 0..999 scale: APE iff 20 (k + 1) - 1 > 875, i.e. k >= 43 (7 of 50
  // steps, the reference 124 of 1000); the window's lowest t likewise.
  dif::SampleOptions o;
  EXPECT_FALSE(dif::step_uses_rpe(o, 43, 50));
  EXPECT_TRUE(dif::step_uses_rpe(o, 42, 50));
  o.attention_window = 3;
  o.attention_window_min_t = 400;  // 20 (k + 1) - 1 >= 400: k >= 20
  EXPECT_EQ(dif::step_attention_window(o, 20, 50), 3);
  EXPECT_EQ(dif::step_attention_window(o, 19, 50), 0);
}

// A T = 50 model with the weights of the T = 1000 fixture model: at step k it is the T = 1000
// model at step 20 (k + 1) - 1 (the same timestep row); it samples with 50 (ancestral) and 20
// (respaced) steps and refuses 51.
TEST_F(SamplerTest, FiftyStepModelSamplesAndRefusesMoreSteps) {
  auto cfg = model->config();
  cfg.diffusion_steps = 50;
  anim::model::FlowMDM m50(cfg);
  {
    torch::NoGradGuard ng;
    auto src = model->named_parameters();
    for (auto& p : m50->named_parameters()) p.value().copy_(src[p.key()]);
  }
  m50->eval();
  model->eval();
  {
    torch::NoGradGuard ng;
    auto x = torch::randn({1, T, F});
    for (int64_t k : {0, 21, 49}) {
      auto a = m50->forward(x, torch::full({1}, k, torch::kLong), cond, torch::ones({1}));
      auto b = model->forward(x, torch::full({1}, 20 * (k + 1) - 1, torch::kLong), cond,
                              torch::ones({1}));
      EXPECT_TRUE(torch::equal(a, b)) << k;
    }
  }
  dif::SampleOptions o;
  o.seed = 4;
  for (int steps : {50, 20}) {
    o.steps = steps;
    int total = 0;
    o.progress = [&](int, int n) { total = n; };
    auto r = dif::sample(m50, cond, T, F, o);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_EQ(total, steps);
    EXPECT_TRUE(torch::isfinite(*r).all().item<bool>());
  }
  o.progress = nullptr;
  o.steps = 51;
  auto r = dif::sample(m50, cond, T, F, o);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("51 sampler steps exceed the model's 50 diffusion steps"),
            std::string::npos)
      << r.message();
  o.steps = 1001;  // the T = 1000 default refuses more than 1000 the same way
  EXPECT_FALSE(dif::sample(model, cond, T, F, o).ok());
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

// --device cpu: the model moved to an explicit CPU device (and the conditions with it) samples
// bit for bit like the default path, with fast-sampler noise (eta) and inpainting; the result
// is on the CPU.
TEST_F(SamplerTest, ExplicitCpuDeviceSamplesBitIdentically) {
  auto dev = anim::model::parse_device("cpu");
  ASSERT_TRUE(dev.ok()) << dev.message();
  auto moved = dif::load_fixture_model(kFix);
  ASSERT_TRUE(moved.ok()) << moved.message();
  (*moved)->to(*dev);
  const auto cond_dev = anim::model::to_device(cond, *dev);
  dif::Inpainting ip;
  ip.known = torch::randn({T, F});
  ip.known_mask = torch::zeros({T}, torch::kBool);
  ip.known_mask.narrow(0, 0, 8).fill_(true);
  dif::SampleOptions o;
  o.steps = 10;
  o.seed = 5;
  o.eta = 0.5;
  o.attention_window = 3;
  o.attention_full_zone = 2;
  const std::array<const dif::Inpainting*, 2> inpaintings{nullptr, &ip};
  for (const dif::Inpainting* inp : inpaintings) {
    auto a = dif::sample(model, cond, T, F, o, inp);
    auto b = dif::sample(*moved, cond_dev, T, F, o, inp);
    ASSERT_TRUE(a.ok() && b.ok()) << a.message() << b.message();
    EXPECT_TRUE(b->device().is_cpu());
    EXPECT_TRUE(torch::equal(*a, *b)) << (inp ? "inpainted" : "free");
  }
  // The step primitive too, with and without guidance.
  torch::NoGradGuard ng;
  auto x = torch::randn({T, F});
  for (double g : {1.0, 2.5}) {
    auto a = dif::guided_x0(model, cond, x, 500, true, g);
    auto b = dif::guided_x0(*moved, cond_dev, x, 500, true, g);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_TRUE(torch::equal(*a, *b)) << g;
  }
}

// Only on a CUDA build with a GPU: the chain runs there from the same CPU noise and comes back
// on the CPU, close to the CPU chain.
TEST_F(SamplerTest, SamplesOnCudaWhenAvailable) {
  if (!torch::cuda::is_available())
    GTEST_SKIP() << "no CUDA in this LibTorch (Debian's is CPU-only): the CUDA path is untested";
  auto gpu = dif::load_fixture_model(kFix);
  ASSERT_TRUE(gpu.ok());
  (*gpu)->to(*anim::model::parse_device("cuda"));
  dif::SampleOptions o;
  o.steps = 10;
  o.seed = 5;
  auto a = dif::sample(model, cond, T, F, o);
  auto b = dif::sample(*gpu, cond, T, F, o);
  ASSERT_TRUE(a.ok() && b.ok()) << b.message();
  EXPECT_TRUE(b->device().is_cpu());
  EXPECT_TRUE(torch::allclose(*a, *b, 1e-3, 1e-3));
}

}  // namespace
