// filter_trajectory: the offline path the `motion safety filter` command uses.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "limit_checker.hpp"
#include "runtime/safety/offline_filter.hpp"

namespace anim::safety {
namespace {

TEST(SafetyOfflineFilter, LimitsAStepAndPassesSmoothMotion) {
  SafetyParams p;
  p.joints = testing::make_limits(2);
  p.rate_hz = 50;
  const int T = 200;
  std::vector<float> in(T * 2);
  for (int t = 0; t < T; ++t) {
    in[t * 2 + 0] = t < 50 ? 0.0f : 0.8f;                                    // step
    in[t * 2 + 1] = float(0.3 * (1 - std::cos(2 * M_PI * 0.5 * t / 50.0)));  // smooth, from rest
  }
  in[120 * 2 + 0] = std::numeric_limits<float>::quiet_NaN();
  std::vector<float> out;
  auto r = filter_trajectory(p, in.data(), T, out);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->frames, T);
  EXPECT_EQ(r->nonfinite_targets, 1u);
  EXPECT_GT(r->in.max_abs_v, 30.0);  // the step: 0.8 rad in one frame
  EXPECT_LE(r->out.max_abs_v, 2.0 * 1.001);
  EXPECT_LE(r->out.max_abs_j, 400.0 * 1.01 + 1.0);  // + float32 rounding of the output
  EXPECT_NEAR(out[(T - 1) * 2 + 0], 0.8f, 1e-5);
  double dev = 0;
  for (int t = 0; t < T; ++t)
    dev = std::max(dev, double(std::fabs(out[t * 2 + 1] - in[t * 2 + 1])));
  EXPECT_LT(dev, 1e-6);
  EXPECT_GT(r->in.pj, r->out.pj);
}

TEST(SafetyOfflineFilter, RejectsInvalidParams) {
  SafetyParams p;  // no joints
  std::vector<float> out;
  EXPECT_FALSE(filter_trajectory(p, nullptr, 0, out).ok());
}

}  // namespace
}  // namespace anim::safety
