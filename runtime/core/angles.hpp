#pragma once
// Pi and angle wrapping, one definition for the whole tree.
#include <cmath>
#include <numbers>

namespace anim {

inline constexpr double kPi = std::numbers::pi;  // the same double as M_PI
inline constexpr double kDegToRad = kPi / 180.0;
inline constexpr double kRadToDeg = 180.0 / kPi;

// `a` wrapped into [-pi, pi) (an angle of exactly pi comes back as -pi).
inline double wrap_pi(double a) {
  a = std::fmod(a + kPi, 2 * kPi);
  if (a < 0) a += 2 * kPi;
  return a - kPi;
}

}  // namespace anim
