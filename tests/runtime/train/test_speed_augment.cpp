// Training speed augmentation (CropSampler::set_speed_augment): refused without what it needs,
// off by default without touching the RNG, and on real clips it retimes exactly the chosen
// contents within the configured speeds.
#include <gtest/gtest.h>

#include "runtime/data/dataset.hpp"
#include "runtime/skeleton/retime.hpp"
#include "test_train_helpers.hpp"
#include "tests/support/dataset_cache.hpp"

using namespace anim::train;

TEST(SpeedAugment, RefusedWithoutLayoutOrOutOfRange) {
  anim::train::testing::OneClip one(80, 12);
  CropSampler s(one.set, 30, 60);
  auto st = s.set_speed_augment({0.5, 1.5, {}});
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("layout"), std::string::npos) << st.message();
  EXPECT_FALSE(s.set_speed_augment({1.5, 1.5, {}}).is_ok());
  EXPECT_FALSE(s.set_speed_augment({0.0, 9.0, {}}).is_ok());
  EXPECT_TRUE(s.set_speed_augment({0.0, 1.0, {}}).is_ok());  // off needs nothing
}

TEST(SpeedAugment, OffLeavesBatchesAsBefore) {
  anim::train::testing::OneClip one(120, 12);
  CropSampler plain(one.set, 30, 60);
  CropSampler off(one.set, 30, 60);
  ASSERT_TRUE(off.set_speed_augment({0.0, 2.0, {"walk"}}).is_ok());
  std::mt19937_64 r1(7), r2(7);
  for (int i = 0; i < 5; ++i) {
    auto a = plain.next(4, r1), b = off.next(4, r2);
    EXPECT_TRUE(torch::equal(a.x0, b.x0));
    EXPECT_EQ(a.lengths, b.lengths);
    for (double v : b.speeds) EXPECT_EQ(v, 1.0);
  }
}

TEST(SpeedAugment, RetimesTheChosenContentsOfRealClips) {
  auto ds = anim::data::MotionDataset::load(anim::test::dataset_dir());
  if (!ds) GTEST_SKIP() << "no dataset cache at " << anim::test::dataset_dir();
  const ClipSet set = clips_from_dataset(*ds, "train");
  CropSampler s(set, 30, 200, 1.0);
  ASSERT_TRUE(s.set_speed_augment({1.0, 2.0, {"bow"}}).is_ok());
  std::mt19937_64 rng(11);
  const int64_t F = set.feature_dim;
  int bows = 0;
  for (int i = 0; i < 4; ++i) {
    auto b = s.next(64, rng);
    for (size_t e = 0; e < b.lengths.size(); ++e) {
      const auto& c = set.clips[b.clips[e]];
      const float* row = b.x0.data_ptr<float>() + static_cast<int64_t>(e) * b.x0.size(1) * F;
      const int64_t L = b.lengths[e];
      if (c.group != "bow") {
        EXPECT_EQ(b.speeds[e], 1.0) << c.group;
        EXPECT_EQ(0, std::memcmp(row, c.features + b.offsets[e] * F, sizeof(float) * L * F));
        continue;
      }
      ++bows;
      const double v = b.speeds[e];
      EXPECT_GT(v, 1.0);
      EXPECT_LE(v, 2.0);
      EXPECT_LE(L, anim::skeleton::retimed_length(c.length, v));
      // The row is the clip's stretch from the recorded offset, played at the recorded speed.
      const int64_t span = std::min<int64_t>(c.length, int64_t(std::ceil(double(L) * v)) + 1);
      std::vector<float> src(c.features + b.offsets[e] * F, c.features + (b.offsets[e] + span) * F);
      anim::skeleton::denormalize(src, set.mean, set.stdv);
      auto want = anim::skeleton::retime_features(*set.layout, src.data(), span, v, L);
      ASSERT_TRUE(want.ok()) << want.message();
      anim::skeleton::normalize(*want, set.mean, set.stdv);
      EXPECT_EQ(0, std::memcmp(row, want->data(), sizeof(float) * L * F));
      for (int64_t k = 0; k < L * F; ++k) ASSERT_TRUE(std::isfinite(row[k]));
    }
  }
  EXPECT_GT(bows, 3) << "content balance should draw bows";
}
