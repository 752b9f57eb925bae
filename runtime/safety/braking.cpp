// Stopping plan of beta in O(1) per joint.
//
// Phases of a beta run. Take the orientation in which beta first drives the acceleration down
// (the other one is the mirror image: beta is odd in (p, v, a) and the limits mirror with it):
//   1. ramp:      a falls by delta every frame while the braking curve is out of reach;
//   2. one frame clamped to -amax, if the ramp got there first;
//   3. saturated: a = -amax while |v| > h*g(amax) (too fast to start the final ramp yet);
//   4. at most one more frame at -amax;
//   5. on the curve: a rises by delta per frame to 0 and v lands exactly on 0.
// The order is forced: while ramping down, the quantity T deciding "still ramping" (below) never
// increases, and after a ramp-down frame y = -v/h stays below g(hi) (g(x) - x <= g(x + delta)),
// so beta never turns into a ramp up. Every phase is an arithmetic progression in a, so v and p
// are sums of polynomials in the frame count and each phase is one closed-form jump; the extreme
// velocity and positions inside a phase are at its ends or where v changes sign (a root of a
// quadratic in the frame index), so checking those frames is checking every frame.
#include "runtime/safety/braking.hpp"

namespace anim::safety::braking {
namespace {

// The first ramp frame is stepped like any other frame: most ramps at 20-100 Hz are one or two
// frames long, and one plain frame is cheaper than the closed form (measured, not needed for
// correctness; both follow the same beta).
constexpr int kSteppedRampFrames = 1;
// Phases 1-5 need at most 6 passes of the loop below; rounding at a phase border can add one
// repeat per border. More than this is not a beta run we understand: reported unsafe.
constexpr int kMaxJumps = 12 + kSteppedRampFrames;

// Phase 1 in the orientation where a falls (s = +1 keeps coordinates, s = -1 mirrors them).
// Precondition (what made beta ramp): a - delta > -amax and v + h*g(a - delta) > 0.
// Advances (p, v, a) to the end of the ramp; returns false if a visited frame broke a limit.
bool ramp(double& p, double& v, double& a, double s, const Lim& l) noexcept {
  const double d = l.delta, h = l.h;
  const double p0 = s * p, v0 = s * v, a0 = s * a;
  const double c = a0 * l.inv_delta;
  const double F = floor_any(c), phi = c - F;
  // After k frames a_k = a0 - k*d; beta keeps ramping while a_k - d > -amax ...
  const double k_amax = ceil_any((a0 + l.amax) * l.inv_delta - 1.0);
  // ... and while T(k) = v_k + h*g(a_k - d) > 0 (the full-jerk ramp to zero started after one
  // more ramp frame would still end with v > 0). While a_k - d >= 0 that ramp is the ramp beta is
  // already on, so T(k) = T(0) > 0 for k < F = floor(a0/d). For k >= F, b = a_k - d < 0 has
  // n = k - F extra terms and |b| = d*(n + 1 - phi), so g(b) = -d*(n+1)*(n/2 + 1 - phi); with
  // v_k = v0 + h*(k*a0 - d*k*(k+1)/2) this gives T/(h*d) = -n^2 - 2*(1 - phi)*n + C0, and the
  // ramp ends at the first integer n >= max(0, -F) past the positive root.
  const double b = 1.0 - phi;
  const double C0 = v0 * l.inv_h * l.inv_delta + F * (0.5 * F + phi - 0.5) - b;
  const double n_min = F < 0.0 ? -F : 0.0;
  double n = n_min;
  const double disc = b * b + C0;
  if (disc > 0.0) n = std::max(n_min, ceil_any(std::sqrt(disc) - b));
  // Beta's own comparison said "ramp", so at least one frame even if rounding says otherwise.
  const double K = std::max(1.0, std::min(k_amax, n + F));

  auto vel_at = [&](double k) noexcept { return v0 + h * (k * a0 - d * k * (k + 1.0) * 0.5); };
  auto pos_at = [&](double k) noexcept {
    const double s1 = k * (k + 1.0) * 0.5, s2 = s1 * (k + 2.0) * (1.0 / 3.0);
    return p0 + h * (k * v0 + h * (a0 * s1 - d * s2));
  };
  // v_k - v_{k-1} = h*a_k >= 0 exactly for k <= c, so v peaks at k = F and is smallest at an end.
  const double v1 = vel_at(1.0), vK = vel_at(K);
  bool ok = vel_ok(v1, l) && vel_ok(vK, l) && vel_ok(vel_at(std::clamp(F, 1.0, K)), l);
  if (l.has_pos) {
    const double lo = s > 0.0 ? l.pmin : -l.pmax, hi = s > 0.0 ? l.pmax : -l.pmin;
    auto in = [&](double x) noexcept { return x >= lo - l.ptol && x <= hi + l.ptol; };
    ok = ok && in(pos_at(1.0)) && in(pos_at(K));
    // p_k - p_{k-1} = h*v_k, so p turns only where v changes sign: around the real roots of the
    // concave v(k) = v0 + h*((a0 - d/2)*k - d*k^2/2). Concave and >= 0 at both ends means >= 0 in
    // between (p monotone, ends checked above), the usual case.
    const double q = a0 - 0.5 * d;
    const double dq = q * q + 2.0 * d * v0 * l.inv_h;
    if (ok && std::min(v1, vK) < 0.0 && dq >= 0.0) {
      const double sq = std::sqrt(dq);
      for (const double r : {(q - sq) * l.inv_delta, (q + sq) * l.inv_delta}) {
        const double kf = floor_any(r);
        for (const double k : {kf, kf + 1.0}) {
          if (k > 1.0 && k < K && !in(pos_at(k))) ok = false;
        }
      }
    }
  }
  p = s * pos_at(K);
  v = s * vel_at(K);
  a = s * std::max(-l.amax, a0 - K * d);  // >= -amax by the choice of K, up to rounding
  return ok;
}

}  // namespace

double brake_end(double p, double v, double a, const Lim& l, bool& ok) noexcept {
  ok = vel_ok(v, l) && pos_ok(p, l) && std::fabs(a) <= l.amax * (1.0 + kVelTol);
  const double h = l.h;
  // g(amax): the velocity a full-jerk ramp from amax to zero adds, divided by h.
  const double n_a = ramp_terms(l.amax, l.inv_delta);
  const double g_amax = (n_a + 1.0) * l.amax - l.delta * n_a * (n_a + 1.0) * 0.5;
  int stepped_ramp_frames = 0;
  for (int it = 0; it < kMaxJumps; ++it) {
    // Phase 3: saturated braking (a = -amax against v > 0, or mirrored) lasts until a full-jerk
    // ramp from amax lands at v = 0, i.e. until |v| <= h*g(amax). |v| falls and p is monotone
    // there, so checking the end point suffices.
    if (std::fabs(a) >= l.amax && a * v < 0.0 && std::fabs(v) > h * g_amax) {
      const double s = v > 0.0 ? 1.0 : -1.0;
      const double steps = ceil_any((std::fabs(v) - h * g_amax) / (l.amax * h)) - 1.0;
      if (steps >= 1.0) {
        const double dv = l.amax * h;
        p += s * h * (steps * std::fabs(v) - dv * steps * (steps + 1.0) * 0.5);
        v -= s * steps * dv;
        if (!pos_ok(p, l)) ok = false;
        continue;
      }
    }
    // Beta's decision, spelled out as in backup_accel() (same comparisons, same result).
    const double y = -v * l.inv_h;
    const double lo = std::max(-l.amax, a - l.delta);
    const double hi = std::min(l.amax, a + l.delta);
    double an;
    bool on_curve = false;
    if (y < gfun(lo, l.delta, l.inv_delta)) {
      if (lo > -l.amax && ++stepped_ramp_frames > kSteppedRampFrames) {  // phase 1, falling
        if (!ramp(p, v, a, 1.0, l)) ok = false;
        continue;
      }
      an = lo;
    } else if (y > gfun(hi, l.delta, l.inv_delta)) {
      if (hi < l.amax && ++stepped_ramp_frames > kSteppedRampFrames) {  // phase 1, rising
        if (!ramp(p, v, a, -1.0, l)) ok = false;
        continue;
      }
      an = hi;
    } else {
      on_curve = true;
      an = std::clamp(ginv(y, l.delta), lo, hi);
    }
    const double vn = v + an * h;
    const double pn = p + vn * h;
    // Keep going after a violation so the stop position stays meaningful for the tracker.
    if (!vel_ok(vn, l) || !pos_ok(pn, l)) ok = false;
    if (on_curve) {
      // Phase 5: accelerations an - s*i*delta (i = 1..n), then 0; v goes monotonically to 0,
      // so the end position is the extreme one.
      const double s = an > 0.0 ? 1.0 : (an < 0.0 ? -1.0 : 0.0);
      const double n = ramp_terms(std::fabs(an), l.inv_delta);
      const double sum_a =
          an * n * (n + 1.0) * 0.5 - s * l.delta * n * (n + 1.0) * (n + 2.0) * (1.0 / 6.0);
      const double pend = pn + h * (n * vn + h * sum_a);
      ok = ok && pos_ok(pend, l);
      return pend;
    }
    p = pn;
    v = vn;
    a = an;
  }
  ok = false;  // more jumps than the phase structure allows: treat as unsafe (never optimistic)
  return p;
}

}  // namespace anim::safety::braking
