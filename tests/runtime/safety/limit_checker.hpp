#pragma once
// Frame-by-frame limit checks for the safety tests: recomputes v, a, j as backward differences
// of the emitted positions (what a motor sees) and also checks the values the limiter reports.
#include <gtest/gtest.h>

#include <cmath>
#include <span>
#include <string>
#include <vector>

#include "runtime/safety/joint_limits.hpp"

namespace anim::safety::testing {

inline std::vector<JointLimits> make_limits(std::size_t n, double pmin = -1.0, double pmax = 1.0,
                                            double v = 2.0, double a = 20.0, double j = 400.0) {
  std::vector<JointLimits> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& l = out[i];
    l.name = "j" + std::to_string(i);
    l.has_position_limits = true;
    l.min_position = pmin;
    l.max_position = pmax;
    l.has_velocity_limits = l.has_acceleration_limits = l.has_jerk_limits = true;
    l.max_velocity = v;
    l.max_acceleration = a;
    l.max_jerk = j;
  }
  return out;
}

class LimitChecker {
 public:
  LimitChecker(std::vector<JointLimits> limits, double dt, double rel_tol = 1e-6)
      : lim_(std::move(limits)), dt_(dt), tol_(rel_tol) {}

  // Starts from rest at `p0` (the last three frames are treated as equal to p0).
  void start(std::span<const double> p0) {
    hist_.assign(3, std::vector<double>(p0.begin(), p0.end()));
  }
  // Returns false (and records a gtest failure naming frame/joint/quantity) on any violation.
  bool check(std::span<const double> p, std::span<const double> v, std::span<const double> a,
             bool check_position = true) {
    bool ok = true;
    const double h = dt_;
    for (std::size_t i = 0; i < lim_.size(); ++i) {
      const auto& L = lim_[i];
      const double p1 = hist_[0][i], p2 = hist_[1][i], p3 = hist_[2][i];
      const double vf = (p[i] - p1) / h;
      const double vf1 = (p1 - p2) / h, vf2 = (p2 - p3) / h;
      const double af = (vf - vf1) / h, af1 = (vf1 - vf2) / h;
      const double jf = (af - af1) / h;
      auto fail = [&](const char* what, double value, double limit) {
        ADD_FAILURE() << "frame " << frame_ << " joint " << i << ": " << what << " = " << value
                      << " exceeds " << limit;
        ok = false;
      };
      if (!std::isfinite(p[i])) fail("position (non-finite)", p[i], 0);
      if (check_position && L.has_position_limits &&
          (p[i] < L.min_position - 1e-12 || p[i] > L.max_position + 1e-12)) {
        fail("position", p[i], p[i] < L.min_position ? L.min_position : L.max_position);
      }
      // Finite differences of positions lose ~eps*|p|/h^k digits; allow that plus rel_tol.
      const double fd = 1e-14 * (1.0 + std::fabs(p[i]));
      if (std::fabs(vf) > L.max_velocity * (1 + tol_) + fd / h)
        fail("|v| (from positions)", vf, L.max_velocity);
      if (std::fabs(af) > L.max_acceleration * (1 + tol_) + 2 * fd / (h * h))
        fail("|a| (from positions)", af, L.max_acceleration);
      if (std::fabs(jf) > L.max_jerk * (1 + tol_) + 4 * fd / (h * h * h))
        fail("|j| (from positions)", jf, L.max_jerk);
      if (!v.empty() && std::fabs(v[i]) > L.max_velocity * (1 + tol_))
        fail("|v| (reported)", v[i], L.max_velocity);
      if (!a.empty() && std::fabs(a[i]) > L.max_acceleration * (1 + tol_))
        fail("|a| (reported)", a[i], L.max_acceleration);
      if (!v.empty() && std::fabs(v[i] - vf) > 1e-6 * L.max_velocity + fd / h)
        fail("reported v != dp/dt", v[i], vf);
      max_abs_j_ = std::max(max_abs_j_, std::fabs(jf));
    }
    hist_.insert(hist_.begin(), std::vector<double>(p.begin(), p.end()));
    hist_.resize(3);
    ++frame_;
    return ok;
  }
  int frames() const { return frame_; }
  double max_abs_jerk() const { return max_abs_j_; }

 private:
  std::vector<JointLimits> lim_;
  double dt_, tol_;
  std::vector<std::vector<double>> hist_;  // [0] = previous frame
  int frame_ = 0;
  double max_abs_j_ = 0.0;
};

}  // namespace anim::safety::testing
