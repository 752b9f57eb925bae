// The jump guard on real motion: real clips pass untouched, an injected one-frame step of a hand
// or of the whole body is spread below the limit, and nothing outside the ramp (or before the
// committed boundary) changes.
#include <gtest/gtest.h>

#include <cmath>

#include "../data/bandai_fixture.hpp"
#include "runtime/data/bandai.hpp"
#include "runtime/generate/jump_guard.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "tests/support/max_step.hpp"

namespace sk = anim::skeleton;
using anim::generate::JumpGuardOptions;
using anim::generate::smooth_jumps;
using anim::test::max_step;

namespace {

constexpr int kHandR = 12;  // Hand_R in the Bandai layout (joint 0 = Hips)

class JumpGuard : public ::testing::Test {
 protected:
  void SetUp() override {
    if (anim::test::bandai_sample_dir().empty()) GTEST_SKIP() << "Bandai archive not available";
    const std::string path = anim::test::bandai_sample_dir() + "/dataset-1_walk_normal_001.bvh";
    auto m = sk::read_bvh(path);
    ASSERT_TRUE(m.ok()) << m.message();
    auto p = anim::data::bandai_pose(*m, "dataset-1_walk_normal_001");
    ASSERT_TRUE(p.ok()) << p.message();
    auto f = sk::encode(L, {p->positions.data(), p->rotations.data(), p->frames});
    ASSERT_TRUE(f.ok()) << f.message();
    features = std::move(*f);
    frames = p->frames - 1;
    ASSERT_GT(frames, 100);
  }

  // Raises the hand's ric by `up` metres from frame `at` on: a step no body can make.
  void raise_hand_from(int64_t at, float up) {
    for (int64_t t = at; t < frames; ++t) features[t * L.dim + L.ric_index(kHandR) + 1] += up;
  }

  // The hand up by `up` metres in every other frame of [from, to): a flicker whose steps stay
  // below the speed limit.
  void alternate_hand(int64_t from, int64_t to, float up) {
    for (int64_t t = from; t < to; t += 2) features[t * L.dim + L.ric_index(kHandR) + 1] += up;
  }

  // Largest distance of any joint from the mean of its two neighbouring frames, frames
  // [from, frames - 1).
  double max_deviation(const std::vector<float>& joints, int64_t from) const {
    const int J = L.num_joints;
    double m = 0;
    for (int64_t t = std::max<int64_t>(from, 1); t + 1 < frames; ++t)
      for (int j = 0; j < J; ++j) {
        double d2 = 0;
        for (int x = 0; x < 3; ++x) {
          const size_t i = static_cast<size_t>((t * J + j) * 3 + x);
          const double d = joints[i] - 0.5 * (joints[i - J * 3] + joints[i + J * 3]);
          d2 += d * d;
        }
        m = std::max(m, std::sqrt(d2));
      }
    return m;
  }

  const sk::FeatureLayout& L = sk::bandai_layout();
  std::vector<float> features;
  int64_t frames = 0;
  JumpGuardOptions opts{.max_joint_speed = 12.0, .fps = 30.0};
};

}  // namespace

TEST_F(JumpGuard, RealMotionIsLeftBitIdentical) {
  const std::vector<float> before = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_found, 0);
  EXPECT_LT(r->max_step_before, 0.4);
  EXPECT_EQ(features, before);
  EXPECT_EQ(joints.size(), static_cast<size_t>(frames * L.num_joints * 3));
}

TEST_F(JumpGuard, JointsFollowTheDecodeOption) {
  // The guard measures, and returns, the joints of the bundle's decode.
  for (auto d : {sk::Decode::kRic, sk::Decode::kFk, sk::Decode::kFused}) {
    std::vector<float> f = features, joints;
    JumpGuardOptions o = opts;
    o.decode = {d, 4.0};
    auto r = smooth_jumps(L, f, frames, 0, o, joints);
    ASSERT_TRUE(r.ok()) << r.message();
    auto want = sk::decode_positions(L, f.data(), frames, o.decode);
    ASSERT_TRUE(want.ok());
    EXPECT_EQ(joints, *want) << sk::decode_name(d);
  }
  // A hand step in ric alone (local_vel says the hand did not jump): the fused joints spread it
  // themselves, so the guard finds nothing, and the hand still ends up raised.
  raise_hand_from(60, 0.7f);
  std::vector<float> joints;
  JumpGuardOptions o = opts;
  o.decode = {sk::Decode::kFused, 4.0};
  auto r = smooth_jumps(L, features, frames, 0, o, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_found, 0);
  EXPECT_LE(max_step(joints, 0, frames, L.num_joints), 12.0 / 30.0);
  auto ref = sk::recover_positions(L, features.data(), frames);
  ASSERT_TRUE(ref.ok());
  const size_t y = static_cast<size_t>(((60 + 30) * L.num_joints + kHandR) * 3 + 1);
  EXPECT_NEAR(joints[y], (*ref)[y], 0.01);
}

TEST_F(JumpGuard, HandStepIsSpreadOverTheRampOnly) {
  const int64_t at = 60;
  raise_hand_from(at, 0.7f);
  const std::vector<float> stepped = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_found, 1);
  EXPECT_EQ(r->jumps_left, 0);
  EXPECT_GT(r->max_step_before, 0.6);
  EXPECT_LE(r->max_step_after, 12.0 / 30.0);
  EXPECT_LE(max_step(joints, 0, frames, L.num_joints), 12.0 / 30.0);
  // The hand still ends up raised: the step is spread, not undone.
  auto ref = sk::recover_positions(L, stepped.data(), frames);
  ASSERT_TRUE(ref.ok());
  const int64_t late = at + opts.ramp_frames + 5;
  const size_t y = static_cast<size_t>((late * L.num_joints + kHandR) * 3 + 1);
  EXPECT_NEAR(joints[y], (*ref)[y], 1e-5);
  // Rows outside [at - ramp, at + ramp) are bit-identical, except the velocities of the row
  // before, which lead into the first changed frame.
  for (int64_t t = 0; t < frames; ++t) {
    if (t >= at - opts.ramp_frames && t < at + opts.ramp_frames) continue;
    const bool leads_in = t == at - opts.ramp_frames - 1;
    for (int c = 0; c < L.dim; ++c) {
      if (leads_in && c >= L.local_vel.offset) continue;
      ASSERT_EQ(features[t * L.dim + c], stepped[t * L.dim + c]) << "row " << t << " col " << c;
    }
  }
  // The velocities follow the result: what encode() writes for the guarded joints.
  auto again = sk::encode(L, {joints.data(), nullptr, frames});
  ASSERT_TRUE(again.ok()) << again.message();
  double lv_err = 0;
  for (int64_t t = 0; t + 1 < frames; ++t)
    for (int c = L.local_vel.offset; c < L.local_vel.offset + L.local_vel.size; ++c)
      lv_err =
          std::max(lv_err, double{std::abs(features[t * L.dim + c] - (*again)[t * L.dim + c])});
  EXPECT_LT(lv_err, 1e-4) << "local_vel against a fresh encode";
}

TEST_F(JumpGuard, CommittedFramesNeverChange) {
  // The step sits right at the committed boundary, so only the frames after it can take it.
  const int64_t committed = 40;
  raise_hand_from(committed, 0.7f);
  const std::vector<float> stepped = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, committed, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_found, 1);
  EXPECT_EQ(r->jumps_left, 0);
  for (int64_t i = 0; i < committed * L.dim; ++i) ASSERT_EQ(features[i], stepped[i]) << i;
  EXPECT_LE(max_step(joints, committed - 1, frames, L.num_joints), 12.0 / 30.0);
}

TEST_F(JumpGuard, OneFrameOutlierIsReplacedNotOvershot) {
  const std::vector<float> clean = features;
  const int64_t at = 60;
  features[at * L.dim + L.ric_index(kHandR) + 1] += 0.7f;  // there in frame 60, back in 61
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_found, 2);
  EXPECT_EQ(r->jumps_left, 0);
  auto ref = sk::recover_positions(L, clean.data(), frames);
  ASSERT_TRUE(ref.ok());
  // Every joint of every frame is within a few millimetres of the clip without the outlier
  // (frame 60 is now the mean of 59 and 61), nowhere pushed the other way.
  double err = 0;
  for (size_t i = 0; i < joints.size(); ++i)
    err = std::max(err, double{std::abs(joints[i] - (*ref)[i])});
  EXPECT_LT(err, 0.02);
  for (int64_t t = 0; t < frames; ++t) {
    if (t == at) continue;
    for (int c = 0; c < L.local_vel.offset; ++c)
      ASSERT_EQ(features[t * L.dim + c], clean[t * L.dim + c]) << "row " << t << " col " << c;
  }
}

TEST_F(JumpGuard, RootSpikeAtTheCommittedBoundaryLeavesHistory) {
  // Extra root travel in the first new velocity row: its ramp may not reach back into row C-1.
  const int64_t committed = 40;
  features[committed * L.dim + L.root_lin_vel.offset + 1] += 0.8f;
  const std::vector<float> spiked = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, committed, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_GE(r->jumps_found, 1);
  EXPECT_EQ(r->jumps_left, 0);
  for (int64_t i = 0; i < committed * L.dim; ++i) ASSERT_EQ(features[i], spiked[i]) << i;
  EXPECT_LE(max_step(joints, committed - 1, frames, L.num_joints), 12.0 / 30.0);
}

TEST_F(JumpGuard, RootTeleportKeepsWhereTheBodyEndsUp) {
  // 0.8 m of extra root travel in one velocity row: the whole body jumps between two frames.
  const int64_t at = 50;
  features[at * L.dim + L.root_lin_vel.offset + 1] += 0.8f;
  auto ref = sk::recover_positions(L, features.data(), frames);
  ASSERT_TRUE(ref.ok());
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_GE(r->jumps_found, 1);
  EXPECT_EQ(r->jumps_left, 0);
  EXPECT_LE(max_step(joints, 0, frames, L.num_joints), 12.0 / 30.0);
  // Velocities were redistributed, not removed: the end of the clip is where it was, up to the
  // facing direction of the frames the travel moved to (they sway by a few degrees in a walk).
  const size_t last = static_cast<size_t>((frames - 1) * L.num_joints * 3);
  EXPECT_NEAR(joints[last + 0], (*ref)[last + 0], 0.03);
  EXPECT_NEAR(joints[last + 2], (*ref)[last + 2], 0.03);
}

TEST_F(JumpGuard, OffChangesNothingButReports) {
  raise_hand_from(60, 0.7f);
  const std::vector<float> stepped = features;
  std::vector<float> joints;
  opts.max_joint_speed = 0.0;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_found, 0);
  EXPECT_GT(r->max_step_before, 0.6);
  EXPECT_EQ(features, stepped);
}

TEST_F(JumpGuard, BadInputIsAnErrorNotACrash) {
  std::vector<float> joints;
  std::vector<float> short_features(features.begin(), features.begin() + 10);
  EXPECT_FALSE(smooth_jumps(L, short_features, frames, 0, opts, joints).ok());
  JumpGuardOptions bad = opts;
  bad.max_joint_speed = std::nan("");
  EXPECT_FALSE(smooth_jumps(L, features, frames, 0, bad, joints).ok());
  bad = opts;
  bad.ramp_frames = 0;
  EXPECT_FALSE(smooth_jumps(L, features, frames, 0, bad, joints).ok());
  features[5 * L.dim + 7] = std::nanf("");
  EXPECT_FALSE(smooth_jumps(L, features, frames, 0, opts, joints).ok());
  // Shorter than a step: nothing to do, and no out-of-range access.
  std::vector<float> one(features.begin(), features.begin() + L.dim);
  one[7] = 0.f;
  EXPECT_TRUE(smooth_jumps(L, one, 1, 0, opts, joints).ok());
}

TEST_F(JumpGuard, RealMotionIsLeftBitIdenticalWithFlickerSmoothing) {
  opts.max_joint_deviation = 0.2;
  const std::vector<float> before = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->flickers_found, 0);
  EXPECT_FALSE(r->changed());
  EXPECT_EQ(features, before);
}

TEST_F(JumpGuard, AlternationIsSmoothedLocally) {
  // Frames 61, 63, 65, 67 with the hand 0.35 m up: steps of 0.35 m, under the 0.4 m limit, so
  // only the deviation rules see it.
  opts.max_joint_deviation = 0.2;
  alternate_hand(61, 69, 0.35f);
  const std::vector<float> flickering = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_left, 0);
  EXPECT_GE(r->flickers_found, 7);  // 61..67: each is out of line with both neighbours
  EXPECT_EQ(r->flickers_left, 0);
  EXPECT_TRUE(r->changed());
  EXPECT_LT(max_deviation(joints, 0), 0.2);
  auto ref = sk::recover_positions(L, flickering.data(), frames);
  ASSERT_TRUE(ref.ok());
  EXPECT_GT(max_deviation(*ref, 0), 0.3) << "the injected flicker";
  // Rows away from the flicker keep their poses and root motion bit for bit.
  for (int64_t t = 0; t < frames; ++t) {
    if (t >= 60 - opts.max_passes - 1 && t <= 68 + opts.max_passes + 1) continue;
    for (int c = 0; c < L.local_vel.offset; ++c)
      ASSERT_EQ(features[t * L.dim + c], flickering[t * L.dim + c]) << "row " << t << " col " << c;
  }
}

TEST_F(JumpGuard, StepBetweenTwoPosesIsNotAFlicker) {
  opts.max_joint_deviation = 0.2;
  raise_hand_from(60, 0.7f);
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->flickers_found, 0);
  EXPECT_EQ(r->jumps_found, 1);
  EXPECT_EQ(r->jumps_left, 0);
}

TEST_F(JumpGuard, FlickerAtTheCommittedBoundaryLeavesHistory) {
  opts.max_joint_deviation = 0.2;
  const int64_t committed = 40;
  alternate_hand(committed - 5, committed + 7, 0.35f);
  const std::vector<float> flickering = features;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, committed, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_GT(r->flickers_found, 0);
  EXPECT_EQ(r->flickers_left, 0);
  for (int64_t i = 0; i < committed * L.dim; ++i) ASSERT_EQ(features[i], flickering[i]) << i;
  EXPECT_LT(max_deviation(joints, committed), 0.2);
}

TEST_F(JumpGuard, FlickerSmoothingNeedsTheGuardAndAValidLimit) {
  alternate_hand(61, 69, 0.35f);
  const std::vector<float> flickering = features;
  std::vector<float> joints;
  JumpGuardOptions off = opts;
  off.max_joint_speed = 0.0;
  off.max_joint_deviation = 0.2;
  auto r = smooth_jumps(L, features, frames, 0, off, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(features, flickering);
  JumpGuardOptions bad = opts;
  bad.max_joint_deviation = -1.0;
  EXPECT_FALSE(smooth_jumps(L, features, frames, 0, bad, joints).ok());
  bad.max_joint_deviation = std::nan("");
  EXPECT_FALSE(smooth_jumps(L, features, frames, 0, bad, joints).ok());
}

TEST_F(JumpGuard, KickUnderTheSpeedLimitIsSpreadWithTheDeviationRule) {
  // 0.27 m more hand travel in one frame (the hand stays up): slower than 12 m/s, but a step
  // that starts and stops within a frame, which no real clip has (their largest is 0.148 m off
  // the neighbouring steps).
  raise_hand_from(60, 0.27f);
  const std::vector<float> kicked = features;
  std::vector<float> joints;
  JumpGuardOptions speed_only = opts;
  auto r0 = smooth_jumps(L, features, frames, 0, speed_only, joints);
  ASSERT_TRUE(r0.ok()) << r0.message();
  EXPECT_EQ(r0->jumps_found, 0);
  EXPECT_EQ(features, kicked);
  opts.max_joint_deviation = 0.2;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->flickers_found, 0);
  EXPECT_GE(r->jumps_found, 1);
  EXPECT_EQ(r->jumps_left, 0);
  EXPECT_LT(max_step(joints, 0, frames, L.num_joints), 0.2);
  // Spread, not undone: the hand still ends up raised.
  auto ref = sk::recover_positions(L, kicked.data(), frames);
  ASSERT_TRUE(ref.ok());
  const int64_t late = 60 + opts.ramp_frames + 5;
  const size_t y = static_cast<size_t>((late * L.num_joints + kHandR) * 3 + 1);
  EXPECT_NEAR(joints[y], (*ref)[y], 1e-5);
}

TEST_F(JumpGuard, RootFlickerIsSmoothedAndTheBodyEndsWhereItDid) {
  // The root 0.3 m off course in frames 61, 63, 65 (velocity rows out and back).
  opts.max_joint_deviation = 0.2;
  for (int64_t t = 60; t < 66; ++t)
    features[t * L.dim + L.root_lin_vel.offset] += (t % 2 == 0 ? 0.3f : -0.3f);
  auto ref = sk::recover_positions(L, features.data(), frames);
  ASSERT_TRUE(ref.ok());
  EXPECT_GT(max_deviation(*ref, 0), 0.25) << "the injected flicker";
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_GT(r->flickers_found, 0);
  EXPECT_EQ(r->flickers_left, 0);
  EXPECT_LT(max_deviation(joints, 0), 0.2);
  // The filter runs on the root's path, not on its velocities: nothing is lost or added.
  const size_t last = static_cast<size_t>((frames - 1) * L.num_joints * 3);
  EXPECT_NEAR(joints[last + 0], (*ref)[last + 0], 0.01);
  EXPECT_NEAR(joints[last + 2], (*ref)[last + 2], 0.01);
}

TEST_F(JumpGuard, SmallLoneSpikeIsFilteredNotOvershot) {
  // 0.17 m out and back, under the speed limit and the deviation limit: its two steps score
  // 0.25 m against their neighbours, so the kick rule would spread one of them as a step and
  // push the hand the other way. The flicker rule (two thirds of the limit) filters it instead.
  opts.max_joint_deviation = 0.2;
  const std::vector<float> clean = features;
  features[60 * L.dim + L.ric_index(kHandR) + 1] += 0.17f;
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->jumps_left, 0);
  EXPECT_GE(r->flickers_found, 1);
  EXPECT_EQ(r->flickers_left, 0);
  auto ref = sk::recover_positions(L, clean.data(), frames);
  ASSERT_TRUE(ref.ok());
  double below = 0, above = 0;
  for (int64_t t = 0; t < frames; ++t) {
    const size_t y = static_cast<size_t>((t * L.num_joints + kHandR) * 3 + 1);
    below = std::max(below, double{(*ref)[y] - joints[y]});
    above = std::max(above, double{joints[y] - (*ref)[y]});
  }
  EXPECT_LT(below, 0.005) << "pushed the other way";
  EXPECT_LT(above, 0.09) << "the spike is at least halved";
}

TEST_F(JumpGuard, KickOnTheLastStep) {
  opts.max_joint_deviation = 0.2;
  raise_hand_from(frames - 1, 0.27f);
  std::vector<float> joints;
  auto r = smooth_jumps(L, features, frames, 0, opts, joints);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_GE(r->jumps_found, 1);
  EXPECT_LT(max_step(joints, 0, frames, L.num_joints), 0.27);
}
