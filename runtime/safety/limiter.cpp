// Jerk-limited tracking filter with a provable safety filter.
//
// Why the output can never leave the limits
// -----------------------------------------
// Let x = (p, v, a) be a joint's state and f(x, j) the discrete triple integrator of limiter.hpp.
// We fix one deterministic "backup" feedback beta(x) (maximal braking, below) and call a state
// *safe* when the closed-loop run of beta from x reaches rest while every visited state keeps
// |v| <= vmax and pmin <= p <= pmax (|a| <= amax and |j| <= jmax hold by construction of beta).
// Because beta is a fixed function of the state, the run from f(x, beta(x)) is exactly the tail
// of the run from x, so: x safe  =>  f(x, beta(x)) safe. Each frame we therefore
//   1. compute a tracking acceleration (deadbeat when the target is reachable this frame, else
//      the acceleration whose full-braking continuation stops exactly on the target), then
//   2. accept it only if the state it leads to is safe (checked by running beta, in closed
//      form), otherwise the jerk closest to it on the segment towards beta(x) that is safe.
// The start state (rest inside the limits) is safe, hence every later state is, hence every
// emitted frame respects every limit. The "distance to stop under jerk and acceleration limits"
// is exactly what running beta measures, so the filter brakes in time for position limits and
// for the velocity limit (an acceleration that cannot be ramped to zero before v would exceed
// vmax is rejected).
//
// beta and its stopping plan live in braking.{hpp,cpp}: every phase of the stop (jerk ramp,
// saturated deceleration, final ramp onto v = 0) is summed in closed form, so checking a
// candidate costs O(1) per joint whatever the rate (no step-by-step replay of the horizon).
#include "runtime/safety/limiter.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "runtime/safety/braking.hpp"

namespace anim::safety {

using braking::backup_accel;
using braking::brake_end;
using braking::ginv;
using braking::is_safe;
using braking::Lim;

namespace {

// Where the full-braking continuation of one frame at acceleration `an` stops (`ok`: the plan
// is safe).
double end_after(const Lim& l, double p, double v, double an, bool& ok) noexcept {
  const double vn = v + an * l.h;
  return brake_end(p + vn * l.h, vn, an, l, ok);
}

// 2. Approach: the acceleration whose full-braking continuation stops exactly on the target,
//    i.e. treat the target as a position limit on the side we approach it from. Planned in a
//    frame moving with the target's velocity estimate v_ff, so a moving target is joined
//    (relative stop = matching its speed) instead of chased with a plan to stop. F(a) =
//    relative stop position is monotone in a, so solve F(a) = 0 on [lo_v, hi_v] (regula falsi,
//    Illinois); out of range -> the nearer end (max effort). `ok` gets the absolute safety of
//    the chosen plan; the filter after it enforces it.
double approach_accel(const Lim& l, double p, double v, double a, double tgt, double v_ff,
                      double lo_v, double hi_v, double tol, bool& ok) noexcept {
  const Lim lr{0.0, 0.0, 1e300, l.amax, l.delta, l.h, false, 0.0, l.inv_h, l.inv_delta};
  // For a target at rest the relative plan is the absolute one shifted by tgt, so one
  // evaluation gives both the stop position and the absolute safety verdict (cached).
  double cached_a = std::numeric_limits<double>::quiet_NaN();
  bool cached_ok = false;
  auto rel_end = [&](double an) noexcept {
    if (v_ff == 0.0) {
      cached_a = an;
      return end_after(l, p, v, an, cached_ok) - tgt;
    }
    bool unused = false;
    const double vn = v + an * l.h;
    return brake_end(p + vn * l.h - tgt, vn - v_ff, an, lr, unused);
  };
  // Illinois regula falsi on a bracket [x0, x1] with g(x0) < 0 < g(x1).
  auto solve = [&](double x0, double x1, double g0, double g1) noexcept {
    int side = 0;
    double x = x0;
    for (int it = 0; it < 8; ++it) {
      x = (x0 * g1 - x1 * g0) / (g1 - g0);
      if (!(x > x0 && x < x1)) x = 0.5 * (x0 + x1);
      const double gx = rel_end(x);
      if (std::fabs(gx) <= tol) break;
      if (gx < 0.0) {
        x0 = x;
        g0 = gx;
        if (side == -1) g1 *= 0.5;
        side = -1;
      } else {
        x1 = x;
        g1 = gx;
        if (side == 1) g0 *= 0.5;
        side = 1;
      }
    }
    return x;
  };
  double a_track;
  // Try full effort towards the target first (the common case far from it: one plan).
  const bool up = tgt - p - v_ff * l.h >= 0.0;
  const double bang = up ? hi_v : lo_v;
  const double g_bang = rel_end(bang);
  if (up ? g_bang <= 0.0 : g_bang >= 0.0) {
    a_track = bang;
  } else {
    bool oc_rel = false;
    const double ab = std::clamp(backup_accel(v - v_ff, a, lr, oc_rel), lo_v, hi_v);
    const double g_b = rel_end(ab);
    if (std::fabs(g_b) <= tol) {
      a_track = ab;          // on the braking curve that ends on the target
    } else if (g_b < 0.0) {  // braking now stops short: accelerate
      if (up) {
        a_track = solve(ab, hi_v, g_b, g_bang);
      } else {  // bang (lo_v) also stops short, g increasing: need more than ab
        const double g_hi = rel_end(hi_v);
        a_track = g_hi <= 0.0 ? hi_v : solve(ab, hi_v, g_b, g_hi);
      }
    } else {  // braking now stops beyond the target: decelerate harder
      if (!up) {
        a_track = solve(lo_v, ab, g_bang, g_b);
      } else {
        const double g_lo = rel_end(lo_v);
        a_track = g_lo >= 0.0 ? lo_v : solve(lo_v, ab, g_lo, g_b);
      }
    }
  }
  if (v_ff == 0.0 && a_track == cached_a) {
    ok = cached_ok;
  } else {
    end_after(l, p, v, a_track, ok);  // absolute safety of the chosen plan
  }
  return a_track;
}

// The tracking acceleration towards `tgt` within the jerk and acceleration limits: deadbeat
// when the target is reachable this frame, else the approach; `ok` = its plan is safe.
double tracking_accel(const Lim& l, double p, double v, double a, double tgt, double v_ff,
                      double a_brake, bool& ok) noexcept {
  const double h = l.h;
  const double lo = std::max(-l.amax, a - l.delta);
  const double hi = std::min(l.amax, a + l.delta);
  // Accelerations beyond these overrun vmax even with an immediate full-jerk ramp back to
  // zero (v + h*g(a) is where that ramp ends), so the tracker never proposes them.
  double lo_v = std::max(lo, ginv((-l.vmax - v) / h, l.delta));
  double hi_v = std::min(hi, ginv((l.vmax - v) / h, l.delta));
  if (lo_v > hi_v) lo_v = hi_v = a_brake;
  const double e = tgt - p;
  // The plan is re-solved every frame, so a loose tolerance only costs a tiny, later
  // corrected, miss; the landing itself is exact (deadbeat).
  const double tol = 1e-9 + 1e-6 * std::fabs(e);
  // 1. Deadbeat: land exactly on the target this frame when the limits allow it, so real
  //    motion inside the limits passes through unchanged (zero lag). For a target that is
  //    not moving, only if we can also stop there (no overshoot after landing).
  const double a_db = (e / h - v) / h;
  if (a_db >= lo && a_db <= hi && std::fabs(v + a_db * h) <= l.vmax) {
    const double end = end_after(l, p, v, a_db, ok);
    if (ok && (v_ff != 0.0 || std::fabs(end - tgt) <= 1e-4 * std::fabs(e) + tol)) return a_db;
  }
  return approach_accel(l, p, v, a, tgt, v_ff, lo_v, hi_v, tol, ok);
}

// Safety filter for an unsafe tracking plan: bisection on the segment [a_brake (safe), a_track
// (unsafe)], keeping the safe end; counts a fallback when not even a_brake is safe.
double safe_towards(const Lim& l, double p, double v, double a_brake, double a_track,
                    std::uint32_t& fallbacks) noexcept {
  auto safe_with = [&](double an) noexcept {
    const double vn = v + an * l.h;
    return is_safe(p + vn * l.h, vn, an, l);
  };
  double s_lo = 0.0, s_hi = 1.0;
  for (int it = 0; it < 6; ++it) {
    const double mid = 0.5 * (s_lo + s_hi);
    if (safe_with(a_brake + mid * (a_track - a_brake))) {
      s_lo = mid;
    } else {
      s_hi = mid;
    }
  }
  if (s_lo == 0.0 && !safe_with(a_brake)) ++fallbacks;
  return a_brake + s_lo * (a_track - a_brake);
}

}  // namespace

Status Limiter::configure(std::span<const JointLimits> joints, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt)) {
    return error(Errc::kInvalidArgument,
                 "limiter: dt must be finite and > 0, got " + std::to_string(dt));
  }
  if (auto st = validate_for_limiter(joints); !st) return st;
  n_ = joints.size();
  h_ = dt;
  jl_.resize(n_);
  for (std::size_t i = 0; i < n_; ++i) {
    const auto& j = joints[i];
    Joint& q = jl_[i];
    q.has_pos = j.has_position_limits;
    q.pmin = j.has_position_limits ? j.min_position : 0.0;
    q.pmax = j.has_position_limits ? j.max_position : 0.0;
    q.vmax = j.max_velocity;
    q.amax = j.max_acceleration;
    q.jmax = j.max_jerk;
    q.delta = j.max_jerk * dt;
    q.ptol = 1e-12 * (1.0 + std::max(std::fabs(q.pmin), std::fabs(q.pmax)));
  }
  for (auto* vec : {&p_, &v_, &a_, &j_, &pmin_eff_, &pmax_eff_, &last_target_, &prev_target_}) {
    vec->assign(n_, 0.0);
  }
  have_target_.assign(n_, 0);
  prev_valid_.assign(n_, 0);
  nonfinite_.assign(n_, 0);
  clamps_.assign(n_, 0);
  interventions_.assign(n_, 0);
  for (std::size_t i = 0; i < n_; ++i) {
    p_[i] = jl_[i].has_pos ? 0.5 * (jl_[i].pmin + jl_[i].pmax) : 0.0;
    pmin_eff_[i] = jl_[i].pmin;
    pmax_eff_[i] = jl_[i].pmax;
  }
  return Status::ok();
}

void Limiter::reset(const double* positions) noexcept {
  for (std::size_t i = 0; i < n_; ++i) {
    double p = positions ? positions[i] : p_[i];
    if (!std::isfinite(p)) p = jl_[i].has_pos ? 0.5 * (jl_[i].pmin + jl_[i].pmax) : 0.0;
    p_[i] = p;
    v_[i] = a_[i] = j_[i] = 0.0;
    // Starting outside the limits must not forbid moving back in: widen to the start value.
    pmin_eff_[i] = std::min(jl_[i].pmin, p);
    pmax_eff_[i] = std::max(jl_[i].pmax, p);
    have_target_[i] = 0;
    prev_valid_[i] = 0;
  }
}

LimiterStepInfo Limiter::step(const float* targets) noexcept {
  return step_impl(targets, Mode::kTrack);
}
LimiterStepInfo Limiter::step(const double* targets) noexcept {
  return step_impl(targets, Mode::kTrack);
}
LimiterStepInfo Limiter::repeat() noexcept { return step_impl<double>(nullptr, Mode::kRepeat); }
LimiterStepInfo Limiter::brake() noexcept { return step_impl<double>(nullptr, Mode::kBrake); }

bool Limiter::within_rest() const noexcept {
  for (std::size_t i = 0; i < n_; ++i) {
    if (std::fabs(v_[i]) > 1e-9 * jl_[i].vmax ||
        std::fabs(a_[i]) > 1e-9 * (jl_[i].amax + jl_[i].vmax / h_)) {
      return false;
    }
  }
  return true;
}

LimiterStepInfo Limiter::hold() noexcept {
  if (!within_rest()) return brake();
  // Within rounding of rest: keep the position and let v (then a) fall to exactly 0. The jumps
  // are ~1e-9 of the limits, far inside them, and the reported v/a/j stay the exact backward
  // differences of the positions.
  for (std::size_t i = 0; i < n_; ++i) {
    const double an = -v_[i] / h_;
    j_[i] = (an - a_[i]) / h_;
    a_[i] = an;
    v_[i] = 0.0;
  }
  LimiterStepInfo info;
  info.at_rest = true;
  return info;
}

bool Limiter::select_target(std::size_t i, Mode mode, double raw, double& tgt, double& v_ff,
                            LimiterStepInfo& info) noexcept {
  const Joint& q = jl_[i];
  // NaN/inf -> frozen (last valid target), absurd -> clamped.
  bool track = mode == Mode::kTrack;
  tgt = last_target_[i];
  v_ff = 0.0;
  if (mode != Mode::kTrack) {
    // No fresh target: the next fresh one must not derive a velocity across the gap.
    prev_valid_[i] = 0;
    track = mode == Mode::kRepeat && have_target_[i] != 0;
  } else {
    if (std::isfinite(raw)) {
      tgt = raw;
      if (q.has_pos && (tgt < q.pmin || tgt > q.pmax)) {
        tgt = std::clamp(tgt, q.pmin, q.pmax);
        ++clamps_[i];
        ++info.clamped_targets;
      }
      if (prev_valid_[i]) {
        v_ff = (tgt - prev_target_[i]) / h_;
        if (!(std::fabs(v_ff) <= q.vmax)) v_ff = 0.0;  // a step, not motion: no feed-forward
      }
      last_target_[i] = prev_target_[i] = tgt;
      have_target_[i] = 1;
      prev_valid_[i] = 1;
    } else {
      ++nonfinite_[i];
      ++info.nonfinite_targets;
      prev_valid_[i] = 0;
      track = have_target_[i] != 0;
      tgt = last_target_[i];
    }
  }
  return track;
}

void Limiter::integrate(std::size_t i, const Lim& l, double a_next,
                        LimiterStepInfo& info) noexcept {
  const Joint& q = jl_[i];
  const double h = h_;
  const double p = p_[i], v = v_[i], a = a_[i];
  // Positions are hard-clamped as a last line of defence against rounding.
  double vn = v + a_next * h;
  double pn = p + vn * h;
  if (q.has_pos && (pn < l.pmin || pn > l.pmax)) {
    if (pn < l.pmin - q.ptol || pn > l.pmax + q.ptol) ++info.fallbacks;  // more than rounding
    pn = std::clamp(pn, l.pmin, l.pmax);
    vn = (pn - p) / h;
    a_next = (vn - v) / h;
  }
  j_[i] = (a_next - a) / h;
  a_[i] = a_next;
  v_[i] = vn;
  p_[i] = pn;
}

void Limiter::tighten_limits(std::size_t i, const Lim& l) noexcept {
  const Joint& q = jl_[i];
  const double pn = p_[i];
  // A limit widened by reset() tightens towards the real one as soon as the new, tighter
  // bound still leaves the state safe (so tightening can never strand the joint).
  if (pmin_eff_[i] < q.pmin || pmax_eff_[i] > q.pmax) {
    Lim l2 = l;
    l2.pmin = std::min(q.pmin, std::max(pmin_eff_[i], pn));
    l2.pmax = std::max(q.pmax, std::min(pmax_eff_[i], pn));
    if (is_safe(pn, v_[i], a_[i], l2)) {
      pmin_eff_[i] = l2.pmin;
      pmax_eff_[i] = l2.pmax;
    }
  }
}

template <typename T>
LimiterStepInfo Limiter::step_impl(const T* targets, Mode mode) noexcept {
  LimiterStepInfo info;
  const double h = h_;
  bool all_rest = true;
  for (std::size_t i = 0; i < n_; ++i) {
    const Joint& q = jl_[i];
    const Lim l{pmin_eff_[i], pmax_eff_[i], q.vmax,  q.amax,       q.delta, h,
                q.has_pos,    q.ptol,       1.0 / h, 1.0 / q.delta};
    const double p = p_[i], v = v_[i], a = a_[i];

    // ---- target selection.
    double tgt = 0.0, v_ff = 0.0;
    const bool track = select_target(
        i, mode, mode == Mode::kTrack ? static_cast<double>(targets[i]) : 0.0, tgt, v_ff, info);

    // ---- backup (braking) acceleration; safe whenever the current state is.
    bool oc = false;
    const double a_brake = backup_accel(v, a, l, oc);
    double a_next = a_brake;

    if (track) {
      bool ok = false;
      const double a_track = tracking_accel(l, p, v, a, tgt, v_ff, a_brake, ok);
      // ---- safety filter: `ok` is the absolute safety verdict of a_track's plan.
      if (ok) {
        a_next = a_track;
      } else {
        ++interventions_[i];
        ++info.interventions;
        a_next = safe_towards(l, p, v, a_brake, a_track, info.fallbacks);
      }
    } else if (!is_safe(p + (v + a_brake * h) * h, v + a_brake * h, a_brake, l)) {
      ++info.fallbacks;  // only reachable if an invariant was broken (rounding); still brake
    }

    // ---- integrate, then tighten a widened limit.
    integrate(i, l, a_next, info);
    tighten_limits(i, l);
    if (std::fabs(v_[i]) > 1e-9 * q.vmax || std::fabs(a_[i]) > 1e-9 * (q.amax + q.vmax / h)) {
      all_rest = false;
    }
  }
  info.at_rest = all_rest;
  return info;
}

}  // namespace anim::safety
