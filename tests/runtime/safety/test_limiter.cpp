// Fault injection on the limiter alone: whatever the targets, every frame must respect every
// limit (checked on the positions' finite differences), and reachable targets must be reached.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>

#include "limit_checker.hpp"
#include "runtime/safety/limiter.hpp"

namespace anim::safety {
namespace {

using testing::LimitChecker;
using testing::make_limits;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct RunLog {
  int frames = 0;
  std::uint64_t interventions = 0, fallbacks = 0, nonfinite = 0, clamps = 0;
  std::vector<std::vector<double>> pos;  // [frame][joint]
};

// Drives `lim` for `frames` frames with targets from gen(frame, joint) and checks every frame.
RunLog drive(Limiter& lim, LimitChecker& chk, int frames,
             const std::function<double(int, std::size_t)>& gen) {
  RunLog r;
  std::vector<double> tgt(lim.size());
  for (int f = 0; f < frames; ++f) {
    for (std::size_t i = 0; i < lim.size(); ++i) tgt[i] = gen(f, i);
    const auto info = lim.step(tgt.data());
    r.interventions += info.interventions;
    r.fallbacks += info.fallbacks;
    r.nonfinite += info.nonfinite_targets;
    r.clamps += info.clamped_targets;
    if (!chk.check(lim.positions(), lim.velocities(), lim.accelerations())) {
      ADD_FAILURE() << "limit violated at frame " << f;
      break;
    }
    r.pos.emplace_back(lim.positions().begin(), lim.positions().end());
    ++r.frames;
  }
  return r;
}

struct Fixture {
  std::vector<JointLimits> limits;
  double dt;
  Limiter lim;
  LimitChecker chk;
  Fixture(std::size_t n, double dt_, std::vector<JointLimits> l = {})
      : limits(l.empty() ? make_limits(n) : l), dt(dt_), chk(limits, dt_) {
    EXPECT_TRUE(lim.configure(limits, dt).is_ok());
    std::vector<double> zero(limits.size(), 0.0);
    lim.reset(zero.data());
    chk.start(zero);
  }
};

TEST(SafetyLimiter, ConfigureRejectsMissingLimits) {
  auto l = make_limits(2);
  l[1].has_jerk_limits = false;
  Limiter lim;
  const Status st = lim.configure(l, 0.02);
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("j1"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("max_jerk"), std::string::npos) << st.message();
  EXPECT_FALSE(lim.configure(make_limits(2), 0.0).is_ok());
}

TEST(SafetyLimiter, StepIsReachedWithoutViolationOrBigOvershoot) {
  Fixture fx(3, 0.02);
  // 0 -> 0.8 rad step (the limits need ~0.5 s for it).
  RunLog r = drive(fx.lim, fx.chk, 150, [](int, std::size_t i) { return 0.8 - 0.3 * double(i); });
  ASSERT_EQ(r.frames, 150);
  EXPECT_EQ(r.fallbacks, 0u);
  for (std::size_t i = 0; i < 3; ++i) {
    const double goal = 0.8 - 0.3 * double(i);
    EXPECT_NEAR(r.pos.back()[i], goal, 1e-9) << "joint " << i;
    double peak = 0.0;
    for (const auto& p : r.pos) peak = std::max(peak, p[i]);
    EXPECT_LE(peak - goal, 0.02 * std::fabs(goal) + 1e-6) << "overshoot on joint " << i;
  }
  // The velocity limit must actually have been used (the step is large).
  EXPECT_GT(fx.chk.max_abs_jerk(), 0.5 * 400.0);
}

TEST(SafetyLimiter, StepToPositionLimitNeverCrossesIt) {
  Fixture fx(1, 0.01);
  RunLog r = drive(fx.lim, fx.chk, 300, [](int, std::size_t) { return 1.0; });  // exactly max
  EXPECT_NEAR(r.pos.back()[0], 1.0, 1e-9);
  EXPECT_EQ(r.fallbacks, 0u);
}

TEST(SafetyLimiter, NanAndInfTargetsHoldTheLastValidTarget) {
  Fixture fx(2, 0.02);
  RunLog r = drive(fx.lim, fx.chk, 200, [](int f, std::size_t i) {
    if (f < 10) return 0.5;
    if (i == 0) return (f % 2) ? kNaN : kInf;  // joint 0: garbage from frame 10 on
    return f < 100 ? 0.5 : -kInf;
  });
  ASSERT_EQ(r.frames, 200);
  EXPECT_GT(r.nonfinite, 250u);
  EXPECT_NEAR(r.pos.back()[0], 0.5, 1e-9);  // held the last valid target and converged to it
  EXPECT_NEAR(r.pos.back()[1], 0.5, 1e-9);
  EXPECT_EQ(fx.lim.nonfinite_count()[0], 190u);
}

TEST(SafetyLimiter, NanBeforeAnyValidTargetStaysPut) {
  Fixture fx(1, 0.02);
  RunLog r = drive(fx.lim, fx.chk, 20, [](int, std::size_t) { return kNaN; });
  EXPECT_EQ(r.pos.back()[0], 0.0);
}

TEST(SafetyLimiter, FrozenGeneratorConvergesAndStops) {
  Fixture fx(1, 0.02);
  // A sine that freezes mid-motion (the generator hangs and repeats its last frame).
  RunLog r = drive(fx.lim, fx.chk, 400, [](int f, std::size_t) {
    const int g = std::min(f, 57);
    return 0.6 * std::sin(2.0 * M_PI * 0.5 * g * 0.02);
  });
  const double frozen = 0.6 * std::sin(2.0 * M_PI * 0.5 * 57 * 0.02);
  EXPECT_NEAR(r.pos.back()[0], frozen, 1e-9);
  EXPECT_NEAR(fx.lim.velocities()[0], 0.0, 1e-9);
}

TEST(SafetyLimiter, AbsurdTargetsAreClampedIntoTheLimits) {
  Fixture fx(2, 0.02);
  RunLog r = drive(fx.lim, fx.chk, 300, [](int f, std::size_t i) {
    if (i == 0) return f < 150 ? 1e30 : -1e300;
    return (f % 3 == 0) ? 5e6 : -5e6;  // wild alternation outside the range
  });
  ASSERT_EQ(r.frames, 300);
  EXPECT_GT(r.clamps, 500u);
  EXPECT_NEAR(r.pos.back()[0], -1.0, 1e-9);
}

TEST(SafetyLimiter, BurstsOfSteps) {
  Fixture fx(4, 0.02);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.2, 1.2);
  std::vector<double> cur(4, 0.0);
  RunLog r = drive(fx.lim, fx.chk, 600, [&](int f, std::size_t i) {
    // Bursts: 20 frames of new random targets every frame, then 40 quiet frames.
    if (f % 60 < 20 && i == 0) {
      for (auto& c : cur) c = u(rng);
    }
    return cur[i];
  });
  ASSERT_EQ(r.frames, 600);
  EXPECT_EQ(r.fallbacks, 0u);
}

TEST(SafetyLimiter, BrakeStopsWithinLimits) {
  Fixture fx(2, 0.02);
  drive(fx.lim, fx.chk, 12, [](int, std::size_t i) { return i ? -0.9 : 0.9; });
  ASSERT_GT(std::fabs(fx.lim.velocities()[0]), 0.5);  // moving fast
  bool rest = false;
  for (int f = 0; f < 100 && !rest; ++f) {
    rest = fx.lim.brake().at_rest;
    ASSERT_TRUE(fx.chk.check(fx.lim.positions(), fx.lim.velocities(), fx.lim.accelerations()));
  }
  EXPECT_TRUE(rest);
  for (int f = 0; f < 5; ++f) {
    EXPECT_TRUE(fx.lim.hold().at_rest);
    ASSERT_TRUE(fx.chk.check(fx.lim.positions(), fx.lim.velocities(), fx.lim.accelerations()));
  }
  EXPECT_EQ(fx.lim.velocities()[0], 0.0);
}

TEST(SafetyLimiter, StartOutsideTheLimitsMovesBackInAndNeverFurtherOut) {
  Fixture fx(1, 0.02);
  double start = 1.3;  // 0.3 rad beyond max
  fx.lim.reset(&start);
  fx.chk.start(std::vector<double>{start});
  double prev = start;
  std::vector<double> tgt = {2.0};  // asks to go further out: clamped to max
  for (int f = 0; f < 200; ++f) {
    fx.lim.step(tgt.data());
    const double p = fx.lim.positions()[0];
    ASSERT_TRUE(
        fx.chk.check(fx.lim.positions(), fx.lim.velocities(), fx.lim.accelerations(), false));
    EXPECT_LE(p, prev + 1e-12) << "frame " << f << " moved further out";
    prev = p;
  }
  EXPECT_NEAR(fx.lim.positions()[0], 1.0, 1e-9);
}

// Randomised fault injection over many target sequences with fixed seeds.
TEST(SafetyLimiter, RandomisedSequencesNeverViolate) {
  for (unsigned seed = 1; seed <= 40; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double dt = (seed % 3 == 0) ? 0.01 : (seed % 3 == 1 ? 0.02 : 1.0 / 30.0);
    auto limits = make_limits(3, -0.5 - u01(rng), 0.5 + u01(rng), 0.5 + 4 * u01(rng),
                              5 + 50 * u01(rng), 50 + 2000 * u01(rng));
    Fixture fx(3, dt, limits);
    std::vector<double> tgt(3, 0.0);
    RunLog r = drive(fx.lim, fx.chk, 400, [&](int, std::size_t i) {
      const double x = u01(rng);
      if (x < 0.05)
        tgt[i] = -3 + 6 * u01(rng);  // step, maybe out of range
      else if (x < 0.07)
        return kNaN;  // garbage
      else if (x < 0.08)
        return (u01(rng) < 0.5 ? kInf : -kInf);
      else if (x < 0.5)
        tgt[i] += 0.05 * (u01(rng) - 0.5);  // jitter
      return tgt[i];
    });
    ASSERT_EQ(r.frames, 400) << "seed " << seed;
    EXPECT_EQ(r.fallbacks, 0u) << "seed " << seed;
  }
}

// The braking plan is a closed form whose length in frames grows with the rate; at 1 kHz a plan
// spans hundreds of frames, so the same fault injection runs at high rates too.
TEST(SafetyLimiter, RandomisedSequencesAtHighRatesNeverViolate) {
  for (unsigned seed = 1; seed <= 12; ++seed) {
    std::mt19937 rng(100 + seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    const double dt = (seed % 3 == 0) ? 1e-3 : (seed % 3 == 1 ? 2e-3 : 1.0 / 250.0);
    auto limits = make_limits(3, -0.5 - u01(rng), 0.5 + u01(rng), 0.5 + 4 * u01(rng),
                              5 + 50 * u01(rng), 50 + 2000 * u01(rng));
    Fixture fx(3, dt, limits);
    std::vector<double> tgt(3, 0.0);
    RunLog r = drive(fx.lim, fx.chk, 1500, [&](int, std::size_t i) {
      const double x = u01(rng);
      if (x < 0.005)
        tgt[i] = -3 + 6 * u01(rng);  // step, maybe out of range
      else if (x < 0.01)
        return kNaN;
      else if (x < 0.3)
        tgt[i] += 0.01 * (u01(rng) - 0.5);  // jitter
      return tgt[i];
    });
    ASSERT_EQ(r.frames, 1500) << "seed " << seed;
    EXPECT_EQ(r.fallbacks, 0u) << "seed " << seed;
  }
}

TEST(SafetyLimiter, StepAt1kHzIsReachedWithoutOvershoot) {
  Fixture fx(2, 1e-3);
  RunLog r = drive(fx.lim, fx.chk, 1500, [](int, std::size_t i) { return i ? -0.95 : 0.8; });
  ASSERT_EQ(r.frames, 1500);
  EXPECT_EQ(r.fallbacks, 0u);
  EXPECT_NEAR(r.pos.back()[0], 0.8, 1e-9);
  EXPECT_NEAR(r.pos.back()[1], -0.95, 1e-9);
  double peak = 0.0, trough = 0.0;
  for (const auto& p : r.pos) {
    peak = std::max(peak, p[0]);
    trough = std::min(trough, p[1]);
  }
  EXPECT_LE(peak - 0.8, 0.016);
  EXPECT_GE(trough + 0.95, -0.019);
}

// Cruising at max velocity, then brake(): every frame within the limits, and the stop no longer
// than the continuous-time jerk-limited optimum (the O(1) plan must not buy its speed with a
// conservative stopping distance): d = v/2 * (v/amax + amax/jmax) for v >= amax^2/jmax. In the
// backward-difference model the first braking frame's velocity is already the mean over that
// frame, so the same optimal profile covers one frame of cruise less: d_h = d - v*h.
void brake_from_max_velocity(double rate) {
  const double vmax = 20.0, amax = 60.0, jmax = 1500.0;
  auto limits = make_limits(1, -50.0, 50.0, vmax, amax, jmax);
  Fixture fx(1, 1.0 / rate, limits);
  int cruise = 0;
  std::vector<double> tgt = {45.0};
  for (int f = 0; f < 20 * static_cast<int>(rate) && cruise < 5; ++f) {
    fx.lim.step(tgt.data());
    ASSERT_TRUE(fx.chk.check(fx.lim.positions(), fx.lim.velocities(), fx.lim.accelerations()));
    const bool at_vmax = std::fabs(fx.lim.velocities()[0] - vmax) <= 1e-9 * vmax &&
                         std::fabs(fx.lim.accelerations()[0]) <= 1e-9 * amax;
    cruise = at_vmax ? cruise + 1 : 0;
  }
  ASSERT_EQ(cruise, 5) << "never cruised at vmax";
  const double p0 = fx.lim.positions()[0];
  bool rest = false;
  int frames = 0;
  for (; frames < 10 * static_cast<int>(rate) && !rest; ++frames) {
    const auto info = fx.lim.brake();
    EXPECT_EQ(info.fallbacks, 0u);
    rest = info.at_rest;
    ASSERT_TRUE(fx.chk.check(fx.lim.positions(), fx.lim.velocities(), fx.lim.accelerations()))
        << "braking frame " << frames;
  }
  ASSERT_TRUE(rest);
  const double d = fx.lim.positions()[0] - p0;
  const double ideal = 0.5 * vmax * (vmax / amax + amax / jmax);
  const double t_ideal = vmax / amax + amax / jmax;
  std::printf(
      "%.0f Hz: braking from %.0f rad/s took %.4f rad in %d frames (ideal %.4f rad, %.3f s)\n",
      rate, vmax, d, frames, ideal, t_ideal);
  EXPECT_NEAR(d, ideal - vmax / rate, 0.1 * ideal);
  EXPECT_LE(d, ideal);
  EXPECT_LE(frames * (1.0 / rate), 1.1 * t_ideal + 2.0 / rate);

  // Rest to rest over D: the tracker brakes on the plan's stopping distance, so an overestimate
  // would show up as a slow arrival. Optimum D/v + v/amax + amax/jmax (cruise is reached).
  tgt[0] = -40.0;
  const double D = fx.lim.positions()[0] - tgt[0];
  int arrive = -1;
  for (int f = 0; f < 20 * static_cast<int>(rate) && arrive < 0; ++f) {
    fx.lim.step(tgt.data());
    ASSERT_TRUE(fx.chk.check(fx.lim.positions(), fx.lim.velocities(), fx.lim.accelerations()));
    if (std::fabs(fx.lim.positions()[0] - tgt[0]) <= 1e-9 && fx.lim.velocities()[0] == 0.0)
      arrive = f + 1;
  }
  const double t_move = D / vmax + vmax / amax + amax / jmax;
  std::printf("%.0f Hz: %.2f rad rest to rest in %d frames (optimum %.3f s)\n", rate, D, arrive,
              t_move);
  ASSERT_GT(arrive, 0);
  EXPECT_LE(arrive / rate, 1.02 * t_move + 3.0 / rate);
}

TEST(SafetyLimiter, BrakeFromMaxVelocityAt1kHz) { brake_from_max_velocity(1000.0); }
TEST(SafetyLimiter, BrakeFromMaxVelocityAt50Hz) { brake_from_max_velocity(50.0); }

TEST(SafetyLimiter, SmoothFeasibleMotionPassesThroughExactly) {
  Fixture fx(2, 0.02, make_limits(2, -2, 2, 10, 100, 5000));
  // Starts at rest at 0 and stays well inside all limits: output must equal input.
  RunLog r = drive(fx.lim, fx.chk, 300, [](int f, std::size_t i) {
    const double t = f * 0.02;
    return 0.4 * (1 - std::cos(2 * M_PI * (0.3 + 0.2 * double(i)) * t));
  });
  double worst = 0.0;
  for (int f = 0; f < r.frames; ++f) {
    const double t = f * 0.02;
    for (std::size_t i = 0; i < 2; ++i) {
      const double want = 0.4 * (1 - std::cos(2 * M_PI * (0.3 + 0.2 * double(i)) * t));
      worst = std::max(worst, std::fabs(r.pos[f][i] - want));
    }
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(r.interventions, 0u);
}

TEST(SafetyLimiter, TooFastMotionIsSlowedButFollowed) {
  // A 2 Hz, 0.8 rad sine needs ~10 rad/s and ~126 rad/s^2; limits 2 rad/s, 20 rad/s^2. The
  // output must stay within the limits and still oscillate at the target's frequency (it is
  // a bounded, reduced-amplitude oscillation, not necessarily centred on the target's).
  Fixture fx(1, 0.01);
  RunLog r = drive(fx.lim, fx.chk, 500,
                   [](int f, std::size_t) { return 0.8 * std::sin(2 * M_PI * 2.0 * f * 0.01); });
  ASSERT_EQ(r.frames, 500);
  double lo = 1, hi = -1;
  int reversals = 0;
  for (int f = 250; f < 500; ++f) {
    lo = std::min(lo, r.pos[f][0]);
    hi = std::max(hi, r.pos[f][0]);
    const double d1 = r.pos[f][0] - r.pos[f - 1][0], d0 = r.pos[f - 1][0] - r.pos[f - 2][0];
    if ((d1 > 0) != (d0 > 0)) ++reversals;
  }
  EXPECT_GT(hi - lo, 0.2);
  EXPECT_GE(reversals, 8);  // 2.5 s at 2 Hz = 5 periods = 10 reversals
  EXPECT_LE(reversals, 12);
}

}  // namespace
}  // namespace anim::safety
