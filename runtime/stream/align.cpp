#include "runtime/stream/align.hpp"

#include <cmath>

namespace anim::stream {

void GroundTransform::apply(const float* in, float* out, int points) const {
  const float c = std::cos(yaw), s = std::sin(yaw);
  for (int i = 0; i < points; ++i) {
    const float x = in[3 * i], y = in[3 * i + 1], z = in[3 * i + 2];
    out[3 * i] = c * x + s * z + t[0];
    out[3 * i + 1] = y;
    out[3 * i + 2] = -s * x + c * z + t[1];
  }
}

GroundTransform fit_ground_transform(const float* local, const float* global, int points,
                                     float* rms_error) {
  GroundTransform g;
  if (points <= 0) {
    if (rms_error) *rms_error = 0.f;
    return g;
  }
  // 2-D Kabsch in the (x, z) plane, in double for stability over long windows.
  double lx = 0, lz = 0, gx = 0, gz = 0;
  for (int i = 0; i < points; ++i) {
    lx += local[3 * i];
    lz += local[3 * i + 2];
    gx += global[3 * i];
    gz += global[3 * i + 2];
  }
  lx /= points;
  lz /= points;
  gx /= points;
  gz /= points;
  double sxx = 0, sxz = 0;  // terms of sum(g . R l) maximisation
  for (int i = 0; i < points; ++i) {
    const double ax = local[3 * i] - lx, az = local[3 * i + 2] - lz;
    const double bx = global[3 * i] - gx, bz = global[3 * i + 2] - gz;
    // R_y(yaw): x' = c x + s z, z' = -s x + c z; objective c*(ax bx + az bz) + s*(az bx - ax bz)
    sxx += ax * bx + az * bz;
    sxz += az * bx - ax * bz;
  }
  const double yaw = (std::fabs(sxx) + std::fabs(sxz) < 1e-12) ? 0.0 : std::atan2(sxz, sxx);
  const double c = std::cos(yaw), s = std::sin(yaw);
  g.yaw = static_cast<float>(yaw);
  g.t[0] = static_cast<float>(gx - (c * lx + s * lz));
  g.t[1] = static_cast<float>(gz - (-s * lx + c * lz));
  if (rms_error) {
    double e = 0;
    for (int i = 0; i < points; ++i) {
      const double x = local[3 * i], z = local[3 * i + 2];
      const double dx = c * x + s * z + g.t[0] - global[3 * i];
      const double dy = local[3 * i + 1] - global[3 * i + 1];
      const double dz = -s * x + c * z + g.t[1] - global[3 * i + 2];
      e += dx * dx + dy * dy + dz * dz;
    }
    *rms_error = static_cast<float>(std::sqrt(e / points));
  }
  return g;
}

float heading_from_joints(const float* j, int lh, int rh, int ls, int rs) {
  if (lh < 0 || rh < 0) return 0.f;
  // "across" points from the right side to the left side (+x at heading 0).
  double ax = j[3 * lh] - j[3 * rh], az = j[3 * lh + 2] - j[3 * rh + 2];
  if (ls >= 0 && rs >= 0) {
    ax += j[3 * ls] - j[3 * rs];
    az += j[3 * ls + 2] - j[3 * rs + 2];
  }
  // forward = across x up = (-az, 0, ax); heading 0 faces +z: yaw = atan2(fx, fz).
  const double fx = -az, fz = ax;
  if (std::fabs(fx) + std::fabs(fz) < 1e-9) return 0.f;
  return static_cast<float>(std::atan2(fx, fz));
}

std::array<float, 4> yaw_quaternion(double yaw) {
  return {0.f, static_cast<float>(std::sin(yaw / 2)), 0.f, static_cast<float>(std::cos(yaw / 2))};
}

}  // namespace anim::stream
