#include "runtime/skeleton/retime.hpp"

#include <cmath>
#include <string>

namespace anim::skeleton {

int64_t retimed_length(int64_t frames, double speed) {
  if (frames < 2 || !(speed > 0)) return 0;
  // Positions 0..frames-1 are decoded; the output needs samples 0..out*speed among them.
  return static_cast<int64_t>(std::floor(static_cast<double>(frames - 1) / speed + 1e-9));
}

Result<std::vector<float>> retime_features(const FeatureLayout& L, const float* features,
                                           int64_t frames, double speed, int64_t out_frames) {
  if (!(speed > 0) || !std::isfinite(speed))
    return error(Errc::kInvalidArgument, "retime: speed must be > 0, got " + std::to_string(speed));
  const int64_t most = retimed_length(frames, speed);
  if (out_frames < 1 || out_frames > most) {
    return error(Errc::kInvalidArgument, "retime: " + std::to_string(out_frames) +
                                             " frames asked, " + std::to_string(frames) +
                                             " input frames at speed " + std::to_string(speed) +
                                             " give at most " + std::to_string(most));
  }
  auto pos = recover_positions(L, features, frames);
  if (!pos) return pos.status();
  auto rot = recover_local_rotations(L, features, frames);
  if (!rot) return rot.status();
  const int J = L.num_joints;
  const int64_t n = out_frames + 1;  // positions; encoding gives one feature frame fewer
  std::vector<float> p(static_cast<size_t>(n * J * 3));
  std::vector<Eigen::Quaterniond> q(static_cast<size_t>(n * J));
  for (int64_t k = 0; k < n; ++k) {
    const double t = std::min(static_cast<double>(k) * speed, static_cast<double>(frames - 1));
    const auto i0 = static_cast<int64_t>(std::floor(t));
    const int64_t i1 = std::min(i0 + 1, frames - 1);
    const double a = t - static_cast<double>(i0);
    for (int j = 0; j < J; ++j) {
      for (int c = 0; c < 3; ++c) {
        const float v0 = (*pos)[static_cast<size_t>((i0 * J + j) * 3 + c)];
        const float v1 = (*pos)[static_cast<size_t>((i1 * J + j) * 3 + c)];
        p[static_cast<size_t>((k * J + j) * 3 + c)] = static_cast<float>((1.0 - a) * v0 + a * v1);
      }
      q[static_cast<size_t>(k * J + j)] =
          (*rot)[static_cast<size_t>(i0 * J + j)].slerp(a, (*rot)[static_cast<size_t>(i1 * J + j)]);
    }
  }
  EncodeInput in;
  in.positions = p.data();
  in.local_rotations = q.data();
  in.frames = n;
  return encode(L, in);
}

}  // namespace anim::skeleton
