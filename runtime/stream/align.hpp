#pragma once
// Placing a window in the global stream frame. Features are root-relative (root velocities
// integrated from the window's first frame), so each window comes back in its own local frame.
// The context frames exist in both frames; a least-squares rotation about +y plus a ground-plane
// translation maps local -> global. Because the context features are held fixed and the
// recovery is causal, the fit is exact up to float rounding, and the root trajectory continues
// across cycles with no drift of its own.
#include <array>
#include <vector>

#include "runtime/stream/types.hpp"

namespace anim::stream {

struct GroundTransform {
  float yaw = 0.f;                   // rotation about +y [rad]
  std::array<float, 2> t{0.f, 0.f};  // translation in x, z [m]
  void apply(const float* in, float* out, int points) const;
};

// Fits global ~= R_y(yaw) * local + t over `points` 3-D points (arrays of [points*3]).
// Returns identity when points == 0. `rms_error` (optional) receives the residual [m].
GroundTransform fit_ground_transform(const float* local, const float* global, int points,
                                     float* rms_error = nullptr);

// Heading of a pose about +y from the hips/shoulders (character faces +z at yaw 0). Joint
// indices < 0 fall back to 0.
float heading_from_joints(const float* joints, int left_hip, int right_hip, int left_shoulder,
                          int right_shoulder);

// Quaternion (x y z w) for a rotation `yaw` about +y. Continuous in `yaw` (no reduction to
// +-pi, which would flip its sign at the half turn); double for unwrapped headings.
std::array<float, 4> yaw_quaternion(double yaw);

}  // namespace anim::stream
