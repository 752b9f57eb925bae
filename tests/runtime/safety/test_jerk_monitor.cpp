// The online PJ monitor must agree with the paper's offline definition (flowmdm-reference 5.1):
// third forward difference per frame, L1 over a joint's components, max over joints, peak
// over the window.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "runtime/safety/jerk_monitor.hpp"

namespace anim::safety {
namespace {

// Offline reference: jerk curve of a [T][J][C] sequence, computed independently.
std::vector<double> offline_jerk(const std::vector<double>& x, int T, int J, int C) {
  std::vector<double> out;
  for (int t = 3; t < T; ++t) {
    double best = 0;
    for (int j = 0; j < J; ++j) {
      double l1 = 0;
      for (int c = 0; c < C; ++c) {
        auto at = [&](int tt) { return x[(tt * J + j) * C + c]; };
        const double v2 = at(t) - at(t - 1), v1 = at(t - 1) - at(t - 2), v0 = at(t - 2) - at(t - 3);
        const double a1 = v2 - v1, a0 = v1 - v0;
        l1 += std::fabs(a1 - a0);
      }
      best = std::max(best, l1);
    }
    out.push_back(best);
  }
  return out;
}

TEST(SafetyJerkMonitor, MatchesOfflinePaperDefinition) {
  const int T = 80, J = 22, C = 3, W = 30;
  std::mt19937 rng(3);
  std::normal_distribution<double> n01(0, 1);
  std::vector<double> x(T * J * C);
  for (int t = 0; t < T; ++t)
    for (int k = 0; k < J * C; ++k) x[t * J * C + k] = std::sin(0.1 * t + k) + 0.01 * n01(rng);
  JerkMonitorParams p;
  p.window_frames = W;
  p.components_per_joint = C;
  JerkMonitor m;
  ASSERT_TRUE(m.configure(J, 1.0 / 20.0, p).is_ok());
  const auto ref = offline_jerk(x, T, J, C);
  for (int t = 0; t < T; ++t) {
    const JerkSample s = m.update(&x[t * J * C]);
    if (t < 3) {
      EXPECT_FALSE(s.valid);
      continue;
    }
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.jerk, ref[t - 3], 1e-12);
    EXPECT_NEAR(s.jerk_physical, ref[t - 3] * 8000.0, 1e-8);  // / dt^3 at 20 fps
    double pk = 0;
    for (int k = std::max(0, t - 3 - W + 1); k <= t - 3; ++k) pk = std::max(pk, ref[k]);
    EXPECT_NEAR(s.pj, pk, 1e-12) << "frame " << t;
  }
}

TEST(SafetyJerkMonitor, CubicHasConstantJerkAndQuadraticNone) {
  JerkMonitorParams p;
  JerkMonitor m;
  ASSERT_TRUE(m.configure(2, 0.02, p).is_ok());
  JerkSample s;
  for (int t = 0; t < 10; ++t) {
    const double x[2] = {0.5 * t * t, 2.0 * t * t * t};  // jerk 0 and 12 per frame^3
    s = m.update(x);
  }
  EXPECT_NEAR(s.jerk, 12.0, 1e-9);
  EXPECT_EQ(s.worst_joint, 1);
  EXPECT_NEAR(s.jerk_physical, 12.0 / (0.02 * 0.02 * 0.02), 1e-3);
}

TEST(SafetyJerkMonitor, ThresholdIsAMultipleOfTheReferenceRescaledToOurRate) {
  JerkMonitorParams p;
  p.reference_per_frame3 = 0.016383045;  // Babel j_avg-like value at 30 fps
  p.reference_fps = 30.0;
  p.threshold_multiple = 2.0;
  JerkMonitor m;
  ASSERT_TRUE(m.configure(1, 1.0 / 60.0, p).is_ok());
  // Same physical jerk at twice the rate is 8x smaller per frame^3.
  EXPECT_NEAR(m.threshold(), 2.0 * 0.016383045 / 8.0, 1e-15);
  // A step violates, smooth motion does not.
  JerkSample s;
  for (int t = 0; t < 10; ++t) {
    const double x = 0.001 * t;
    s = m.update(&x);
  }
  EXPECT_FALSE(s.violation);
  const double jump = 1.0;
  s = m.update(&jump);
  EXPECT_TRUE(s.violation);
  EXPECT_EQ(m.violations(), 1u);
}

TEST(SafetyJerkMonitor, NonFiniteInputResetsHistory) {
  JerkMonitor m;
  ASSERT_TRUE(m.configure(1, 0.02, JerkMonitorParams{}).is_ok());
  for (int t = 0; t < 5; ++t) {
    const double x = t;
    m.update(&x);
  }
  const double bad = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(m.update(&bad).valid);
  const double x = 1.0;
  EXPECT_FALSE(m.update(&x).valid);
}

TEST(SafetyJerkMonitor, RejectsBadConfig) {
  JerkMonitor m;
  JerkMonitorParams p;
  p.window_frames = 0;
  EXPECT_FALSE(m.configure(1, 0.02, p).is_ok());
  EXPECT_FALSE(m.configure(0, 0.02, JerkMonitorParams{}).is_ok());
  EXPECT_FALSE(m.configure(1, -1.0, JerkMonitorParams{}).is_ok());
}

}  // namespace
}  // namespace anim::safety
