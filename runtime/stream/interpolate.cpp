#include "runtime/stream/interpolate.hpp"

namespace anim::stream {

float catmull_rom_scalar(float p0, float p1, float p2, float p3, float u) noexcept {
  const float u2 = u * u, u3 = u2 * u;
  return 0.5f * ((2.f * p1) + (-p0 + p2) * u + (2.f * p0 - 5.f * p1 + 4.f * p2 - p3) * u2 +
                 (-p0 + 3.f * p1 - 3.f * p2 + p3) * u3);
}

void catmull_rom(const float* p0, const float* p1, const float* p2, const float* p3, float u,
                 float* out, size_t n) noexcept {
  for (size_t k = 0; k < n; ++k) out[k] = catmull_rom_scalar(p0[k], p1[k], p2[k], p3[k], u);
}

}  // namespace anim::stream
