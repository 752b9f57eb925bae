#pragma once
// Online jerk-limited tracking filter, per joint, every frame.
//
// Discrete model (what the test and the PJ metric see): with h = dt,
//   a_k = a_{k-1} + j_k h,  v_k = v_{k-1} + a_k h,  p_k = p_{k-1} + v_k h,
// so v, a, j are exactly the backward differences of the output positions divided by h, h^2, h^3.
// Every frame: |j| <= max_jerk, |a| <= max_acceleration, |v| <= max_velocity and
// min_position <= p <= max_position, whatever the target is (see limiter.cpp for why).
// configure() allocates; step()/brake() are RT-safe (no allocation, locks or exceptions).
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/safety/joint_limits.hpp"

namespace anim::safety {

struct LimiterStepInfo {
  std::uint32_t clamped_targets = 0;    // joints whose target was outside [min,max]
  std::uint32_t nonfinite_targets = 0;  // joints whose target was NaN/inf (held)
  std::uint32_t interventions = 0;      // joints where the safety filter overrode tracking
  std::uint32_t fallbacks = 0;          // joints where even braking was not provably safe
  bool at_rest = false;                 // all joints |v|, |a| tiny
};

namespace braking {
struct Lim;
}  // namespace braking

class Limiter {
 public:
  // Requires validate_for_limiter(joints) to pass; dt > 0.
  Status configure(std::span<const JointLimits> joints, double dt);
  // Puts every joint at rest at `positions` (n = joints). Positions outside the limits are
  // accepted: that joint's limit is widened to the start value and tightens as it moves inward.
  void reset(const double* positions) noexcept;
  // Track `targets` (n entries; NaN/inf -> keep the last valid target of that joint).
  LimiterStepInfo step(const float* targets) noexcept;
  LimiterStepInfo step(const double* targets) noexcept;
  // No fresh frame this tick: keep tracking the last valid targets (no feed-forward).
  LimiterStepInfo repeat() noexcept;
  // Decelerate every joint to rest as fast as the limits allow (watchdog, e-stop, disable).
  LimiterStepInfo brake() noexcept;
  // Brake; once every joint is within rest tolerance (|v| <= 1e-9 vmax, |a| <= 1e-9 amax)
  // snap v and a to exactly 0 and stay put.
  LimiterStepInfo hold() noexcept;

  std::size_t size() const noexcept { return n_; }
  double dt() const noexcept { return h_; }
  std::span<const double> positions() const noexcept { return {p_.data(), n_}; }
  std::span<const double> velocities() const noexcept { return {v_.data(), n_}; }
  std::span<const double> accelerations() const noexcept { return {a_.data(), n_}; }
  std::span<const double> jerks() const noexcept { return {j_.data(), n_}; }
  // Per-joint counters since configure().
  std::span<const std::uint64_t> nonfinite_count() const noexcept {
    return {nonfinite_.data(), n_};
  }
  std::span<const std::uint64_t> clamp_count() const noexcept { return {clamps_.data(), n_}; }
  std::span<const std::uint64_t> intervention_count() const noexcept {
    return {interventions_.data(), n_};
  }

 private:
  enum class Mode { kTrack, kRepeat, kBrake };
  template <typename T>
  LimiterStepInfo step_impl(const T* targets, Mode mode) noexcept;
  bool within_rest() const noexcept;
  // Joint i's target this frame (a fresh finite one clamped into the limits, else the last
  // valid one) and its feed-forward velocity; returns whether to track it.
  bool select_target(std::size_t i, Mode mode, double raw, double& tgt, double& v_ff,
                     LimiterStepInfo& info) noexcept;
  // Advances joint i one frame at acceleration a_next (positions hard-clamped into the limits).
  void integrate(std::size_t i, const braking::Lim& l, double a_next,
                 LimiterStepInfo& info) noexcept;
  // Tightens a limit widened by reset() towards the real one while the state stays safe.
  void tighten_limits(std::size_t i, const braking::Lim& l) noexcept;
  struct Joint {                                 // per-joint constants
    double pmin, pmax, vmax, amax, jmax, delta;  // delta = jmax * h
    double ptol;                                 // rounding slack on positions
    bool has_pos;
  };
  std::size_t n_ = 0;
  double h_ = 0.02;
  std::vector<Joint> jl_;
  std::vector<double> p_, v_, a_, j_;
  std::vector<double> pmin_eff_, pmax_eff_;  // widened when reset outside the limits
  std::vector<double> last_target_, prev_target_;
  std::vector<std::uint8_t> have_target_, prev_valid_;
  std::vector<std::uint64_t> nonfinite_, clamps_, interventions_;
};

}  // namespace anim::safety
