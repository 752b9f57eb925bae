// Bandai skeleton features on real clips: positions <-> features round trips and BVH export.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>

#include "bandai_fixture.hpp"
#include "runtime/data/bandai.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/skeleton/fk.hpp"

namespace sk = anim::skeleton;

namespace {

struct Clip {
  sk::BvhMotion motion;
  anim::data::BandaiPose pose;
};

Clip load(const std::string& name) {
  const std::string dir = anim::test::bandai_sample_dir();
  Clip c;
  auto m = sk::read_bvh(dir + "/" + name + ".bvh");
  EXPECT_TRUE(m.ok()) << m.message();
  if (!m) return c;
  c.motion = std::move(m).value();
  auto p = anim::data::bandai_pose(c.motion, name);
  EXPECT_TRUE(p.ok()) << p.message();
  if (p) c.pose = std::move(p).value();
  return c;
}

// Positions rotated/translated so frame 0 faces +z with the root above the origin — the frame
// recover_positions returns (independent re-derivation of the facing rule in features.hpp).
std::vector<double> canonical(const sk::FeatureLayout& L, const std::vector<float>& pos,
                              int64_t T) {
  const int J = L.num_joints;
  auto P = [&](int j, int k) { return double(pos[static_cast<size_t>(j * 3 + k)]); };
  const double ax =
      (P(L.hip_right, 0) - P(L.hip_left, 0)) + (P(L.shoulder_right, 0) - P(L.shoulder_left, 0));
  const double az =
      (P(L.hip_right, 2) - P(L.hip_left, 2)) + (P(L.shoulder_right, 2) - P(L.shoulder_left, 2));
  const double h = std::atan2(az, -ax);  // forward = up x across = (az, 0, -ax)
  const double c = std::cos(-h), s = std::sin(-h);
  const double rx = pos[0], rz = pos[2];
  std::vector<double> out(static_cast<size_t>(T * J * 3));
  for (int64_t i = 0; i < T * J; ++i) {
    const double x = pos[static_cast<size_t>(i * 3)] - rx, y = pos[static_cast<size_t>(i * 3 + 1)],
                 z = pos[static_cast<size_t>(i * 3 + 2)] - rz;
    out[static_cast<size_t>(i * 3)] = c * x + s * z;
    out[static_cast<size_t>(i * 3 + 1)] = y;
    out[static_cast<size_t>(i * 3 + 2)] = -s * x + c * z;
  }
  return out;
}

class BandaiFeatures : public ::testing::TestWithParam<std::string> {
 protected:
  void SetUp() override {
    if (anim::test::bandai_sample_dir().empty()) GTEST_SKIP() << "Bandai archive not available";
  }
};

}  // namespace

TEST(BandaiLayout, Dimensions) {
  const auto& L = sk::bandai_layout();
  EXPECT_EQ(L.num_joints, 21);
  EXPECT_EQ(L.dim, 251);
  EXPECT_EQ(L.skeleton.names[0], "Hips");
  EXPECT_EQ(L.contacts.offset, 247);
  EXPECT_EQ(L.fps, 30);
}

TEST_P(BandaiFeatures, PositionsFeaturesPositions) {
  Clip c = load(GetParam());
  ASSERT_GT(c.pose.frames, 10);
  const auto& L = sk::bandai_layout();
  sk::EncodeInput in{c.pose.positions.data(), c.pose.rotations.data(), c.pose.frames};
  auto f = sk::encode(L, in);
  ASSERT_TRUE(f.ok()) << f.message();
  const int64_t T = c.pose.frames - 1;
  auto rec = sk::recover_positions(L, f->data(), T);
  ASSERT_TRUE(rec.ok()) << rec.message();
  const auto want = canonical(L, c.pose.positions, T);
  double err = 0;
  for (size_t i = 0; i < want.size(); ++i) err = std::max(err, std::abs(want[i] - (*rec)[i]));
  EXPECT_LT(err, 1e-4) << "max position error (m)";
}

TEST_P(BandaiFeatures, FeaturesPositionsFeatures) {
  Clip c = load(GetParam());
  ASSERT_GT(c.pose.frames, 10);
  const auto& L = sk::bandai_layout();
  sk::EncodeInput in{c.pose.positions.data(), c.pose.rotations.data(), c.pose.frames};
  auto f = sk::encode(L, in);
  ASSERT_TRUE(f.ok()) << f.message();
  const int64_t T = c.pose.frames - 1;
  auto pos = sk::recover_positions(L, f->data(), T);
  auto rot = sk::recover_local_rotations(L, f->data(), T);
  ASSERT_TRUE(pos.ok() && rot.ok());
  auto f2 = sk::encode(L, {pos->data(), rot->data(), T});
  ASSERT_TRUE(f2.ok()) << f2.message();
  ASSERT_EQ(f2->size(), static_cast<size_t>((T - 1) * L.dim));
  double err = 0;
  int contact_flips = 0;
  for (int64_t k = 0; k + 1 < T; ++k) {
    for (int d = 0; d < L.dim; ++d) {
      const double a = (*f)[static_cast<size_t>(k * L.dim + d)],
                   b = (*f2)[static_cast<size_t>(k * L.dim + d)];
      if (d >= L.contacts.offset) {
        contact_flips += a != b;  // only possible for a velocity within rounding of the threshold
      } else {
        err = std::max(err, std::abs(a - b));
      }
    }
  }
  EXPECT_LT(err, 1e-4) << "max feature error";
  EXPECT_LE(contact_flips, 1);
}

TEST_P(BandaiFeatures, BvhExportRoundTrip) {
  Clip c = load(GetParam());
  ASSERT_GT(c.motion.frames, 0);
  const std::string text = sk::format_bvh(c.motion);
  auto again = sk::parse_bvh(text, "export.bvh");
  ASSERT_TRUE(again.ok()) << again.message();
  const auto a = sk::world_positions(c.motion), b = sk::world_positions(*again);
  ASSERT_EQ(a.size(), b.size());
  double err = 0;
  for (size_t i = 0; i < a.size(); ++i) err = std::max(err, double(std::abs(a[i] - b[i])));
  EXPECT_LT(err, 1e-5) << "max position error after export/import (m)";
  EXPECT_EQ(again->skeleton.names, c.motion.skeleton.names);
}

TEST_P(BandaiFeatures, PositionsToBvhRoundTrip) {
  // Generated motion arrives as positions; exporting it must reproduce them in a BVH viewer.
  Clip c = load(GetParam());
  const auto& L = sk::bandai_layout();
  const std::string path = ::testing::TempDir() + "/gen_" + GetParam() + ".bvh";
  ASSERT_TRUE(
      sk::write_bvh(path, L.skeleton, c.pose.positions.data(), c.pose.frames, 30.0).is_ok());
  auto m = sk::read_bvh(path);
  ASSERT_TRUE(m.ok()) << m.message();
  const auto p = sk::world_positions(*m);
  ASSERT_EQ(p.size(), c.pose.positions.size());
  double err = 0;
  for (size_t i = 0; i < p.size(); ++i)
    err = std::max(err, double(std::abs(p[i] - c.pose.positions[i])));
  EXPECT_LT(err, 1e-5);
  EXPECT_NEAR(m->fps(), 30.0, 1e-6);
}

TEST_P(BandaiFeatures, EncodeWithoutRotationsKeepsPositions) {
  Clip c = load(GetParam());
  const auto& L = sk::bandai_layout();
  auto f = sk::encode(L, {c.pose.positions.data(), nullptr, c.pose.frames});
  ASSERT_TRUE(f.ok()) << f.message();
  auto rec = sk::recover_positions(L, f->data(), c.pose.frames - 1);
  ASSERT_TRUE(rec.ok());
  const auto want = canonical(L, c.pose.positions, c.pose.frames - 1);
  double err = 0;
  for (size_t i = 0; i < want.size(); ++i) err = std::max(err, std::abs(want[i] - (*rec)[i]));
  EXPECT_LT(err, 1e-4);
}

INSTANTIATE_TEST_SUITE_P(RealClips, BandaiFeatures,
                         ::testing::ValuesIn(anim::test::bandai_sample_clips()),
                         [](const auto& param_info) {
                           std::string n = param_info.param;
                           for (char& ch : n)
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           return n;
                         });
