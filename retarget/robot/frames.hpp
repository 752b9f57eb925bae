#pragma once
// Small SO(3) helpers for the IK (internal to the retargeting modules).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>

#include "runtime/core/angles.hpp"

namespace anim::retarget {

inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Rotation vector (axis * angle) of R, robust near 0 and pi.
inline Eigen::Vector3d rotation_log(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  double angle = aa.angle();
  Eigen::Vector3d axis = aa.axis();
  if (angle > kPi) {
    angle = 2 * kPi - angle;
    axis = -axis;
  }
  return axis * angle;
}

inline Eigen::Matrix3d rotation_exp(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity() + skew(w);
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace anim::retarget
