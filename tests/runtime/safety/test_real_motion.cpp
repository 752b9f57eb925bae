// Real motion through the limiter: joint-angle trajectories derived from real mocap joint
// positions (the HumanML3D sample clip, 22 joints, 20 fps, AMASS-derived) must pass through
// unchanged when the limits are generous, and with limits tighter than the motion the output
// must stay close (bounded lag/error) while respecting every limit.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "limit_checker.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/safety/jerk_monitor.hpp"
#include "runtime/safety/limiter.hpp"

namespace anim::safety {
namespace {

// [T][29] angles: 16 interior flexion angles along the HumanML3D kinematic chains and 13 bone
// elevations (angle of the bone above the horizontal) -- both bounded, no wrap-around.
std::vector<std::vector<double>> angles_from_positions(const std::vector<float>& xyz, int T) {
  const int J = 22;
  const std::vector<std::vector<int>> chains = {{0, 2, 5, 8, 11},
                                                {0, 1, 4, 7, 10},
                                                {0, 3, 6, 9, 12, 15},
                                                {9, 14, 17, 19, 21},
                                                {9, 13, 16, 18, 20}};
  auto P = [&](int t, int j) {
    const float* q = &xyz[static_cast<std::size_t>((t * J + j) * 3)];
    return Eigen::Vector3d(q[0], q[1], q[2]);
  };
  std::vector<std::vector<double>> out(static_cast<std::size_t>(T));
  for (int t = 0; t < T; ++t) {
    auto& row = out[static_cast<std::size_t>(t)];
    for (const auto& c : chains) {
      for (std::size_t k = 1; k + 1 < c.size(); ++k) {
        const Eigen::Vector3d a = (P(t, c[k - 1]) - P(t, c[k])).normalized();
        const Eigen::Vector3d b = (P(t, c[k + 1]) - P(t, c[k])).normalized();
        row.push_back(std::atan2(a.cross(b).norm(), a.dot(b)));  // well-conditioned near 0/pi
      }
    }
    for (const auto& c : chains) {
      for (std::size_t k = 0; k + 1 < c.size() && row.size() < 29; ++k) {
        const Eigen::Vector3d d = (P(t, c[k + 1]) - P(t, c[k])).normalized();
        row.push_back(std::atan2(d.y(), std::hypot(d.x(), d.z())));
      }
    }
  }
  return out;
}

struct Maxima {
  double v = 0, a = 0, j = 0;
};

Maxima maxima(const std::vector<std::vector<double>>& x, double h) {
  Maxima m;
  for (std::size_t t = 3; t < x.size(); ++t) {
    for (std::size_t i = 0; i < x[t].size(); ++i) {
      const double v = (x[t][i] - x[t - 1][i]) / h;
      const double a = (x[t][i] - 2 * x[t - 1][i] + x[t - 2][i]) / (h * h);
      const double j = (x[t][i] - 3 * x[t - 1][i] + 3 * x[t - 2][i] - x[t - 3][i]) / (h * h * h);
      m.v = std::max(m.v, std::fabs(v));
      m.a = std::max(m.a, std::fabs(a));
      m.j = std::max(m.j, std::fabs(j));
    }
  }
  return m;
}

struct Result {
  double max_err = 0, rms_err = 0;
  std::uint64_t interventions = 0;
};

// Runs the clip through a limiter whose limits are `scale` times the clip's own maxima.
Result run(const std::vector<std::vector<double>>& x, double h, double scale) {
  const Maxima m = maxima(x, h);
  const std::size_t n = x[0].size();
  auto limits = testing::make_limits(n, -M_PI, M_PI, scale * m.v, scale * m.a, scale * m.j);
  Limiter lim;
  EXPECT_TRUE(lim.configure(limits, h).is_ok());
  // The clip starts moving; seed the state with the clip's first frame, at rest, and skip the
  // first 3 frames in the comparison (the clip's own start is not at rest).
  lim.reset(x[0].data());
  testing::LimitChecker chk(limits, h);
  chk.start(x[0]);
  Result r;
  double sq = 0;
  int cnt = 0;
  for (std::size_t t = 1; t < x.size(); ++t) {
    const auto info = lim.step(x[t].data());
    r.interventions += info.interventions;
    EXPECT_TRUE(chk.check(lim.positions(), lim.velocities(), lim.accelerations())) << "frame " << t;
    if (t < 8) continue;
    for (std::size_t i = 0; i < n; ++i) {
      const double e = std::fabs(lim.positions()[i] - x[t][i]);
      r.max_err = std::max(r.max_err, e);
      sq += e * e;
      ++cnt;
    }
  }
  r.rms_err = std::sqrt(sq / cnt);
  return r;
}

class RealMotion : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string path =
        std::string(ANIM_SHARED_DIR) + "/data/humanml3d-sample/new_joints_012314.npy";
    if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
    auto arr = npy::read(path);
    ASSERT_TRUE(arr.ok()) << arr.message();
    ASSERT_EQ(arr->shape.size(), 3u);
    const int T = static_cast<int>(arr->shape[0]);
    x_ = angles_from_positions(arr->to_float(), T);
    ASSERT_EQ(x_[0].size(), 29u);
  }
  std::vector<std::vector<double>> x_;
  const double h_ = 1.0 / 20.0;
};

TEST_F(RealMotion, GenerousLimitsPassThroughUnchanged) {
  // Limits equal to what the motion itself needs: after catching up from rest (the clip starts
  // in motion; frames < 8 are not compared) the output equals the input -- zero added lag.
  const Result r = run(x_, h_, 1.0);
  std::printf(
      "real motion, limits 1x clip maxima: max err %.3g rad, rms %.3g rad, interventions %llu\n",
      r.max_err, r.rms_err, static_cast<unsigned long long>(r.interventions));
  EXPECT_LT(r.max_err, 1e-9);
}

TEST_F(RealMotion, TightLimitsStayCloseWithBoundedLag) {
  // Limits at 0.8x what the clip uses: the limiter must act (the clip has single-frame angle
  // changes of ~0.5 rad that it cannot follow), yet stay close on average and recover.
  const Result r = run(x_, h_, 0.8);
  std::printf(
      "real motion, limits 0.8x clip maxima: max err %.3g rad, rms %.3g rad, interventions %llu\n",
      r.max_err, r.rms_err, static_cast<unsigned long long>(r.interventions));
  EXPECT_GT(r.max_err, 1e-3);  // it did have to deviate
  EXPECT_LT(r.max_err, 0.3);
  EXPECT_LT(r.rms_err, 0.01);
}

TEST_F(RealMotion, PaperJerkOfTheAngleStream) {
  // Reports the PJ-style jerk of real joint-angle motion (rad/frame^3 at 20 fps), the kind of
  // number safety.monitor.reference_per_frame3 expects. Sanity: finite, small, non-zero.
  JerkMonitor m;
  JerkMonitorParams p;
  p.window_frames = static_cast<int>(x_.size());
  ASSERT_TRUE(m.configure(29, h_, p).is_ok());
  JerkSample s;
  for (const auto& row : x_) s = m.update(row.data());
  std::printf("real joint-angle stream: mean per-frame jerk %.4g, peak %.4g rad/frame^3 (20 fps)\n",
              s.window_mean, s.pj);
  EXPECT_GT(s.window_mean, 0.0);
  EXPECT_LT(s.pj, 10.0);  // this clip is vigorous: single-frame angle changes of 0.5 rad
}

}  // namespace
}  // namespace anim::safety
