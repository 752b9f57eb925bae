// Features -> joints decoders (runtime/skeleton/decode.hpp) on real-shaped synthetic motion:
// known positions are made by forward kinematics on the Bandai layout skeleton, encoded with
// skeleton::encode, and each decode must give them back.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "runtime/metrics/jerk.hpp"
#include "runtime/skeleton/decode.hpp"
#include "runtime/skeleton/fk.hpp"

namespace sk = anim::skeleton;

namespace {

constexpr int64_t kFrames = 121;  // positions; encode gives kFrames - 1 feature frames

struct Synthetic {
  std::vector<float> positions;               // [kFrames, J, 3], canonical (see below)
  std::vector<Eigen::Quaterniond> rotations;  // [kFrames, J] local
  std::vector<float> features;                // [kFrames - 1, F]
};

// A body walking a curve while turning, every joint swinging on its own smooth rhythm. The
// root's rotation carries the Bandai rest frame (bones along x) upright. Positions are then
// moved so frame 0 faces +z with the root above the origin: the frame the decoders return.
Synthetic make_motion() {
  const auto& L = sk::bandai_layout();
  const int J = L.num_joints;
  Synthetic s;
  s.positions.resize(static_cast<size_t>(kFrames * J * 3));
  s.rotations.resize(static_cast<size_t>(kFrames * J));
  std::vector<Eigen::Vector3d> t(L.skeleton.offsets.begin(), L.skeleton.offsets.end());
  std::vector<Eigen::Vector3d> w(static_cast<size_t>(J));
  const Eigen::Quaterniond upright(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  for (int64_t k = 0; k < kFrames; ++k) {
    const double u = static_cast<double>(k) / 30.0;
    Eigen::Quaterniond* q = s.rotations.data() + k * J;
    const double yaw = 0.3 + 0.8 * u;  // turning left while walking
    q[0] = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()) *
           Eigen::AngleAxisd(0.1 * std::sin(3 * u), Eigen::Vector3d::UnitX()) * upright;
    for (int j = 1; j < J; ++j) {
      const double a = 0.4 * std::sin(2.0 * u + 0.7 * j), b = 0.25 * std::cos(1.3 * u + 0.3 * j);
      q[j] = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()) *
             Eigen::AngleAxisd(b, Eigen::Vector3d::UnitY());
    }
    t[0] = Eigen::Vector3d(0.5 + 0.9 * std::sin(0.8 * u), 0.92 + 0.03 * std::sin(6 * u),
                           -0.2 + 1.1 * u);
    sk::forward_kinematics_frame(L.skeleton, q, t.data(), w.data(), nullptr);
    for (int j = 0; j < J; ++j)
      for (int x = 0; x < 3; ++x)
        s.positions[static_cast<size_t>((k * J + j) * 3 + x)] =
            static_cast<float>(w[static_cast<size_t>(j)][x]);
  }
  // Canonical frame: the facing rule of features.hpp at frame 0.
  auto P = [&](int j, int x) { return double{s.positions[static_cast<size_t>(j * 3 + x)]}; };
  const double ax =
      P(L.hip_right, 0) - P(L.hip_left, 0) + P(L.shoulder_right, 0) - P(L.shoulder_left, 0);
  const double az =
      P(L.hip_right, 2) - P(L.hip_left, 2) + P(L.shoulder_right, 2) - P(L.shoulder_left, 2);
  const double h = std::atan2(az, -ax);
  const double c = std::cos(-h), sn = std::sin(-h), rx = P(0, 0), rz = P(0, 2);
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(-h, Eigen::Vector3d::UnitY()));
  for (int64_t i = 0; i < kFrames * J; ++i) {
    float* p = s.positions.data() + i * 3;
    const double x = p[0] - rx, z = p[2] - rz;
    p[0] = static_cast<float>(c * x + sn * z);
    p[2] = static_cast<float>(-sn * x + c * z);
  }
  for (int64_t k = 0; k < kFrames; ++k)
    s.rotations[static_cast<size_t>(k * J)] = turn * s.rotations[static_cast<size_t>(k * J)];
  auto f = sk::encode(L, {s.positions.data(), s.rotations.data(), kFrames});
  EXPECT_TRUE(f.ok()) << f.message();
  if (f) s.features = std::move(*f);
  return s;
}

// Largest coordinate error over the kFrames - 1 decoded frames.
double max_error(const std::vector<float>& got, const std::vector<float>& want) {
  const size_t n = static_cast<size_t>((kFrames - 1) * sk::bandai_layout().num_joints * 3);
  EXPECT_EQ(got.size(), n);
  double e = 0;
  for (size_t i = 0; i < std::min(n, got.size()); ++i)
    e = std::max(e, std::abs(double{got[i]} - want[i]));
  return e;
}

double mean_jerk(const std::vector<float>& p) {
  const auto j = anim::eval::jerk_per_frame(p.data(), kFrames - 1, sk::bandai_layout().num_joints);
  double s = 0;
  for (double v : j) s += v;
  return s / static_cast<double>(j.size());
}

class Decoders : public ::testing::Test {
 protected:
  const sk::FeatureLayout& L = sk::bandai_layout();
  Synthetic m = make_motion();
  int64_t T = kFrames - 1;
};

}  // namespace

TEST_F(Decoders, RicRecoversPositions) {
  ASSERT_EQ(m.features.size(), static_cast<size_t>(T * L.dim));
  auto p = sk::decode_positions(L, m.features.data(), T, {sk::Decode::kRic});
  ASSERT_TRUE(p.ok()) << p.message();
  EXPECT_LT(max_error(*p, m.positions), 1e-4);
  // The ric decode is recover_positions itself (the parity tests cover it).
  auto r = sk::recover_positions(L, m.features.data(), T);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*p, *r);
}

TEST_F(Decoders, FkRecoversPositions) {
  auto p = sk::decode_positions(L, m.features.data(), T, {sk::Decode::kFk});
  ASSERT_TRUE(p.ok()) << p.message();
  EXPECT_LT(max_error(*p, m.positions), 1e-4);
}

TEST_F(Decoders, FusedRecoversPositions) {
  for (double w : {0.5, 4.0, 64.0}) {
    auto p = sk::decode_positions(L, m.features.data(), T, {sk::Decode::kFused, w});
    ASSERT_TRUE(p.ok()) << p.message();
    EXPECT_LT(max_error(*p, m.positions), 1e-4) << "weight " << w;
  }
}

TEST_F(Decoders, FusedWeightZeroIsRic) {
  auto p = sk::decode_positions(L, m.features.data(), T, {sk::Decode::kFused, 0.0});
  auto r = sk::recover_positions(L, m.features.data(), T);
  ASSERT_TRUE(p.ok() && r.ok());
  EXPECT_EQ(*p, *r);
}

TEST_F(Decoders, FusedDampsFrameNoiseInRic) {
  // Independent noise on every frame's ric (what a model that decodes frame by frame shows as
  // jitter); local_vel stays clean. The fused decode is closer to the truth and smoother.
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::vector<float> noisy = m.features;
  for (int64_t k = 0; k < T; ++k)
    for (int i = 0; i < L.ric.size; ++i)
      noisy[static_cast<size_t>(k * L.dim + L.ric.offset + i)] += noise(rng);
  auto r = sk::decode_positions(L, noisy.data(), T, {sk::Decode::kRic});
  auto f = sk::decode_positions(L, noisy.data(), T, {sk::Decode::kFused, 4.0});
  ASSERT_TRUE(r.ok() && f.ok());
  EXPECT_LT(max_error(*f, m.positions), 0.5 * max_error(*r, m.positions));
  EXPECT_LT(mean_jerk(*f), 0.25 * mean_jerk(*r));
}

TEST_F(Decoders, FusedPinnedFramesKeepTheirRicPositions) {
  // A stream window: the context rows [0, 20) were shown already and must not move.
  std::mt19937 rng(3);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::vector<float> noisy = m.features;
  for (int64_t k = 0; k < T; ++k)
    for (int i = 0; i < L.ric.size; ++i)
      noisy[static_cast<size_t>(k * L.dim + L.ric.offset + i)] += noise(rng);
  constexpr int64_t kPinned = 20;
  sk::DecodeOptions o{sk::Decode::kFused, 4.0};
  o.pinned_frames = kPinned;
  auto r = sk::decode_positions(L, noisy.data(), T, {sk::Decode::kRic});
  auto f = sk::decode_positions(L, noisy.data(), T, o);
  ASSERT_TRUE(r.ok() && f.ok());
  const size_t pinned = static_cast<size_t>(kPinned * L.num_joints * 3);
  for (size_t i = 0; i < pinned; ++i) ASSERT_EQ((*f)[i], (*r)[i]) << i;
  // The frames after them are still fitted (smoothed), and clean input still comes back.
  double moved = 0;
  for (size_t i = pinned; i < f->size(); ++i)
    moved = std::max(moved, double{std::abs((*f)[i] - (*r)[i])});
  EXPECT_GT(moved, 1e-3);
  auto clean = sk::decode_positions(L, m.features.data(), T, o);
  ASSERT_TRUE(clean.ok());
  EXPECT_LT(max_error(*clean, m.positions), 1e-4);
  // Everything pinned: the ric decode.
  o.pinned_frames = T + 5;
  auto all = sk::decode_positions(L, noisy.data(), T, o);
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(*all, *r);
}

TEST_F(Decoders, FusedPinnedFramesKeepGivenPositions) {
  // The stream case: the context was shown 2 cm higher than its ric says. The pinned rows are
  // the shown ones and the next frames start from them instead of stepping back to ric.
  constexpr int64_t kPinned = 20;
  const int J = L.num_joints;
  auto r = sk::decode_positions(L, m.features.data(), T, {sk::Decode::kRic});
  ASSERT_TRUE(r.ok());
  std::vector<float> shown(r->begin(), r->begin() + kPinned * J * 3);
  for (size_t i = 1; i < shown.size(); i += 3) shown[i] += 0.02f;
  sk::DecodeOptions o{sk::Decode::kFused, 4.0};
  o.pinned_frames = kPinned;
  o.pinned_positions = shown.data();
  auto f = sk::decode_positions(L, m.features.data(), T, o);
  ASSERT_TRUE(f.ok()) << f.message();
  for (size_t i = 0; i < shown.size(); ++i) ASSERT_EQ((*f)[i], shown[i]) << i;
  const size_t y = static_cast<size_t>(kPinned * J * 3 + 1);  // root y of the first free frame
  const double step_fused = (*f)[y] - (*f)[y - J * 3];
  const double step_ric = (*r)[y] - shown[y - J * 3];
  EXPECT_LT(std::abs(step_fused), 0.5 * std::abs(step_ric));
  // Far from the seam ric takes over again (no drift).
  EXPECT_NEAR((*f)[static_cast<size_t>((T - 1) * J * 3 + 1)],
              (*r)[static_cast<size_t>((T - 1) * J * 3 + 1)], 1e-4);
  shown[4] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(sk::decode_positions(L, m.features.data(), T, o).ok());
}

TEST_F(Decoders, NonFinitePolicy) {
  std::vector<float> bad = m.features;
  bad[static_cast<size_t>(5 * L.dim + L.rot6d.offset + 2)] =
      std::numeric_limits<float>::quiet_NaN();
  bad[static_cast<size_t>(9 * L.dim + L.local_vel.offset + 4)] =
      std::numeric_limits<float>::infinity();
  for (auto d : {sk::Decode::kRic, sk::Decode::kFk, sk::Decode::kFused}) {
    EXPECT_FALSE(sk::decode_positions(L, bad.data(), T, {d}).ok()) << sk::decode_name(d);
    auto p = sk::decode_positions(L, bad.data(), T, {d}, sk::NonFinitePolicy::kSanitize);
    ASSERT_TRUE(p.ok()) << sk::decode_name(d) << ": " << p.message();
    for (float v : *p) ASSERT_TRUE(std::isfinite(v)) << sk::decode_name(d);
  }
}

TEST_F(Decoders, BadArguments) {
  EXPECT_FALSE(sk::decode_positions(L, m.features.data(), T, {sk::Decode::kFused, -1.0}).ok());
  EXPECT_FALSE(sk::decode_positions(L, m.features.data(), T,
                                    {sk::Decode::kFused, std::numeric_limits<double>::quiet_NaN()})
                   .ok());
  EXPECT_FALSE(sk::decode_positions(L, nullptr, 3, {sk::Decode::kFk}).ok());
  EXPECT_FALSE(sk::decode_positions(L, nullptr, 3, {sk::Decode::kFused}).ok());
  // One frame: nothing to fuse, still the ric pose.
  auto one = sk::decode_positions(L, m.features.data(), 1, {sk::Decode::kFused});
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->size(), static_cast<size_t>(L.num_joints * 3));
}

TEST(DecodeNames, ParseAndName) {
  for (auto d : {sk::Decode::kRic, sk::Decode::kFk, sk::Decode::kFused}) {
    auto p = sk::parse_decode(sk::decode_name(d));
    ASSERT_TRUE(p.ok());
    EXPECT_EQ(*p, d);
  }
  EXPECT_EQ(sk::DecodeOptions{}.method, sk::Decode::kRic);  // the reference path by default
  for (const char* bad : {"", "RIC", "fused ", "rot6d"}) {
    auto p = sk::parse_decode(bad);
    ASSERT_FALSE(p.ok()) << bad;
    EXPECT_NE(p.message().find("ric, fk, fused"), std::string::npos) << p.message();
  }
}
