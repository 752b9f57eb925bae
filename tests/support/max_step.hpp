#pragma once
// The largest one-frame joint step of a joints array: what the jump guard
// (runtime/generate/jump_guard.hpp) bounds, measured independently of it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace anim::test {

// Largest distance a joint moves between two neighbouring frames of [from, to) (m); `joints`
// is [frames, J, 3], as recover_positions returns it.
inline double max_step(const std::vector<float>& joints, int64_t from, int64_t to, int J) {
  double m = 0;
  for (int64_t k = from; k + 1 < to; ++k)
    for (int j = 0; j < J; ++j) {
      const float* a = joints.data() + (k * J + j) * 3;
      const float* b = a + J * 3;
      m = std::max(m, std::hypot(double{b[0]} - a[0], double{b[1]} - a[1], double{b[2]} - a[2]));
    }
  return m;
}

}  // namespace anim::test
