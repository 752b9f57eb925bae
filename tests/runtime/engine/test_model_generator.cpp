// The default model behind the stream's WindowGenerator, with the jump guard: the context rows
// stay bit-identical, the guard lowers the largest joint step of the new frames, and the
// features handed back (the next window's context) describe the joints that are published.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "retarget/skeleton/features.hpp"
#include "runtime/engine/model_generator.hpp"
#include "runtime/generate/bundle.hpp"

namespace anim {
namespace {

constexpr int kContext = 30;
constexpr int kTotal = 90;

std::string bundle_dir() { return std::string(ANIM_SOURCE_DIR) + "/models/default"; }

stream::WindowRequest walk_window(int context, std::vector<float> known) {
  stream::WindowRequest r;
  r.context_frames = context;
  r.total_frames = kTotal;
  r.known = std::move(known);
  r.segments = {{"walk", 0, kTotal, 0}};
  r.frame_segment.assign(kTotal, 0);
  r.steps = 5;
  r.seed = 7;
  return r;
}

double max_step(const std::vector<float>& joints, int J, int from) {
  double m = 0;
  for (int k = from; k + 1 < kTotal; ++k)
    for (int j = 0; j < J; ++j) {
      const float* a = joints.data() + (k * J + j) * 3;
      const float* b = a + J * 3;
      m = std::max(m, std::hypot(double{b[0]} - a[0], double{b[1]} - a[1], double{b[2]} - a[2]));
    }
  return m;
}

class ModelGeneratorGuard : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!engine::model_generator_available()) GTEST_SKIP() << "built without LibTorch";
    if (!std::filesystem::exists(bundle_dir() + "/bundle.toml"))
      GTEST_SKIP() << "no default model in " << bundle_dir();
  }
  std::unique_ptr<stream::WindowGenerator> make(double guard) {
    engine::ModelParams p;
    p.bundle = bundle_dir();
    p.jump_guard_speed = guard;
    auto g = engine::make_model_generator(p);
    EXPECT_TRUE(g.ok()) << g.message();
    return g ? std::move(*g) : nullptr;
  }
};

TEST_F(ModelGeneratorGuard, ContextStaysAndStepsShrink) {
  auto plain = make(0.0);
  ASSERT_TRUE(plain);
  const int F = plain->feature_dim();
  const int J = static_cast<int>(plain->skeleton().joint_names.size());
  // A first window without context supplies a real context for the second.
  stream::WindowResult first;
  ASSERT_TRUE(plain->generate(walk_window(0, {}), first).is_ok());
  std::vector<float> known(first.features.begin(), first.features.begin() + kContext * F);

  stream::WindowResult off, on;
  ASSERT_TRUE(plain->generate(walk_window(kContext, known), off).is_ok());
  // 2 m/s is below a walking foot's swing, so the guard has work in every window.
  const double limit = 2.0;
  auto guarded = make(limit);
  ASSERT_TRUE(guarded);
  ASSERT_TRUE(guarded->generate(walk_window(kContext, known), on).is_ok());

  for (size_t i = 0; i < known.size(); ++i) {
    ASSERT_EQ(off.features[i], known[i]) << i;
    ASSERT_EQ(on.features[i], known[i]) << i;
  }
  // The stream fits the new window to the published frames through these: they must not move.
  for (size_t i = 0; i < static_cast<size_t>(kContext * J * 3); ++i)
    ASSERT_EQ(on.joints[i], off.joints[i]) << i;
  const double step_off = max_step(off.joints, J, kContext - 1);
  const double step_on = max_step(on.joints, J, kContext - 1);
  ASSERT_GT(step_off, limit / 30.0) << "the unguarded window has nothing to spread";
  EXPECT_LT(step_on, step_off);
  EXPECT_NE(on.features, off.features);

  // What the next window will take as context is what was published.
  auto b = generate::load_bundle(bundle_dir());
  ASSERT_TRUE(b.ok()) << b.message();
  std::vector<float> denorm = on.features;
  skeleton::denormalize(denorm, (*b)->mean, (*b)->std);
  auto pos = skeleton::recover_positions((*b)->layout, denorm.data(), kTotal);
  ASSERT_TRUE(pos.ok()) << pos.message();
  ASSERT_EQ(pos->size(), on.joints.size());
  double err = 0;
  for (size_t i = 0; i < pos->size(); ++i)
    err = std::max(err, double{std::abs((*pos)[i] - on.joints[i])});
  EXPECT_LT(err, 1e-3);
}

}  // namespace
}  // namespace anim
