#pragma once
// Resampling model frames (30 fps) to the output rate. Catmull-Rom through the committed
// frames: it passes exactly through every model frame (so the published stream at integer
// model times equals what was committed), has continuous velocity, and adds no overshoot
// beyond the cubic's; it needs one frame before and two after the current one. RT-safe: no
// allocation when `out` already has the size.
#include <array>
#include <cstddef>

namespace anim::stream {

// out[k] = CR(p0[k], p1[k], p2[k], p3[k]; u), u in [0, 1] between p1 and p2.
void catmull_rom(const float* p0, const float* p1, const float* p2, const float* p3, float u,
                 float* out, size_t n) noexcept;

float catmull_rom_scalar(float p0, float p1, float p2, float p3, float u) noexcept;

}  // namespace anim::stream
