// Retiming features (the training speed augmentation) on real Bandai clips: the retimed
// features decode to the original joint positions at the retimed instants, and a bow played
// faster is still the same bow.
#include <gtest/gtest.h>

#include <cmath>

#include "bandai_fixture.hpp"
#include "runtime/data/bandai.hpp"
#include "runtime/skeleton/retime.hpp"

namespace sk = anim::skeleton;

namespace {
constexpr int J = 21;

struct Clip {
  std::vector<float> features, joints;  // unnormalised [T, 251], decoded [T, 21, 3]
  int64_t frames = 0;
};

Clip load(const std::string& name) {
  Clip c;
  if (anim::test::bandai_sample_dir().empty()) return c;
  auto f = anim::data::bandai_clip_features(anim::test::bandai_sample_dir() + "/" + name + ".bvh",
                                            &c.frames, nullptr);
  if (!f.ok()) return c;
  c.features = std::move(f).value();
  auto p = sk::recover_positions(sk::bandai_layout(), c.features.data(), c.frames);
  if (p.ok()) c.joints = std::move(p).value();
  return c;
}

// Original joint positions linearly interpolated at input frame t.
float joint_at(const Clip& c, double t, int j, int a) {
  const auto i0 = static_cast<int64_t>(std::floor(t));
  const int64_t i1 = std::min(i0 + 1, c.frames - 1);
  const double w = t - static_cast<double>(i0);
  const auto at = [&](int64_t i) { return c.joints[static_cast<size_t>((i * J + j) * 3 + a)]; };
  return static_cast<float>((1 - w) * at(i0) + w * at(i1));
}

// Largest angle of hips->head from vertical (deg): how deep a bow goes.
double max_tilt(const std::vector<float>& p, int64_t frames) {
  double best = 0;
  for (int64_t k = 0; k < frames; ++k) {
    const float* h = &p[static_cast<size_t>(k * J * 3)];
    const float* head = &p[static_cast<size_t>((k * J + 4) * 3)];
    const double dx = head[0] - h[0], dy = head[1] - h[1], dz = head[2] - h[2];
    best = std::max(best, std::acos(dy / std::sqrt(dx * dx + dy * dy + dz * dz)) * 180 / M_PI);
  }
  return best;
}
}  // namespace

TEST(Retime, SpeedOneReproducesTheFeatures) {
  const Clip c = load("dataset-1_walk_normal_001");
  if (c.frames == 0) GTEST_SKIP() << "Bandai archive not available";
  const auto& L = sk::bandai_layout();
  const int64_t n = sk::retimed_length(c.frames, 1.0);
  EXPECT_EQ(n, c.frames - 1);
  auto r = sk::retime_features(L, c.features.data(), c.frames, 1.0, n);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r->size(), static_cast<size_t>(n * L.dim));
  double err = 0;
  for (size_t i = 0; i < r->size(); ++i)
    err = std::max(err, double(std::abs((*r)[i] - c.features[i])));
  EXPECT_LT(err, 1e-4) << "max feature difference";
}

TEST(Retime, FasterPlaybackFollowsTheOriginalPath) {
  const auto& L = sk::bandai_layout();
  for (const char* name : {"dataset-1_walk_normal_001", "dataset-1_bow_old_001"}) {
    const Clip c = load(name);
    if (c.frames == 0) GTEST_SKIP() << "Bandai archive not available";
    for (double speed : {1.5, 2.0}) {
      const int64_t n = sk::retimed_length(c.frames, speed);
      EXPECT_EQ(n, static_cast<int64_t>(std::floor(double(c.frames - 1) / speed)));
      auto r = sk::retime_features(L, c.features.data(), c.frames, speed, n);
      ASSERT_TRUE(r.ok()) << r.message();
      auto pos = sk::recover_positions(L, r->data(), n);
      ASSERT_TRUE(pos.ok()) << pos.message();
      double err = 0;
      for (int64_t k = 0; k < n; ++k)
        for (int j = 0; j < J; ++j)
          for (int a = 0; a < 3; ++a)
            err = std::max(err, double(std::abs((*pos)[static_cast<size_t>((k * J + j) * 3 + a)] -
                                                joint_at(c, speed * double(k), j, a))));
      EXPECT_LT(err, 1e-4) << name << " speed " << speed << ": max position error (m)";
      EXPECT_NEAR(max_tilt(*pos, n), max_tilt(c.joints, c.frames), 1.0) << name << " " << speed;
    }
  }
}

TEST(Retime, BadRequestsAreClearErrors) {
  const Clip c = load("dataset-1_bow_old_001");
  if (c.frames == 0) GTEST_SKIP() << "Bandai archive not available";
  const auto& L = sk::bandai_layout();
  const int64_t most = sk::retimed_length(c.frames, 2.0);
  auto too_long = sk::retime_features(L, c.features.data(), c.frames, 2.0, most + 1);
  ASSERT_FALSE(too_long.ok());
  EXPECT_NE(too_long.message().find("at most " + std::to_string(most)), std::string::npos)
      << too_long.message();
  EXPECT_FALSE(sk::retime_features(L, c.features.data(), c.frames, 0.0, 10).ok());
  EXPECT_FALSE(sk::retime_features(L, c.features.data(), c.frames, std::nan(""), 10).ok());
  EXPECT_EQ(sk::retimed_length(1, 1.0), 0);
}
