#pragma once
// The limiter's backup feedback beta (maximal braking) and its stopping plan, per joint, for the
// discrete triple integrator of limiter.hpp. Internal to the safety library; exposed in a header
// so tests can compare the closed forms with a step-by-step run of the same feedback.
//
// beta: with delta = jmax*h, ramping an acceleration a to zero at full jerk adds
//   h * g(a),  g(a) = sum_{i>=0} max(|a| - i*delta, 0) * sign(a)
// to the velocity (g is odd, continuous, strictly increasing). beta picks a* = g^-1(-v/h), the
// acceleration from which a full-jerk ramp to zero lands exactly on v = 0, clamped to what one
// frame's jerk and amax allow.
#include <algorithm>
#include <cmath>

namespace anim::safety::braking {

constexpr double kVelTol = 1e-12;  // relative slack for rounding in |v| <= vmax

// floor/ceil without a libm call (baseline x86-64 has no SSE4.1 roundsd, and these sit in the
// per-plan path). Values here are small step counts; huge ones fall back to libm.
inline double floor_any(double x) noexcept {
  if (!(std::fabs(x) < 4.0e15)) return std::floor(x);
  const double t = static_cast<double>(static_cast<long long>(x));
  return t > x ? t - 1.0 : t;
}
inline double ceil_any(double x) noexcept {
  if (!(std::fabs(x) < 4.0e15)) return std::ceil(x);
  const double t = static_cast<double>(static_cast<long long>(x));
  return t < x ? t + 1.0 : t;
}

// Number n >= 0 of extra positive terms when ramping |a| to zero in steps of delta.
inline double ramp_terms(double abs_a, double inv_delta) noexcept {
  const double n = ceil_any(abs_a * inv_delta) - 1.0;
  return n < 0.0 ? 0.0 : n;
}

// g^-1(y) for any sign of y.
inline double ginv(double y, double delta) noexcept {
  const double ay = std::fabs(y);
  if (ay == 0.0) return 0.0;
  const double r = ay / delta;
  double n = floor_any((std::sqrt(8.0 * r + 1.0) - 1.0) * 0.5);
  // Fix rounding at the segment borders: need n(n+1)/2 <= r < (n+1)(n+2)/2.
  if (n > 0.0 && n * (n + 1.0) * 0.5 > r) n -= 1.0;
  if ((n + 1.0) * (n + 2.0) * 0.5 <= r) n += 1.0;
  const double a = (ay + delta * n * (n + 1.0) * 0.5) / (n + 1.0);
  return y < 0.0 ? -a : a;
}

// g(a) itself (no square root): used to decide on which side of [lo, hi] a* lies.
inline double gfun(double a, double delta, double inv_delta) noexcept {
  const double aa = std::fabs(a);
  const double n = ramp_terms(aa, inv_delta);
  const double g = (n + 1.0) * aa - delta * n * (n + 1.0) * 0.5;
  return a < 0.0 ? -g : g;
}

struct Lim {
  double pmin, pmax, vmax, amax, delta, h;
  bool has_pos;
  // Rounding slack: a plan that ends exactly on a limit (the tracker aims there when the target
  // is clamped to it) must not flip to "unsafe" because the next frame's replay of the same plan
  // rounds 1 ulp differently. The emitted position is still clamped exactly into the limits.
  double ptol;
  double inv_h, inv_delta;
};

inline bool pos_ok(double p, const Lim& l) noexcept {
  return !l.has_pos || (p >= l.pmin - l.ptol && p <= l.pmax + l.ptol);
}
inline bool vel_ok(double v, const Lim& l) noexcept {
  return std::fabs(v) <= l.vmax * (1.0 + kVelTol);
}

// beta(x): next acceleration. `on_curve` = the unclamped a* was reachable.
inline double backup_accel(double v, double a, const Lim& l, bool& on_curve) noexcept {
  const double y = -v * l.inv_h;  // we need g(a*) = y
  const double lo = std::max(-l.amax, a - l.delta);
  const double hi = std::min(l.amax, a + l.delta);
  // g is increasing, so comparing y with g(lo), g(hi) tells whether a* is reachable without
  // computing it (the square root is only needed once the plan is on the curve).
  if (y < gfun(lo, l.delta, l.inv_delta)) {
    on_curve = false;
    return lo;
  }
  if (y > gfun(hi, l.delta, l.inv_delta)) {
    on_curve = false;
    return hi;
  }
  on_curve = true;
  return std::clamp(ginv(y, l.delta), lo, hi);
}

// Runs beta from (p, v, a) until rest and returns where it stops. `ok` = every visited state
// kept |v| <= vmax and the position limits, i.e. (p, v, a) is safe in the sense of limiter.cpp.
// O(1): every phase of the run is summed in closed form (see braking.cpp).
double brake_end(double p, double v, double a, const Lim& l, bool& ok) noexcept;

inline bool is_safe(double p, double v, double a, const Lim& l) noexcept {
  bool ok = false;
  brake_end(p, v, a, l, ok);
  return ok;
}

}  // namespace anim::safety::braking
