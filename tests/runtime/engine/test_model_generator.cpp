// The default model behind the stream's WindowGenerator, with the jump guard: the context rows
// stay bit-identical, the guard lowers the largest joint step of the new frames, and the
// features handed back (the next window's context) describe the joints that are published;
// what the guard did reaches the stream's status counters.
#include <gtest/gtest.h>
#include <torch/cuda.h>

#include <cmath>
#include <filesystem>

#include "runtime/engine/model_generator.hpp"
#include "runtime/generate/bundle.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/stream/align.hpp"
#include "runtime/stream/stream_core.hpp"
#include "tests/support/max_step.hpp"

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

class ModelGeneratorGuard : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!engine::model_generator_available()) GTEST_SKIP() << "built without LibTorch";
    if (!std::filesystem::exists(bundle_dir() + "/bundle.toml"))
      GTEST_SKIP() << "no default model in " << bundle_dir();
  }
  std::unique_ptr<stream::WindowGenerator> make(double guard, const std::string& decode = "") {
    engine::ModelParams p;
    p.bundle = bundle_dir();
    p.jump_guard_speed = guard;
    p.decode = decode;
    auto g = engine::make_model_generator(p);
    EXPECT_TRUE(g.ok()) << g.message();
    return g ? std::move(*g) : nullptr;
  }
};

TEST_F(ModelGeneratorGuard, ContextStaysAndStepsShrink) {
  // ric: the published joints are then exactly what the features decode to (checked last).
  auto plain = make(0.0, "ric");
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
  auto guarded = make(limit, "ric");
  ASSERT_TRUE(guarded);
  ASSERT_TRUE(guarded->generate(walk_window(kContext, known), on).is_ok());

  for (size_t i = 0; i < known.size(); ++i) {
    ASSERT_EQ(off.features[i], known[i]) << i;
    ASSERT_EQ(on.features[i], known[i]) << i;
  }
  // The stream fits the new window to the published frames through these: they must not move.
  for (size_t i = 0; i < static_cast<size_t>(kContext * J * 3); ++i)
    ASSERT_EQ(on.joints[i], off.joints[i]) << i;
  const double step_off = test::max_step(off.joints, kContext - 1, kTotal, J);
  const double step_on = test::max_step(on.joints, kContext - 1, kTotal, J);
  ASSERT_GT(step_off, limit / 30.0) << "the unguarded window has nothing to spread";
  EXPECT_LT(step_on, step_off);
  EXPECT_NE(on.features, off.features);
  // What the stream's status adds up (StreamStats::jump_guard): the guard's work on the window
  // (its largest step covers the context too), nothing at all with the guard off.
  EXPECT_TRUE(on.jump_guard.ran);
  EXPECT_GT(on.jump_guard.jumps_found, 0);
  EXPECT_GE(on.jump_guard.max_step_m, step_off - 1e-6);
  EXPECT_FALSE(off.jump_guard.ran);
  EXPECT_EQ(off.jump_guard.jumps_found, 0);
  EXPECT_EQ(off.jump_guard.jumps_left, 0);
  EXPECT_EQ(off.jump_guard.max_step_m, 0.0);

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

// The stream's counters behind status generator.jump_guard, from the model's own windows.
stream::StreamStats::JumpGuardTotals stream_guard_totals(stream::WindowGenerator& gen, int cycles) {
  stream::CommittedBuffer buf(gen.skeleton().joint_count());
  stream::StreamParams sp;
  sp.steps = sp.min_steps = 3;
  sp.idle_text = "walk";
  stream::StreamCore core(sp, gen, buf);
  for (int i = 0; i < cycles; ++i) EXPECT_TRUE(core.cycle(true));
  EXPECT_EQ(core.stats().generator_errors, 0u) << core.stats().last_error;
  return core.stats().jump_guard;
}

TEST_F(ModelGeneratorGuard, StreamCountsWhatTheGuardDid) {
  auto guarded = make(2.0);  // below a walking foot's swing: work in every window
  ASSERT_TRUE(guarded);
  const auto on = stream_guard_totals(*guarded, 3);
  EXPECT_EQ(on.windows, 3u);
  EXPECT_GT(on.jump_windows, 0u);
  // Found = spread + left. At this limit most steps stay above it, and how many the ramps
  // bring under depends on the weights; StreamCore.AddsUpWhatTheJumpGuardDid checks the split.
  EXPECT_GT(on.jumps_spread + on.jumps_left, 0u);
  EXPECT_LE(on.left_windows, on.windows);
  EXPECT_GT(on.max_step_m, 2.0 / 30.0);

  auto plain = make(0.0);
  ASSERT_TRUE(plain);
  const auto off = stream_guard_totals(*plain, 2);
  EXPECT_EQ(off.windows, 0u);
  EXPECT_EQ(off.jump_windows, 0u);
  EXPECT_EQ(off.jumps_spread, 0u);
  EXPECT_EQ(off.jumps_left, 0u);
  EXPECT_EQ(off.max_step_m, 0.0);
}

}  // namespace
}  // namespace anim

namespace anim {
namespace {

// With the fused decode the context rows keep the joints the stream published (sent in
// WindowRequest::known_joints, in the stream's frame): the window comes back so that the stream's
// fit maps its context exactly onto them, and the new frames continue what was shown. Without
// them the context is pinned to its own ric decode, which differs from the shown fused joints.
TEST_F(ModelGeneratorGuard, FusedDecodeContinuesTheShownJoints) {
  auto gen = make(0.0, "fused");
  ASSERT_TRUE(gen);
  const int F = gen->feature_dim();
  const int J = gen->skeleton().joint_count();
  stream::WindowResult first;
  ASSERT_TRUE(gen->generate(walk_window(0, {}), first).is_ok());
  // What was shown: the first window's last context-length rows, placed in a stream frame.
  const int from = kTotal - kContext;
  std::vector<float> known(first.features.begin() + from * F,
                           first.features.begin() + (from + kContext) * F);
  stream::GroundTransform placed;
  placed.yaw = 0.7f;
  placed.t = {1.5f, -2.0f};
  std::vector<float> shown(static_cast<size_t>(kContext * J * 3));
  placed.apply(first.joints.data() + static_cast<size_t>(from * J * 3), shown.data(), kContext * J);

  auto req = walk_window(kContext, known);
  req.known_joints = shown;
  stream::WindowResult pinned, unpinned;
  ASSERT_TRUE(gen->generate(req, pinned).is_ok());
  ASSERT_TRUE(gen->generate(walk_window(kContext, known), unpinned).is_ok());
  auto misfit = [&](const stream::WindowResult& r) {
    float rms = 0;
    const auto g = stream::fit_ground_transform(r.joints.data(), shown.data(), kContext * J, &rms);
    std::vector<float> back(shown.size());
    g.apply(r.joints.data(), back.data(), kContext * J);
    double worst = 0;
    for (size_t i = 0; i < back.size(); ++i)
      worst = std::max(worst, double{std::abs(back[i] - shown[i])});
    return worst;
  };
  EXPECT_LT(misfit(pinned), 1e-4) << "the context comes back as shown";
  EXPECT_GT(misfit(unpinned), 1e-3) << "ric-pinned: the comparison can tell them apart";
  for (size_t i = 0; i < known.size(); ++i) ASSERT_EQ(pinned.features[i], known[i]) << i;
}

TEST_F(ModelGeneratorGuard, UnknownDecodeIsRefused) {
  engine::ModelParams p;
  p.bundle = bundle_dir();
  p.decode = "smooth";
  auto g = engine::make_model_generator(p);
  ASSERT_FALSE(g.ok());
  EXPECT_NE(g.message().find("[model] decode"), std::string::npos) << g.message();
}

// [model] device: a malformed one and (on a LibTorch without CUDA, like Debian's) "cuda" are
// refused when the model loads, naming the key and the cause; "cpu" is the default.
TEST_F(ModelGeneratorGuard, DeviceIsCheckedWhenTheModelLoads) {
  engine::ModelParams p;
  EXPECT_EQ(p.device, "cpu");
  p.bundle = bundle_dir();
  p.device = "gpu0";
  auto bad = engine::make_model_generator(p);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("[model] device"), std::string::npos) << bad.message();
  EXPECT_NE(bad.message().find("gpu0"), std::string::npos) << bad.message();
  if (torch::cuda::is_available()) GTEST_SKIP() << "a CUDA build with a GPU: cuda is usable here";
  p.device = "cuda";
  auto cuda = engine::make_model_generator(p);
  ASSERT_FALSE(cuda.ok());
  EXPECT_NE(cuda.message().find("CUDA"), std::string::npos) << cuda.message();
}

}  // namespace
}  // namespace anim
