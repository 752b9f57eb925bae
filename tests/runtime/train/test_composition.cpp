// Two-segment training crops (CropSampler::set_composition, [train] composition_prob): refused
// without what they need, off by default without touching the RNG, the parts and the cross-fade
// exactly where the batch says, and conditions that give a one-segment row the single-text
// forward.
#include <gtest/gtest.h>

#include <cmath>

#include "runtime/train/session.hpp"
#include "test_train_helpers.hpp"

using namespace anim::train;

namespace {

// Two synthetic clips with different content labels.
struct TwoClips {
  std::vector<float> walk, wave;
  ClipSet set;
  TwoClips(int64_t frames, int64_t F)
      : walk(anim::train::testing::synthetic_features(0, frames, F)),
        wave(anim::train::testing::synthetic_features(5, frames, F)) {
    set.feature_dim = F;
    set.clips.push_back({"walk", walk.data(), frames, {"walk"}, "walk"});
    set.clips.push_back({"wave", wave.data(), frames, {"wave right hand"}, "wave"});
  }
  TwoClips(const TwoClips&) = delete;
  TwoClips& operator=(const TwoClips&) = delete;
};

}  // namespace

TEST(Composition, RefusedOutOfRangeOrWithOneLabel) {
  anim::train::testing::OneClip one(80, 12);
  CropSampler s(one.set, 30, 60);
  auto st = s.set_composition({0.5, 10, 15});
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("two content labels"), std::string::npos) << st.message();
  EXPECT_TRUE(s.set_composition({0.0, 10, 15}).is_ok());  // off needs nothing
  TwoClips two(80, 12);
  CropSampler t(two.set, 30, 60);
  EXPECT_FALSE(t.set_composition({1.5, 10, 15}).is_ok());
  EXPECT_FALSE(t.set_composition({0.5, -1, 15}).is_ok());
  EXPECT_FALSE(t.set_composition({0.5, 40, 15}).is_ok());  // a side shorter than half the blend
  EXPECT_TRUE(t.set_composition({0.5, 10, 15}).is_ok());
}

TEST(Composition, OffLeavesBatchesAsBefore) {
  TwoClips two(120, 12);
  CropSampler plain(two.set, 30, 60), off(two.set, 30, 60);
  ASSERT_TRUE(off.set_composition({0.0, 10, 15}).is_ok());
  std::mt19937_64 r1(7), r2(7);
  for (int i = 0; i < 5; ++i) {
    auto a = plain.next(4, r1), b = off.next(4, r2);
    EXPECT_TRUE(torch::equal(a.x0, b.x0));
    EXPECT_EQ(a.texts, b.texts);
    EXPECT_TRUE(b.splits.empty());
    EXPECT_FALSE(b.has_compositions());
  }
}

TEST(Composition, PartsAndCrossFadeWhereTheBatchSays) {
  const int64_t F = 12, blend = 10, h = blend / 2;
  TwoClips two(150, F);
  CropSampler s(two.set, 40, 120);
  ASSERT_TRUE(s.set_composition({1.0, blend, 15}).is_ok());
  std::mt19937_64 rng(3);
  int composed = 0;
  for (int round = 0; round < 10; ++round) {
    auto b = s.next(6, rng);
    ASSERT_EQ(b.splits.size(), 6u);
    ASSERT_TRUE(b.has_compositions());
    for (size_t e = 0; e < b.lengths.size(); ++e) {
      const int64_t L = b.lengths[e], split = b.splits[e];
      EXPECT_TRUE(b.mask[static_cast<int64_t>(e)].narrow(0, 0, L).all().item<bool>());
      if (split >= L) continue;
      ++composed;
      const auto& a = two.set.clips[b.clips[e]];
      const auto& k = two.set.clips[b.clips2[e]];
      EXPECT_NE(a.group, k.group);
      EXPECT_EQ(b.texts2[e], k.phrases[0]);
      EXPECT_GE(split, 15);
      EXPECT_LE(split, L - 15);
      auto row = b.x0[static_cast<int64_t>(e)];
      for (int64_t i = 0; i < L; ++i) {
        const float* got = row[i].data_ptr<float>();
        for (int64_t f = 0; f < F; ++f) {
          const float va = i < split + h ? a.features[(b.offsets[e] + i) * F + f] : 0.0f;
          const float vb =
              i >= split - h ? k.features[(b.offsets2[e] + i - (split - h)) * F + f] : 0.0f;
          float want = va;
          if (i >= split + h) {
            want = vb;
          } else if (i >= split - h) {
            const float w = (static_cast<float>(i - (split - h)) + 0.5f) / blend;
            want = (1.0f - w) * va + w * vb;
          }
          ASSERT_NEAR(got[f], want, 1e-6) << "row " << e << " frame " << i << " split " << split;
        }
      }
    }
  }
  EXPECT_GT(composed, 40);  // of 60: only crops shorter than two segments stay single
}

// A row whose split is its length is the single-text forward, and a split row's first frames
// do not see the second text under APE: changing it leaves them as they were.
TEST(Composition, ConditionsMatchTheSingleTextPath) {
  auto cfg = anim::train::testing::tiny_config();
  torch::manual_seed(1);
  anim::model::FlowMDM m(cfg.model);
  m->eval();
  const int64_t B = 2, T = 40;
  auto x = torch::randn({B, T, cfg.model.input_feats});
  auto t = torch::tensor({500, 20}, torch::kLong);
  auto e1 = torch::randn({B, cfg.model.clip_dim}), e2 = torch::randn({B, cfg.model.clip_dim});
  auto ape = torch::zeros({B});
  torch::NoGradGuard ng;
  anim::model::Conditions single;
  single.text_embeddings = e1;
  single.mask = torch::ones({B, T}, torch::kBool);
  auto want = m->forward(x, t, single, ape);
  auto c = two_segment_conditions(e1, e2, {T, T}, T, torch::Tensor());
  c.mask = single.mask;
  EXPECT_TRUE(torch::allclose(m->forward(x, t, c, ape), want, 1e-5, 1e-5));

  auto split = two_segment_conditions(e1, e2, {25, 25}, T, torch::Tensor());
  split.mask = single.mask;
  auto other = two_segment_conditions(e1, torch::randn({B, cfg.model.clip_dim}), {25, 25}, T,
                                      torch::Tensor());
  other.mask = single.mask;
  auto y1 = m->forward(x, t, split, ape), y2 = m->forward(x, t, other, ape);
  EXPECT_TRUE(torch::allclose(y1.narrow(1, 0, 25), y2.narrow(1, 0, 25), 1e-5, 1e-5));
  EXPECT_FALSE(torch::allclose(y1.narrow(1, 25, 15), y2.narrow(1, 25, 15), 1e-5, 1e-5));
}

TEST(Composition, TrainingStepsOnTwoSegmentCrops) {
  auto cfg = anim::train::testing::tiny_config();
  cfg.optim.composition_prob = 1.0;
  cfg.optim.min_crop = 40;
  TwoClips two(100, cfg.model.input_feats);
  TrainingSession s(cfg, anim::train::testing::tiny_vocabulary(), two.set, nullptr);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(std::isfinite(s.step().loss));
}
