// The closed-form stopping plan (braking::brake_end) against a plain frame-by-frame run of the
// same braking feedback, written independently here (g by its defining sum, g^-1 by bisection):
// same stop position, same safe/unsafe verdict, over random states, limits and rates.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "runtime/safety/braking.hpp"

namespace anim::safety {
namespace {

using braking::Lim;

// g(a) = sum_{i>=0} max(|a| - i*delta, 0) * sign(a), summed term by term.
double g_sum(double a, double delta) {
  double s = 0.0;
  for (double t = std::fabs(a); t > 0.0; t -= delta) s += t;
  return a < 0.0 ? -s : s;
}

struct RefRun {
  double p_end = 0.0;
  bool ok = true;
  double margin = 1e300;  // closest approach to a violated or nearly violated limit (relative)
  int frames = 0;
};

// Frame-by-frame beta: the acceleration from which a full-jerk ramp to zero lands on v = 0,
// clamped to one frame's jerk and to amax.
RefRun reference(double p, double v, double a, const Lim& l) {
  RefRun r;
  auto visit = [&](double pp, double vv) {
    r.margin = std::min(r.margin, (l.vmax - std::fabs(vv)) / l.vmax);
    if (l.has_pos) {
      const double span = l.pmax - l.pmin;
      r.margin = std::min(r.margin, std::min(pp - l.pmin, l.pmax - pp) / span);
    }
    if (std::fabs(vv) > l.vmax * (1 + 1e-12)) r.ok = false;
    if (l.has_pos && (pp < l.pmin - l.ptol || pp > l.pmax + l.ptol)) r.ok = false;
  };
  visit(p, v);
  for (int k = 0; k < 2000000; ++k) {
    if (std::fabs(v) <= 1e-11 * l.vmax && std::fabs(a) <= 1e-9 * l.amax) break;
    const double y = -v / l.h;
    const double lo = std::max(-l.amax, a - l.delta), hi = std::min(l.amax, a + l.delta);
    double an;
    if (y <= g_sum(lo, l.delta)) {
      an = lo;
    } else if (y >= g_sum(hi, l.delta)) {
      an = hi;
    } else {
      double x0 = lo, x1 = hi;
      for (int it = 0; it < 200 && x1 - x0 > 1e-15 * (1 + std::fabs(x0)); ++it) {
        const double m = 0.5 * (x0 + x1);
        (g_sum(m, l.delta) < y ? x0 : x1) = m;
      }
      an = 0.5 * (x0 + x1);
    }
    a = an;
    v += a * l.h;
    p += v * l.h;
    visit(p, v);
    ++r.frames;
  }
  r.p_end = p;
  return r;
}

Lim make_lim(double pmin, double pmax, double vmax, double amax, double jmax, double h) {
  Lim l{};
  l.pmin = pmin;
  l.pmax = pmax;
  l.vmax = vmax;
  l.amax = amax;
  l.delta = jmax * h;
  l.h = h;
  l.has_pos = true;
  l.ptol = 1e-12 * (1 + std::max(-pmin, pmax));
  l.inv_h = 1 / h;
  l.inv_delta = 1 / l.delta;
  return l;
}

TEST(SafetyBraking, ClosedFormMatchesFrameByFrameRun) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double rates[] = {20.0, 50.0, 100.0, 333.0, 1000.0, 4000.0};
  int compared = 0, unsafe = 0, long_runs = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const double h = 1.0 / rates[trial % 6];
    const double vmax = 0.5 + 30 * u(rng), amax = 5 + 100 * u(rng), jmax = 50 + 3000 * u(rng);
    const Lim l = make_lim(-1 - 5 * u(rng), 1 + 5 * u(rng), vmax, amax, jmax, h);
    // Mostly fast states with a large acceleration of either sign: the long plans.
    double v = vmax * (2 * u(rng) - 1) * (trial % 4 == 0 ? 1.0 : 0.3 + 0.7 * u(rng));
    double a = amax * (2 * u(rng) - 1);
    double p = l.pmin + (l.pmax - l.pmin) * u(rng);
    if (trial % 3 == 0) {
      // Heading for a limit while already accelerating away from it: the closest approach is
      // inside the first (ramp) phase, not at a phase end.
      const double sgn = u(rng) < 0.5 ? 1.0 : -1.0;
      v = -sgn * std::fabs(v);
      a = sgn * std::fabs(a);
      const double reach = v * v / (2 * std::max(std::fabs(a), 1e-3 * amax));
      p = (sgn > 0 ? l.pmin : l.pmax) + sgn * std::min(2 * reach * u(rng), l.pmax - l.pmin);
    }
    const RefRun ref = reference(p, v, a, l);
    bool ok = false;
    const double end = braking::brake_end(p, v, a, l, ok);
    const double scale = 1e-9 * (1 + std::fabs(ref.p_end - p));
    ASSERT_NEAR(end, ref.p_end, scale) << "trial " << trial << " h " << h << " p " << p << " v "
                                       << v << " a " << a << " frames " << ref.frames;
    if (std::fabs(ref.margin) > 1e-7) {
      ASSERT_EQ(ok, ref.ok) << "trial " << trial << " margin " << ref.margin;
      ++compared;
      unsafe += ref.ok ? 0 : 1;
    }
    if (ref.frames > 50) ++long_runs;
  }
  // The sample must exercise both verdicts and long (high-rate) plans, or it proves little.
  EXPECT_GT(compared, 2900);
  EXPECT_GT(unsafe, 300);
  EXPECT_LT(unsafe, compared - 300);
  EXPECT_GT(long_runs, 500);
}

TEST(SafetyBraking, VisitedFramesInsideAPhaseAreChecked) {
  // Moving down fast just above pmin with a large upward acceleration: beta ramps that
  // acceleration down, v crosses zero inside the ramp and the position dips ~0.05 below its start
  // before coming back up. Both ends of the ramp are inside the limits (start -0.965, end of
  // the ramp -0.986), only the dip (-1.013) is not.
  const double h = 1e-3;
  const Lim l = make_lim(-1, 1, 10, 50, 500, h);
  const double p0 = -1 + 0.035, v0 = -2.0, a0 = 50.0;
  const RefRun ref = reference(p0, v0, a0, l);
  bool ok = true;
  braking::brake_end(p0, v0, a0, l, ok);
  EXPECT_FALSE(ref.ok);
  EXPECT_EQ(ok, ref.ok);
  // Same start, enough room: safe.
  const RefRun ref2 = reference(p0 + 0.1, v0, a0, l);
  braking::brake_end(p0 + 0.1, v0, a0, l, ok);
  EXPECT_TRUE(ref2.ok);
  EXPECT_EQ(ok, ref2.ok);
}

}  // namespace
}  // namespace anim::safety
