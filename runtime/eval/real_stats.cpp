#include "runtime/eval/real_stats.hpp"

#include <algorithm>
#include <random>

#include "runtime/data/dataset.hpp"
#include "runtime/skeleton/features.hpp"

namespace anim::eval {

Result<std::vector<float>> features_to_joints(const data::MotionDataset& ds,
                                              const float* normalised, int64_t frames,
                                              int64_t* joints_out) {
  const int64_t F = ds.feature_dim();
  std::vector<float> f(normalised, normalised + frames * F);
  skeleton::denormalize(f, ds.mean(), ds.std());
  auto j = skeleton::recover_positions(ds.layout(), f.data(), frames,
                                       skeleton::NonFinitePolicy::kSanitize);
  if (joints_out) *joints_out = ds.layout().num_joints;
  return j;
}

Result<std::vector<float>> clip_joints(const data::MotionDataset& ds, size_t clip,
                                       int64_t* joints_out) {
  if (clip >= ds.clips().size()) return error(Errc::kOutOfRange, "clip index out of range");
  return features_to_joints(ds, ds.features(clip), ds.clips()[clip].length, joints_out);
}

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto q = [&](double f) {
    return v[std::min(v.size() - 1,
                      static_cast<size_t>(f * static_cast<double>(v.size() - 1) + 0.5))];
  };
  p.p50 = q(0.5);
  p.p90 = q(0.9);
  p.p99 = q(0.99);
  p.p999 = q(0.999);
  p.max = v.back();
  return p;
}

Result<RealJerkStats> measure_real_jerk(const data::MotionDataset& ds, const std::string& split,
                                        int windows, uint64_t seed, int transition_len) {
  RealJerkStats r;
  r.split = split;
  r.fps = ds.fps();
  const auto idx = ds.clips_in_split(split);
  if (idx.empty()) return error(Errc::kNotFound, "measure-real: split '" + split + "' is empty");
  std::vector<double> all, clip_max;
  std::vector<std::vector<float>> joints;
  std::vector<size_t> usable;
  int64_t J = 0;
  double sum = 0;
  for (size_t i : idx) {
    auto j = clip_joints(ds, i, &J);
    if (!j) return error(j.status().code(), ds.clips()[i].name + ": " + j.message());
    const int64_t T = static_cast<int64_t>(j->size()) / (J * 3);
    const auto per = jerk_per_frame(j->data(), T, J);
    if (per.empty()) continue;
    double mx = 0;
    for (double v : per) {
      sum += v;
      mx = std::max(mx, v);
      all.push_back(v);
    }
    clip_max.push_back(mx);
    ++r.clips;
    if (T >= transition_len) {
      joints.push_back(std::move(j).value());
      usable.push_back(i);
    }
  }
  r.frames = static_cast<int64_t>(all.size());
  if (r.frames == 0) return error(Errc::kNotFound, "measure-real: no clip with >= 4 frames");
  r.j_avg = sum / static_cast<double>(r.frames);
  r.per_frame = percentiles(all);
  r.per_clip_max = percentiles(clip_max);
  if (windows > 0 && !joints.empty()) {
    std::mt19937_64 rng(seed);
    std::vector<JointsView> views;
    std::vector<std::vector<int64_t>> taus;
    for (const auto& j : joints)
      views.push_back({j.data(), static_cast<int64_t>(j.size()) / (J * 3), J});
    taus.resize(views.size());
    std::vector<double> single_pj;
    for (int w = 0; w < windows; ++w) {
      const size_t c = static_cast<size_t>(rng() % views.size());
      const int64_t T = views[c].T;
      // A "boundary" tau placed so the whole window is inside the clip.
      const int64_t lo = transition_len / 2, hi = T - (transition_len - transition_len / 2);
      const int64_t tau = lo + static_cast<int64_t>(rng() % static_cast<uint64_t>(hi - lo + 1));
      taus[c].push_back(tau);
      auto one = transition_jerk({views[c]}, {{tau}}, transition_len, r.j_avg);
      if (one) single_pj.push_back(one->pj);
    }
    auto tj = transition_jerk(views, taus, transition_len, r.j_avg);
    if (!tj) return tj.status();
    r.windows_jerk = std::move(tj).value();
    r.windows = windows;
    r.window_pj = percentiles(single_pj);
  }
  return r;
}

}  // namespace anim::eval
