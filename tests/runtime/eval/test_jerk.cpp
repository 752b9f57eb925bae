// Jerk metrics against the reference fixture (official FlowMDM code path) and hand-made cases.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "runtime/core/npy.hpp"
#include "runtime/metrics/jerk.hpp"

namespace {

const std::string kDir = std::string(ANIM_SHARED_DIR) + "/fixtures/flowmdm-reference/metrics/";

anim::npy::Array load(const std::string& name) {
  auto a = anim::npy::read(kDir + name);
  EXPECT_TRUE(a.ok()) << a.message();
  return a.ok() ? a.value() : anim::npy::Array{};
}

TEST(Jerk, MatchesReferenceFixture) {
  std::vector<std::vector<float>> joints;
  std::vector<anim::eval::JointsView> views;
  for (int c = 0; c < 3; ++c) {
    auto a = load("joints_comp" + std::to_string(c) + ".npy");
    ASSERT_EQ(a.shape.size(), 3u);
    joints.push_back(a.to_float());
    views.push_back({nullptr, a.shape[0], a.shape[1]});
  }
  for (size_t c = 0; c < views.size(); ++c) views[c].data = joints[c].data();
  const auto b = load("boundaries.npy");
  ASSERT_EQ(b.shape, (std::vector<int64_t>{3, 3}));
  const auto bv = b.to_int64();
  std::vector<std::vector<int64_t>> bounds(3);
  for (int c = 0; c < 3; ++c) bounds[c].assign(bv.begin() + c * 3, bv.begin() + c * 3 + 3);

  // Boundaries derived from the segment lengths must equal the stored ones.
  const auto lens = load("segment_lengths.npy").to_int64();
  for (int c = 0; c < 3; ++c) {
    std::vector<int64_t> l(lens.begin() + c * 4, lens.begin() + c * 4 + 4);
    EXPECT_EQ(anim::eval::boundaries_from_lengths(l), bounds[c]);
  }

  auto r = anim::eval::transition_jerk(views, bounds, 30, 0.016383045);
  ASSERT_TRUE(r.ok()) << r.message();
  const auto win = load("window_index.npy").to_int64();
  ASSERT_EQ(r->windows.size(), 9u);
  for (size_t w = 0; w < 9; ++w) {
    EXPECT_EQ(r->windows[w].composition, win[w * 3 + 0]);
    EXPECT_EQ(r->windows[w].first_frame, win[w * 3 + 1]);
    EXPECT_EQ(r->windows[w].tau, win[w * 3 + 2]);
  }
  const auto pw = load("jerk_per_window.npy");
  ASSERT_EQ(pw.shape, (std::vector<int64_t>{9, 27}));
  for (size_t w = 0; w < 9; ++w) {
    ASSERT_EQ(r->per_window[w].size(), 27u);
    for (size_t k = 0; k < 27; ++k) EXPECT_NEAR(r->per_window[w][k], pw.at(w * 27 + k), 1e-6);
  }
  const auto curve = load("jerk_curve.npy");
  ASSERT_EQ(r->curve.size(), 27u);
  for (size_t k = 0; k < 27; ++k) EXPECT_NEAR(r->curve[k], curve.at(k), 1e-6);
  const double pj = load("PJ.npy").at(0);
  const double auj = load("AUJ.npy").at(0);
  EXPECT_NEAR(r->pj, pj, 1e-5 * std::fabs(pj));
  EXPECT_NEAR(r->auj, auj, 1e-5 * std::fabs(auj));
  EXPECT_NEAR(pj, 0.062290177, 1e-8);  // the number the fixture README states
}

TEST(Jerk, CubicTrajectoryHasConstantJerk) {
  // x = t^3 * 1e-3: third difference is 6e-3 everywhere; joint 1 is static, so the max is joint 0.
  const int64_t T = 10, J = 2;
  std::vector<float> p(T * J * 3, 0.0f);
  for (int64_t t = 0; t < T; ++t) p[t * J * 3 + 0] = 1e-3f * static_cast<float>(t * t * t);
  const auto j = anim::eval::jerk_per_frame(p.data(), T, J);
  ASSERT_EQ(j.size(), 7u);
  for (double v : j) EXPECT_NEAR(v, 6e-3, 1e-6);
  EXPECT_NEAR(anim::eval::to_m_per_s3(j[0], 30.0), 6e-3 * 27000.0, 1e-2);
  EXPECT_NEAR(anim::eval::to_m_per_frame3(162.0, 30.0), 6e-3, 1e-9);
}

TEST(Jerk, L1OverAxesAndMaxOverJoints) {
  // A single step of +a on x and -b on z at frame 3 of joint 1; L1 must add |a|+|b|.
  const int64_t T = 4, J = 2;
  std::vector<float> p(T * J * 3, 0.0f);
  p[3 * J * 3 + 3 + 0] = 0.5f;
  p[3 * J * 3 + 3 + 2] = -0.25f;
  p[3 * J * 3 + 0] = 0.1f;  // joint 0 smaller
  const auto j = anim::eval::jerk_per_frame(p.data(), T, J);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_NEAR(j[0], 0.75, 1e-7);
}

TEST(Jerk, RejectsWindowsOutsideTheComposition) {
  std::vector<float> p(40 * 22 * 3, 0.0f);
  std::vector<anim::eval::JointsView> v{{p.data(), 40, 22}};
  auto r = anim::eval::transition_jerk(v, {{10}});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), anim::Errc::kOutOfRange);
  EXPECT_NE(r.message().find("boundary 10"), std::string::npos) << r.message();
  EXPECT_FALSE(anim::eval::transition_jerk(v, {{}}).ok());
  EXPECT_FALSE(anim::eval::transition_jerk(v, {{20}, {20}}).ok());
  EXPECT_TRUE(anim::eval::transition_jerk(v, {{20}}).ok());
  EXPECT_TRUE(anim::eval::jerk_per_frame(p.data(), 3, 22).empty());
}

}  // namespace
