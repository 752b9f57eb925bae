#include "runtime/metrics/jerk.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace anim::eval {

std::vector<float> jerk_per_frame_f32(const float* joints, int64_t T, int64_t J) {
  std::vector<float> out;
  if (joints == nullptr || T < 4 || J <= 0) return out;
  out.assign(static_cast<size_t>(T - 3), 0.0f);
  const int64_t stride = J * 3;
  for (int64_t k = 0; k + 3 < T; ++k) {
    float best = 0.0f;
    for (int64_t j = 0; j < J; ++j) {
      float l1 = 0.0f;
      for (int64_t c = 0; c < 3; ++c) {
        const float* p = joints + k * stride + j * 3 + c;
        // Three successive differences, each rounded to float32, as the reference does; the
        // closed-form p3-3p2+3p1-p0 rounds differently.
        const float v0 = p[stride] - p[0];
        const float v1 = p[2 * stride] - p[stride];
        const float v2 = p[3 * stride] - p[2 * stride];
        const float a0 = v1 - v0;
        const float a1 = v2 - v1;
        l1 += std::fabs(a1 - a0);
      }
      best = (j == 0) ? l1 : std::max(best, l1);
    }
    out[static_cast<size_t>(k)] = best;
  }
  return out;
}

std::vector<double> jerk_per_frame(const float* joints, int64_t T, int64_t J) {
  const auto f = jerk_per_frame_f32(joints, T, J);
  return {f.begin(), f.end()};
}

std::vector<int64_t> boundaries_from_lengths(const std::vector<int64_t>& lengths) {
  std::vector<int64_t> b;
  int64_t acc = 0;
  for (size_t i = 0; i + 1 < lengths.size(); ++i) {
    acc += lengths[i];
    b.push_back(acc);
  }
  return b;
}

Result<TransitionJerk> transition_jerk(const std::vector<JointsView>& comps,
                                       const std::vector<std::vector<int64_t>>& boundaries,
                                       int transition_len, double j_avg) {
  if (transition_len < 4) {
    return error(Errc::kInvalidArgument, "transition_jerk: transition_len must be >= 4, got " +
                                             std::to_string(transition_len));
  }
  if (comps.size() != boundaries.size()) {
    return error(Errc::kInvalidArgument, "transition_jerk: " + std::to_string(comps.size()) +
                                             " compositions but " +
                                             std::to_string(boundaries.size()) + " boundary lists");
  }
  TransitionJerk r;
  r.transition_len = transition_len;
  r.j_avg = j_avg;
  const size_t n = static_cast<size_t>(transition_len - 3);
  std::vector<std::vector<float>> rows;
  for (size_t c = 0; c < comps.size(); ++c) {
    const JointsView& v = comps[c];
    if (v.data == nullptr || v.J <= 0) {
      return error(Errc::kInvalidArgument,
                   "transition_jerk: composition " + std::to_string(c) + " has no joints");
    }
    for (int64_t tau : boundaries[c]) {
      const int64_t first = window_start(tau, transition_len);
      if (first < 0 || first + transition_len > v.T) {
        return error(Errc::kOutOfRange, "transition_jerk: composition " + std::to_string(c) +
                                            " boundary " + std::to_string(tau) + ": window [" +
                                            std::to_string(first) + ", " +
                                            std::to_string(first + transition_len) +
                                            ") outside its " + std::to_string(v.T) + " frames");
      }
      rows.push_back(jerk_per_frame_f32(v.data + first * v.J * 3, transition_len, v.J));
      r.windows.push_back({static_cast<int64_t>(c), first, tau});
    }
  }
  if (rows.empty()) {
    return error(Errc::kInvalidArgument, "transition_jerk: no boundaries, nothing to score");
  }
  // Mean over windows in float32 (sum then divide), like torch.mean on the stacked windows.
  std::vector<float> curve(n, 0.0f);
  for (const auto& row : rows) {
    for (size_t k = 0; k < n; ++k) curve[k] += row[k];
  }
  const float count = static_cast<float>(rows.size());
  const float javg = static_cast<float>(j_avg);
  float pj = 0.0f;
  float auj = 0.0f;
  for (size_t k = 0; k < n; ++k) {
    curve[k] /= count;
    pj = (k == 0) ? curve[k] : std::max(pj, curve[k]);
    auj += std::fabs(curve[k] - javg);
  }
  for (const auto& row : rows) r.per_window.emplace_back(row.begin(), row.end());
  r.curve.assign(curve.begin(), curve.end());
  r.pj = pj;
  r.auj = auj;
  return r;
}

}  // namespace anim::eval
