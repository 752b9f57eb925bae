// Structure and behaviour of the FlowMDM denoiser beyond the fixture values: names, windowing,
// padding, condition dropout, training mode, configuration.
#include <gtest/gtest.h>
#include <torch/cuda.h>
#include <torch/torch.h>

#include <set>

#include "runtime/core/npy.hpp"
#include "runtime/model/device.hpp"
#include "runtime/model/flowmdm.hpp"
#include "runtime/reference/reference_check.hpp"

namespace {

using anim::model::Conditions;
using anim::model::FlowMDM;
using anim::model::FlowMDMConfig;

const std::string kFix = std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference";

FlowMDM fixture_model() {
  auto m = anim::diffusion::load_fixture_model(kFix);
  EXPECT_TRUE(m.ok()) << m.message();
  return *m;
}

torch::Tensor npy(const std::string& rel) {
  auto a = anim::npy::read(kFix + "/" + rel);
  EXPECT_TRUE(a.ok()) << a.message();
  auto v = a->to_float();
  return torch::from_blob(v.data(), a->shape, torch::kFloat).clone();
}

// A few-thousand-parameter model with rotary on half of each 16-wide head (12 features, text 8).
FlowMDMConfig small_config(int64_t layers, int64_t horizon) {
  FlowMDMConfig cfg;
  cfg.input_feats = 12;
  cfg.latent_dim = 32;
  cfg.num_layers = layers;
  cfg.heads = 2;
  cfg.dim_head = 16;
  cfg.rotary_dim = 8;
  cfg.ff_size = 64;
  cfg.clip_dim = 8;
  cfg.rpe_horizon = horizon;
  return cfg;
}

class FlowMDMTest : public ::testing::Test {
 protected:
  void SetUp() override { at::set_num_threads(1); }
};

TEST_F(FlowMDMTest, ReferenceSizeHasReferenceNamesShapesAndCount) {
  FlowMDMConfig c;  // defaults = reference HumanML3D sizes
  c.clip_dim = 512;
  FlowMDM m(c);
  // Reference state dict: 132 entries, minus the two fixed timestep tables we recompute.
  std::map<std::string, std::vector<int64_t>> got;
  for (const auto& p : m->named_parameters()) got[p.key()] = p.value().sizes().vec();
  for (const auto& b : m->named_buffers()) got[b.key()] = b.value().sizes().vec();
  EXPECT_EQ(got.size(), 130u);
  EXPECT_EQ(m->num_parameters(), 18394376);  // measured from the reference module (spec 1.1)
  const std::vector<std::pair<std::string, std::vector<int64_t>>> expect = {
      {"embed_timestep.time_embed.0.weight", {512, 512}},
      {"embed_timestep.time_embed.2.bias", {512}},
      {"embed_text.weight", {512, 512}},
      {"input_process.poseEmbedding.weight", {512, 263}},
      {"seqTransEncoder.pos_emb.absolute.scale", {1}},
      {"seqTransEncoder.project_in.weight", {512, 512}},
      {"seqTransEncoder.attn_layers.layers.0.0.0.weight", {512}},
      {"seqTransEncoder.attn_layers.layers.14.1.custom_query_fn.weight", {512, 1024}},
      {"seqTransEncoder.attn_layers.layers.14.1.to_q.weight", {256, 512}},
      {"seqTransEncoder.attn_layers.layers.14.1.to_out.weight", {512, 256}},
      {"seqTransEncoder.attn_layers.layers.15.1.ff.0.0.weight", {1024, 512}},
      {"seqTransEncoder.attn_layers.layers.15.1.ff.3.bias", {512}},
      {"seqTransEncoder.attn_layers.rotary_pos_emb.relative.inv_freq", {16}},
      {"seqTransEncoder.attn_layers.final_norm.bias", {512}},
      {"seqTransEncoder.project_out.weight", {512, 512}},
      {"output_process.poseFinal.weight", {263, 512}},
  };
  for (const auto& [name, shape] : expect) {
    ASSERT_TRUE(got.count(name)) << name;
    EXPECT_EQ(got[name], shape) << name;
  }
  EXPECT_FALSE(got.count("seqTransEncoder.attn_layers.layers.0.1.to_q.bias"));
  EXPECT_NEAR(m->named_parameters()["seqTransEncoder.pos_emb.absolute.scale"].item<double>(),
              std::pow(512.0, -0.5), 1e-7);
}

TEST_F(FlowMDMTest, CompositionConditionsMatchFixtureInputs) {
  auto emb = npy("cases/ape/text_embeddings.npy").reshape({3, -1});
  auto c = anim::model::make_composition_conditions({9, 13, 11}, emb);
  EXPECT_TRUE(
      torch::equal(c.conditions_mask.to(torch::kFloat), npy("cases/ape/conditions_mask.npy")));
  EXPECT_TRUE(torch::equal(c.pos_pe_abs, npy("cases/ape/pos_pe_abs.npy")));
  EXPECT_TRUE(torch::equal(c.pe_bias, npy("cases/ape/pe_bias.npy")));
  EXPECT_TRUE(torch::equal(c.mask.to(torch::kFloat), npy("cases/ape/mask.npy")));
  EXPECT_TRUE(torch::equal(c.text_embeddings, npy("cases/ape/text_embeddings.npy")));
}

TEST_F(FlowMDMTest, WindowConditionsGeneraliseCompositionConditions) {
  auto emb = torch::randn({3, 32});
  auto a = anim::model::make_composition_conditions({4, 3, 2}, emb);
  std::vector<int64_t> seg = {0, 0, 0, 0, 1, 1, 1, 2, 2};
  std::vector<float> pos = {0, 1, 2, 3, 0, 1, 2, 0, 1};
  auto b = anim::model::make_window_conditions(seg, pos, emb);
  EXPECT_TRUE(torch::equal(a.conditions_mask, b.conditions_mask));
  EXPECT_TRUE(torch::equal(a.pos_pe_abs, b.pos_pe_abs));
  EXPECT_TRUE(torch::equal(a.pe_bias, b.pe_bias));
  EXPECT_TRUE(torch::equal(a.text_embeddings, b.text_embeddings));
  // A window starting inside segment 0 (position 57) with an uncovered frame (-1).
  auto w = anim::model::make_window_conditions({0, 0, -1}, {57, 58, 0}, emb);
  EXPECT_EQ(w.pos_pe_abs[0][0].item<float>(), 57.f);
  EXPECT_FALSE(w.conditions_mask.index({torch::indexing::Slice(), 2, 0}).any().item<bool>());
  EXPECT_THROW(anim::model::make_window_conditions({3}, {0}, emb), c10::Error);
}

// Receptive field: with L attention blocks and window H, frame i only sees |i-j| <= L*H.
TEST_F(FlowMDMTest, WindowLimitsReceptiveField) {
  auto m = fixture_model();
  torch::NoGradGuard ng;
  const int64_t T = 40, H = m->config().rpe_horizon, L = m->config().num_layers;
  auto emb = torch::randn({1, m->config().clip_dim});
  auto c = anim::model::make_composition_conditions({T}, emb);
  auto x = torch::randn({1, T, m->config().input_feats});
  auto x2 = x.clone();
  x2.index_put_({0, 0}, x2.index({0, 0}) + 5.0);
  for (float w : {0.f, 1.f}) {
    auto t = torch::full({1}, 300, torch::kLong);
    auto a = m->forward(x, t, c, torch::full({1}, w));
    auto b = m->forward(x2, t, c, torch::full({1}, w));
    auto d = (a - b).abs().amax({0, 2});  // per frame
    EXPECT_GT(d[L * H].item<float>(), 0.f) << "mode " << w;
    EXPECT_EQ(d.narrow(0, L * H + 1, T - L * H - 1).max().item<float>(), 0.f) << "mode " << w;
  }
}

// APE elements attend only within their own segment: perturbing segment 0 leaves segment 1
// unchanged in APE, not in RPE.
TEST_F(FlowMDMTest, ApeStaysInsideSegmentRpeCrosses) {
  auto m = fixture_model();
  torch::NoGradGuard ng;
  auto emb = torch::randn({2, m->config().clip_dim});
  auto c = anim::model::make_composition_conditions({10, 10}, emb);
  auto x = torch::randn({1, 20, m->config().input_feats});
  auto x2 = x.clone();
  x2.index_put_({0, 9}, x2.index({0, 9}) + 3.0);
  auto t = torch::full({1}, 950, torch::kLong);
  auto seg1 = [&](const torch::Tensor& xx, float w) {
    return m->forward(xx, t, c, torch::full({1}, w)).narrow(1, 10, 10);
  };
  EXPECT_TRUE(torch::equal(seg1(x, 0.f), seg1(x2, 0.f)));
  EXPECT_GT((seg1(x, 1.f) - seg1(x2, 1.f)).abs().max().item<float>(), 1e-4);
}

TEST_F(FlowMDMTest, PaddedFramesDoNotLeakIntoValidFrames) {
  auto m = fixture_model();
  torch::NoGradGuard ng;
  const int64_t T = 20, F = m->config().input_feats;
  auto emb = torch::randn({1, 2, m->config().clip_dim});
  Conditions c;
  c.text_embeddings = emb;
  c.conditions_mask = torch::zeros({1, T, 2}, torch::kBool);
  c.conditions_mask.index_put_({0, torch::indexing::Slice(0, 14), 1}, true);
  c.conditions_mask.index_put_({0, torch::indexing::Slice(), 0}, true);
  c.mask = torch::ones({2, T}, torch::kBool);
  c.mask.index_put_({1, torch::indexing::Slice(14, T)}, false);
  auto x = torch::randn({2, T, F});
  auto x2 = x.clone();
  x2.index_put_({1, torch::indexing::Slice(14, T)}, 100.0);
  auto t = torch::tensor({400, 400}, torch::kLong);
  for (float w : {0.f, 1.f}) {
    auto rw = torch::full({2}, w);
    auto a = m->forward(x, t, c, rw).index({1, torch::indexing::Slice(0, 14)});
    auto b = m->forward(x2, t, c, rw).index({1, torch::indexing::Slice(0, 14)});
    EXPECT_TRUE(torch::allclose(a, b, 0, 0)) << "mode " << w;
    EXPECT_TRUE(torch::isfinite(m->forward(x2, t, c, rw)).all().item<bool>());
  }
}

TEST_F(FlowMDMTest, CondDropEqualsUncondAndNullTokenIsBias) {
  auto m = fixture_model();
  torch::NoGradGuard ng;
  auto emb = torch::randn({2, m->config().clip_dim});
  auto c = anim::model::make_composition_conditions({8, 8}, emb);
  auto x = torch::randn({1, 16, m->config().input_feats});
  auto t = torch::full({1}, 100, torch::kLong);
  auto w = torch::ones({1});
  anim::model::Trace tr;
  auto u = m->forward(x, t, c, w, true, &tr);
  auto c2 = c;
  c2.cond_drop = torch::ones({2, 1}, torch::kBool);
  auto d = m->forward(x, t, c2, w);
  EXPECT_TRUE(torch::equal(u, d));
  auto full = m->forward(x, t, c, w);
  EXPECT_GT((full - u).abs().max().item<float>(), 1e-4);
  // Null token = embed_text.bias on every frame: c - time_emb is the bias.
  auto bias = m->named_parameters()["embed_text.bias"];
  auto tok = tr.cond_tokens[0] - tr.time_emb[0].unsqueeze(0);
  EXPECT_TRUE(torch::allclose(tok, bias.unsqueeze(0).expand_as(tok), 1e-5, 1e-6));
  // Dropping only segment 1 changes only... at least the output, and differs from full uncond.
  auto c3 = c;
  c3.cond_drop = torch::tensor({false, true}).reshape({2, 1});
  auto p = m->forward(x, t, c3, w);
  EXPECT_GT((p - u).abs().max().item<float>(), 1e-5);
  EXPECT_GT((p - full).abs().max().item<float>(), 1e-5);
}

TEST_F(FlowMDMTest, TrainingModeIsStochasticAndDifferentiable) {
  FlowMDMConfig cfg;
  cfg.input_feats = 12;
  cfg.latent_dim = 32;
  cfg.num_layers = 2;
  cfg.heads = 2;
  cfg.dim_head = 32;
  cfg.ff_size = 64;
  cfg.clip_dim = 8;
  cfg.rpe_horizon = 4;
  cfg.layer_dropout = 0.5;
  torch::manual_seed(7);
  FlowMDM m(cfg);
  auto emb = torch::randn({1, 8});
  auto c = anim::model::make_composition_conditions({10}, emb);
  auto x = torch::randn({1, 10, 12});
  auto t = torch::full({1}, 10, torch::kLong);
  m->eval();
  auto e1 = m->forward(x, t, c, torch::zeros({1}));
  auto e2 = m->forward(x, t, c, torch::zeros({1}));
  EXPECT_TRUE(torch::equal(e1, e2));
  m->train();
  bool differs = false;
  for (int i = 0; i < 5 && !differs; ++i)
    differs = !torch::equal(m->forward(x, t, c, torch::zeros({1})), e1);
  EXPECT_TRUE(differs);
  // Gradients reach the PCCAT linears (registered as custom_query_fn) and the APE scale.
  cfg.layer_dropout = 0;
  cfg.dropout = 0;
  FlowMDM m2(cfg);
  m2->train();
  auto loss = m2->forward(x, t, c, torch::zeros({1})).pow(2).mean();
  loss.backward();
  auto params = m2->named_parameters();
  for (const char* n : {"seqTransEncoder.attn_layers.layers.0.1.custom_query_fn.weight",
                        "seqTransEncoder.pos_emb.absolute.scale", "embed_text.weight",
                        "embed_timestep.time_embed.0.weight"}) {
    ASSERT_TRUE(params[n].grad().defined()) << n;
    EXPECT_GT(params[n].grad().abs().sum().item<float>(), 0.f) << n;
  }
}

// Four segments (30, 7, 54, 40 = 131 frames) in a batch of two, element 1 padded after
// frame 100: the banded-attention tests' input.
static Conditions padded_pair_conditions() {
  const int64_t T = 131;
  auto one = anim::model::make_composition_conditions({30, 7, 54, 40}, torch::randn({4, 8}));
  Conditions c;
  c.text_embeddings = torch::cat({one.text_embeddings, one.text_embeddings}, 1);
  c.conditions_mask = torch::cat({one.conditions_mask, one.conditions_mask}, 2);
  c.pos_pe_abs = torch::cat({one.pos_pe_abs, one.pos_pe_abs}, 0);
  c.pe_bias = one.pe_bias;
  c.mask = torch::ones({2, T}, torch::kBool);
  c.mask.index_put_({1, torch::indexing::Slice(100, T)}, false);
  return c;
}

// Banded attention (long compositions) must give the dense masked attention's result: same
// window, same segment bias, same padding, for APE and RPE elements in one batch.
TEST_F(FlowMDMTest, BandedAttentionEqualsDense) {
  FlowMDMConfig cfg = small_config(2, 6);
  torch::manual_seed(3);
  FlowMDM m(cfg);
  m->eval();
  torch::NoGradGuard ng;
  const int64_t T = 131;                    // not a multiple of any block size below
  Conditions c = padded_pair_conditions();  // B = 2: element 1 padded after frame 100
  auto x = torch::randn({2, T, 12});
  auto t = torch::tensor({700, 80}, torch::kLong);
  for (auto rw : {torch::tensor({0.f, 1.f}), torch::tensor({1.f, 0.f})}) {
    m->set_attention_block(0);
    auto dense = m->forward(x, t, c, rw);
    for (int64_t block : {-1, 5, 13, 40}) {
      m->set_attention_block(block);
      auto banded = m->forward(x, t, c, rw);
      auto err = (banded - dense).abs().max().item<float>();
      EXPECT_LT(err, 1e-5f) << "block " << block;
    }
  }
  // And the band does change the work: a one-frame perturbation still stops at L*H frames.
  m->set_attention_block(5);
  auto x2 = x.clone();
  x2.index_put_({0, 0}, x2.index({0, 0}) + 5.0);
  auto d = (m->forward(x, t, c, torch::ones({2})) - m->forward(x2, t, c, torch::ones({2})))
               .abs()
               .amax({2})[0];
  EXPECT_GT(d[2 * 6].item<float>(), 0.f);
  EXPECT_EQ(d.narrow(0, 2 * 6 + 1, T - 2 * 6 - 1).max().item<float>(), 0.f);
}

// With a boundary zone the bands follow each query's own window (narrow runs see only their
// W): still the dense result, with padding, in both PE modes.
TEST_F(FlowMDMTest, BandedBoundaryZoneEqualsDense) {
  FlowMDMConfig cfg = small_config(2, 9);
  torch::manual_seed(4);
  FlowMDM m(cfg);
  m->eval();
  torch::NoGradGuard ng;
  const int64_t T = 131;
  Conditions c = padded_pair_conditions();
  c.attention_window = 2;
  c.boundary_zone = 4;
  auto x = torch::randn({2, T, 12});
  auto t = torch::tensor({700, 80}, torch::kLong);
  for (auto rw : {torch::tensor({0.f, 1.f}), torch::tensor({1.f, 1.f})}) {
    m->set_attention_block(0);
    auto dense = m->forward(x, t, c, rw);
    for (int64_t block : {-1, 3, 16}) {
      m->set_attention_block(block);
      auto banded = m->forward(x, t, c, rw);
      EXPECT_LT((banded - dense).abs().max().item<float>(), 1e-5f) << "block " << block;
    }
    // The zone is in effect: without it the result differs.
    auto no_zone = c;
    no_zone.boundary_zone = 0;
    EXPECT_GT((m->forward(x, t, no_zone, rw) - dense).abs().max().item<float>(), 1e-4f);
  }
}

// A narrowed attention window is the same computation as a model trained with that horizon:
// same weights, rpe_horizon = W, in both PE modes, banded and dense.
TEST_F(FlowMDMTest, NarrowedWindowEqualsModelWithThatHorizon) {
  FlowMDMConfig cfg = small_config(2, 20);
  torch::manual_seed(5);
  FlowMDM wide(cfg);
  auto narrow_cfg = cfg;
  narrow_cfg.rpe_horizon = 4;
  FlowMDM narrow(narrow_cfg);
  {
    torch::NoGradGuard ng;
    auto src = wide->named_parameters();
    for (auto& p : narrow->named_parameters()) p.value().copy_(src[p.key()]);
  }
  wide->eval();
  narrow->eval();
  torch::NoGradGuard ng;
  const int64_t T = 90;
  auto c = anim::model::make_composition_conditions({40, 50}, torch::randn({2, 8}));
  auto x = torch::randn({1, T, 12});
  auto t = torch::full({1}, 600, torch::kLong);
  for (float w : {0.f, 1.f}) {
    for (int64_t block : {0, -1}) {
      wide->set_attention_block(block);
      narrow->set_attention_block(block);
      auto cw = c;
      cw.attention_window = 4;
      auto a = wide->forward(x, t, cw, torch::full({1}, w));
      auto b = narrow->forward(x, t, c, torch::full({1}, w));
      EXPECT_LT((a - b).abs().max().item<float>(), 1e-5f) << "mode " << w << " block " << block;
      // And it is a real change: the full window gives another result.
      auto full = wide->forward(x, t, c, torch::full({1}, w));
      EXPECT_GT((a - full).abs().max().item<float>(), 1e-3f) << "mode " << w;
      // A window >= H is the full window.
      cw.attention_window = 20;
      EXPECT_TRUE(torch::equal(wide->forward(x, t, cw, torch::full({1}, w)), full));
    }
  }
}

// The boundary zone: queries within Z of a segment boundary see the full H, the others only W.
// One layer, so a perturbed key reaches exactly the queries that can see it.
TEST_F(FlowMDMTest, BoundaryZoneKeepsFullWindowOnlyNearBoundaries) {
  FlowMDMConfig cfg = small_config(1, 30);
  torch::manual_seed(6);
  FlowMDM m(cfg);
  m->eval();
  torch::NoGradGuard ng;
  const int64_t T = 120, W = 5, Z = 8;
  auto c = anim::model::make_composition_conditions({60, 60}, torch::randn({2, 8}));
  c.attention_window = W;
  c.boundary_zone = Z;
  auto x = torch::randn({1, T, 12});
  auto x2 = x.clone();
  const int64_t k = 80;  // perturbed key, inside the second segment
  x2.index_put_({0, k}, x2.index({0, k}) + 4.0);
  auto t = torch::full({1}, 500, torch::kLong);
  auto d = (m->forward(x, t, c, torch::ones({1})) - m->forward(x2, t, c, torch::ones({1})))
               .abs()
               .amax({0, 2});
  for (int64_t q = 0; q < T; ++q) {
    const bool in_zone = q >= 60 - Z && q < 60 + Z;
    const bool sees = std::abs(q - k) <= (in_zone ? cfg.rpe_horizon : W);
    if (sees)
      EXPECT_GT(d[q].item<float>(), 0.f) << "query " << q;
    else
      EXPECT_EQ(d[q].item<float>(), 0.f) << "query " << q;
  }
  // Without a narrowed window the zone changes nothing.
  auto cf = c;
  cf.attention_window = 0;
  auto plain = anim::model::make_composition_conditions({60, 60}, c.text_embeddings.squeeze(1));
  EXPECT_TRUE(torch::equal(m->forward(x, t, cf, torch::ones({1})),
                           m->forward(x, t, plain, torch::ones({1}))));
}

// Condition mixing at boundaries: the 2k frames after a boundary ramp linearly from the old
// text to the new one, weights sum to 1 on every frame, frames before a boundary keep their
// own text (a stream has committed them), a short middle segment caps its ramp at its own
// length, and k = 0 is the reference's hard switch.
TEST_F(FlowMDMTest, BlendSegmentBoundariesRampsAndCaps) {
  const std::vector<int64_t> lengths{20, 6, 30};
  auto emb = torch::randn({3, 8});
  auto hard = anim::model::make_composition_conditions(lengths, emb);
  auto same = hard;
  anim::model::blend_segment_boundaries(same, lengths, 0);
  EXPECT_TRUE(torch::equal(same.conditions_mask, hard.conditions_mask));

  auto c = hard;
  anim::model::blend_segment_boundaries(c, lengths, 4);
  ASSERT_EQ(c.conditions_mask.scalar_type(), torch::kFloat);
  auto m = c.conditions_mask.select(2, 0);  // [S,T]
  EXPECT_TRUE(torch::allclose(m.sum(0), torch::ones({56}), 0, 1e-6));
  EXPECT_FLOAT_EQ(m[0][19].item<float>(), 1.f);  // before the boundary: untouched
  // Boundary 20, next segment only 6 frames: a 6-frame ramp 20..25.
  EXPECT_FLOAT_EQ(m[1][20].item<float>(), 1.f / 7.f);
  EXPECT_FLOAT_EQ(m[0][20].item<float>(), 6.f / 7.f);
  EXPECT_FLOAT_EQ(m[1][25].item<float>(), 6.f / 7.f);
  for (int64_t t = 20; t < 25; ++t)
    EXPECT_LT(m[1][t].item<float>(), m[1][t + 1].item<float>()) << t;
  // Boundary 26 into the last segment: the full 8 frames 26..33, then segment 2 alone.
  EXPECT_FLOAT_EQ(m[1][26].item<float>(), 8.f / 9.f);
  EXPECT_FLOAT_EQ(m[2][33].item<float>(), 8.f / 9.f);
  EXPECT_FLOAT_EQ(m[2][34].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(m[0][26].item<float>(), 0.f);
  // A first segment is not capped by its own length (a streaming window may cut it).
  auto w = anim::model::make_composition_conditions({2, 40}, torch::randn({2, 8}));
  anim::model::blend_segment_boundaries(w, {2, 40}, 4);
  EXPECT_FLOAT_EQ(w.conditions_mask[0][1][0].item<float>(), 1.f);
  EXPECT_FLOAT_EQ(w.conditions_mask[1][2][0].item<float>(), 1.f / 9.f);
  EXPECT_FLOAT_EQ(w.conditions_mask[1][10][0].item<float>(), 1.f);
}

TEST_F(FlowMDMTest, BpeRule) {
  EXPECT_TRUE(anim::model::bpe_use_ape(876, 125));
  EXPECT_FALSE(anim::model::bpe_use_ape(875, 125));
  EXPECT_TRUE(anim::model::bpe_use_ape(0, -1));
  EXPECT_FALSE(anim::model::bpe_use_ape(999, 0));
}

TEST_F(FlowMDMTest, ConfigTomlRoundTripAndErrors) {
  FlowMDMConfig c;
  c.latent_dim = 256;
  c.num_layers = 4;
  c.dropout = 0.2;
  auto back = anim::model::config_from_toml(anim::model::to_toml(c), "x.toml");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->latent_dim, 256);
  EXPECT_EQ(back->num_layers, 4);
  EXPECT_DOUBLE_EQ(back->dropout, 0.2);
  EXPECT_EQ(c.ff_inner(), 1024);  // round(1024/256)=4 -> 4*256

  auto tbl = toml::parse(std::string_view("latent_dim = 128\nlatnet_dim = 3\n"),
                         std::string_view("cfg.toml"));
  auto bad = anim::model::config_from_toml(tbl, "cfg.toml [model]");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("latnet_dim"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("line 2"), std::string::npos) << bad.message();

  auto tbl2 = toml::parse(std::string_view("heads = \"four\"\n"), std::string_view("cfg.toml"));
  auto bad2 = anim::model::config_from_toml(tbl2, "cfg.toml");
  ASSERT_FALSE(bad2.ok());
  EXPECT_NE(bad2.message().find("heads"), std::string::npos);

  auto tbl3 = toml::parse(std::string_view("latent_dim = 127\n"), std::string_view("cfg.toml"));
  EXPECT_FALSE(anim::model::config_from_toml(tbl3, "cfg.toml").ok());
}

// --device: torch::Device's syntax, only cpu and cuda, and a CUDA device only where this
// LibTorch can use one; every refusal is a Status naming the cause, never an exception.
TEST(Device, ParseAcceptsCpuAndRefusesMalformedStrings) {
  auto cpu = anim::model::parse_device("cpu");
  ASSERT_TRUE(cpu.ok()) << cpu.message();
  EXPECT_TRUE(cpu->is_cpu());
  EXPECT_EQ(anim::model::device_name(*cpu), "cpu");
  for (const char* bad : {"", "gpu", "cuda:", "cuda:x", "cuda:-1", "cpu:1", "CUDA", " cpu"}) {
    auto d = anim::model::parse_device(bad);
    ASSERT_FALSE(d.ok()) << "'" << bad << "' accepted";
    EXPECT_NE(d.message().find("not a device"), std::string::npos) << d.message();
  }
  auto meta = anim::model::parse_device("meta");
  ASSERT_FALSE(meta.ok());
  EXPECT_NE(meta.message().find("only cpu and cuda"), std::string::npos) << meta.message();
}

TEST(Device, CudaIsRefusedOnALibTorchWithoutIt) {
  if (torch::cuda::is_available())
    GTEST_SKIP() << "CUDA is usable in this build; Device.ModelAndTablesMoveToCuda checks it";
  for (const char* s : {"cuda", "cuda:0", "cuda:1"}) {
    auto d = anim::model::parse_device(s);
    ASSERT_FALSE(d.ok()) << s;
    EXPECT_NE(d.message().find(s), std::string::npos) << d.message();
    if (!at::hasCUDA()) {
      EXPECT_NE(d.message().find("built without CUDA"), std::string::npos) << d.message();
      EXPECT_NE(d.message().find("CPU-only"), std::string::npos) << d.message();
      EXPECT_NE(d.message().find("--device cpu"), std::string::npos) << d.message();
    }
  }
  EXPECT_FALSE(anim::model::check_device(torch::Device(torch::kCUDA)).is_ok());
}

// Only on a CUDA build with a GPU: parameters, the v-prediction tables and the output of a
// forward from CPU inputs are on the GPU, and agree with the CPU's to float tolerance.
TEST(Device, ModelAndTablesMoveToCuda) {
  if (!torch::cuda::is_available())
    GTEST_SKIP() << "no CUDA in this LibTorch (Debian's is CPU-only): the CUDA path is untested";
  FlowMDMConfig cfg = small_config(1, 6);
  cfg.prediction = "v";
  torch::manual_seed(5);
  FlowMDM cpu(cfg), gpu(cfg);
  {
    torch::NoGradGuard ng;
    auto src = cpu->parameters();
    auto dst = gpu->parameters();
    for (size_t i = 0; i < src.size(); ++i) dst[i].copy_(src[i]);
  }
  gpu->to(*anim::model::parse_device("cuda"));
  EXPECT_TRUE(gpu->device().is_cuda());
  for (const auto& p : gpu->parameters()) EXPECT_TRUE(p.device().is_cuda());
  cpu->eval();
  gpu->eval();
  torch::NoGradGuard ng;
  auto c = anim::model::make_composition_conditions({10, 8}, torch::randn({2, 8}));
  auto x = torch::randn({1, 18, 12});
  auto t = torch::full({1}, 300, torch::kLong);
  auto out = gpu->forward(x, t, c, torch::zeros({1}));
  EXPECT_TRUE(out.device().is_cuda());
  EXPECT_TRUE(torch::allclose(out.cpu(), cpu->forward(x, t, c, torch::zeros({1})), 1e-4, 1e-4));
}

// An explicit CPU device is the default path bit for bit: eval (dense, banded, boundary zone,
// a skip-term parameterisation) and training mode (dropout, stochastic depth) from one seed.
TEST(Device, ExplicitCpuForwardIsBitIdentical) {
  FlowMDMConfig cfg = small_config(2, 9);
  cfg.prediction = "v";
  cfg.dropout = 0.2;
  cfg.layer_dropout = 0.3;
  torch::manual_seed(8);
  FlowMDM a(cfg);
  torch::manual_seed(8);
  FlowMDM b(cfg);
  auto dev = anim::model::parse_device("cpu");
  ASSERT_TRUE(dev.ok()) << dev.message();
  b->to(*dev);
  EXPECT_TRUE(b->device().is_cpu());
  Conditions c = padded_pair_conditions();
  c.attention_window = 2;
  c.boundary_zone = 4;
  auto x = torch::randn({2, 131, 12});
  auto t = torch::tensor({700, 80}, torch::kLong);
  auto rw = torch::tensor({0.f, 1.f});
  a->eval();
  b->eval();
  for (int64_t block : {0, -1, 16}) {
    a->set_attention_block(block);
    b->set_attention_block(block);
    torch::NoGradGuard ng;
    EXPECT_TRUE(torch::equal(a->forward(x, t, c, rw), b->forward(x, t, c, rw))) << block;
  }
  a->train();
  b->train();
  torch::manual_seed(21);
  auto ta = a->forward(x, t, c, rw);
  torch::manual_seed(21);
  auto tb = b->forward(x, t, c, rw);
  EXPECT_TRUE(torch::equal(ta, tb));
}

}  // namespace
