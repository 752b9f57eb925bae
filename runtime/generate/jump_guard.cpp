#include "runtime/generate/jump_guard.hpp"

#include <algorithm>
#include <cmath>

namespace anim::generate {
namespace {

constexpr int kRoot = 0;  // joint 0 of the layout

// Distance joint j moves from frame k to k+1 (m); joints is [frames, J, 3].
double joint_step(const std::vector<float>& joints, int64_t k, int j, int J) {
  const float* a = joints.data() + (k * J + j) * 3;
  const float* b = a + J * 3;
  const double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// Largest joint displacement from frame k to k+1, for every k (size frames - 1).
std::vector<double> frame_steps(const std::vector<float>& joints, int64_t frames, int J) {
  std::vector<double> out(static_cast<size_t>(std::max<int64_t>(0, frames - 1)), 0.0);
  for (int64_t k = 0; k + 1 < frames; ++k) {
    double m = 0.0;
    for (int j = 0; j < J; ++j) m = std::max(m, joint_step(joints, k, j, J));
    out[static_cast<size_t>(k)] = m;
  }
  return out;
}

// How far joint steps k -> k+1 are from the mean of their neighbouring steps (the largest over
// the joints), for every k (size frames - 1); a step at either end is compared with its one
// neighbour. A step that starts or stops within one frame: a kick of 0.27 m between steps of
// 0.02 and 0.10 m scores 0.21 m, and no real clip scores more than 0.148 m.
std::vector<double> step_excess(const std::vector<float>& joints, int64_t frames, int J) {
  const int64_t n = std::max<int64_t>(0, frames - 1);
  std::vector<double> out(static_cast<size_t>(n), 0.0);
  if (n < 2) return out;
  for (int64_t k = 0; k < n; ++k) {
    const int64_t a = k > 0 ? k - 1 : k + 1, b = k + 1 < n ? k + 1 : k - 1;
    double m = 0.0;
    for (int j = 0; j < J; ++j) {
      auto d = [&](int64_t t, int x) {
        return static_cast<double>(joints[static_cast<size_t>(((t + 1) * J + j) * 3 + x)]) -
               joints[static_cast<size_t>((t * J + j) * 3 + x)];
      };
      // Half of an out-and-back (a neighbouring step at least half as long, pointing back) is
      // the flicker rule's business: a lone spike's two steps both score 1.5x its height, and
      // spreading either as a step would overshoot.
      double e2 = 0, len2 = 0, dot_a = 0, dot_b = 0, len2_a = 0, len2_b = 0;
      for (int x = 0; x < 3; ++x) {
        const double e = d(k, x) - 0.5 * (d(a, x) + d(b, x));
        e2 += e * e;
        len2 += d(k, x) * d(k, x);
        dot_a += d(k, x) * d(a, x);
        dot_b += d(k, x) * d(b, x);
        len2_a += d(a, x) * d(a, x);
        len2_b += d(b, x) * d(b, x);
      }
      const bool back = (dot_a < 0 && 4 * len2_a > len2) || (dot_b < 0 && 4 * len2_b > len2);
      if (!back) m = std::max(m, e2);
    }
    out[static_cast<size_t>(k)] = std::sqrt(m);
  }
  return out;
}

double smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

// Feature frames [lo, hi) of the ramp around the step k -> k+1, and the fraction of the step
// each frame carries (0 at the far start, 1 at the far end, ~0.5 at the step).
struct Ramp {
  int64_t lo = 0, hi = 0;
  std::vector<double> r;
};

Ramp make_ramp(int64_t k, int64_t frames, int64_t first_mutable, int ramp) {
  Ramp out;
  const int64_t before = std::clamp<int64_t>(k + 1 - first_mutable, 0, ramp);
  const int64_t after = std::min<int64_t>(ramp, frames - 1 - k);
  out.lo = k + 1 - before;
  out.hi = k + 1 + after;
  const int64_t n = out.hi - out.lo;
  for (int64_t i = 0; i < n; ++i) out.r.push_back(smoothstep((static_cast<double>(i) + 0.5) / n));
  return out;
}

// Pose channels: the step's excess over the local velocity is taken away by adding r * excess
// before the step and subtracting (1 - r) * excess after it.
void spread_step(std::vector<float>& f, int F, int64_t frames, int64_t k, const Ramp& ramp,
                 int offset, int size) {
  auto at = [&](int64_t t, int c) -> float& { return f[static_cast<size_t>(t * F + c)]; };
  for (int c = offset; c < offset + size; ++c) {
    const double step = at(k + 1, c) - at(k, c);
    // At either end of the sequence the one neighbouring velocity there is stands for both.
    const bool has_before = k > 0, has_after = k + 2 < frames;
    const double v_before = has_before ? at(k, c) - at(k - 1, c) : 0.0;
    const double v_after = has_after ? at(k + 2, c) - at(k + 1, c) : 0.0;
    const double v_local = has_before && has_after ? 0.5 * (v_before + v_after)
                           : has_before            ? v_before
                                                   : v_after;
    const double excess = step - v_local;
    for (int64_t t = ramp.lo; t < ramp.hi; ++t) {
      const double r = ramp.r[static_cast<size_t>(t - ramp.lo)];
      at(t, c) += static_cast<float>(t <= k ? r * excess : -(1.0 - r) * excess);
    }
  }
}

// Velocity channels: position frame k+1 integrates velocity frame k, so a root jump is a spike
// there. Its excess is handed out over the ramp's velocity frames with weights summing to 1: the
// same total displacement, at a speed the body can have.
double spike_excess(const std::vector<float>& f, int F, int64_t frames, int64_t k, int c) {
  auto at = [&](int64_t t) { return static_cast<double>(f[static_cast<size_t>(t * F + c)]); };
  const double after = k + 1 < frames ? at(k + 1) : at(k);
  const double a = k > 0 ? at(k - 1) : after;
  const double b = k + 1 < frames ? at(k + 1) : a;
  return at(k) - 0.5 * (a + b);
}

void spread_spike(std::vector<float>& f, int F, int64_t frames, int64_t k, int64_t lo, int64_t hi,
                  int offset, int size) {
  if (hi - lo < 2 || k < lo || k >= hi) return;
  const int64_t n = hi - lo;
  for (int c = offset; c < offset + size; ++c) {
    const double excess = spike_excess(f, F, frames, k, c);
    f[static_cast<size_t>(k * F + c)] -= static_cast<float>(excess);
    for (int64_t t = lo; t < hi; ++t) {
      const double w = smoothstep(static_cast<double>(t - lo + 1) / static_cast<double>(n)) -
                       smoothstep(static_cast<double>(t - lo) / static_cast<double>(n));
      f[static_cast<size_t>(t * F + c)] += static_cast<float>(w * excess);
    }
  }
}

// A single frame out of line (the joint goes there and comes straight back): frame k+1 is
// replaced by the mean of its neighbours. Spreading its two steps as steps would overshoot,
// because each step's neighbouring velocity is the other one.
bool is_outlier(const std::vector<float>& joints, int64_t k, int64_t frames, int J, double limit) {
  if (k + 2 >= frames) return false;
  int worst = 0;
  double best = -1.0;
  // Squared steps summed from float products (not joint_step()'s doubles): changing the
  // rounding could pick another joint on a near tie.
  for (int j = 0; j < J; ++j) {
    const float* a = joints.data() + (k * J + j) * 3;
    double d2 = 0;
    for (int x = 0; x < 3; ++x) d2 += (a[J * 3 + x] - a[x]) * (a[J * 3 + x] - a[x]);
    if (d2 > best) best = d2, worst = j;
  }
  const float* a = joints.data() + (k * J + worst) * 3;
  const float* b = a + J * 3;
  const float* c = b + J * 3;
  double dot = 0, back = 0;
  for (int x = 0; x < 3; ++x) {
    dot += (b[x] - a[x]) * (c[x] - b[x]);
    back += (c[x] - a[x]) * (c[x] - a[x]);
  }
  return dot < 0.0 && std::sqrt(back) <= limit;
}

void replace_by_neighbours(std::vector<float>& f, int F, int64_t t, int offset, int size) {
  for (int c = offset; c < offset + size; ++c) {
    float& x = f[static_cast<size_t>(t * F + c)];
    x = 0.5f * (f[static_cast<size_t>((t - 1) * F + c)] + f[static_cast<size_t>((t + 1) * F + c)]);
  }
}

// The out-and-back root travel of velocity rows k and k+1, shared equally: the same total.
void even_out(std::vector<float>& f, int F, int64_t k, int offset, int size) {
  for (int c = offset; c < offset + size; ++c) {
    float& a = f[static_cast<size_t>(k * F + c)];
    float& b = f[static_cast<size_t>((k + 1) * F + c)];
    a = b = 0.5f * (a + b);
  }
}

// local_vel and contacts of the rows whose motion changed, from the result, as encode() writes
// them: row k holds the displacement k -> k+1 in the facing frame of k (yaw 2 * theta_k, the
// integrated root_ang_vel that recover_positions used). Otherwise a stream's next window would
// be given, as context, a velocity jump the positions no longer have.
void refresh_velocities(const skeleton::FeatureLayout& L, std::vector<float>& f, int64_t frames,
                        int64_t first_mutable, const std::vector<float>& joints,
                        const std::vector<char>& touched) {
  const int F = L.dim, J = L.num_joints;
  double theta = 0.0;
  for (int64_t k = 0; k + 1 < frames; ++k) {
    if (k > 0) theta += f[static_cast<size_t>((k - 1) * F + L.root_ang_vel.offset)];
    if (k < first_mutable ||
        !(touched[static_cast<size_t>(k)] || touched[static_cast<size_t>(k + 1)]))
      continue;
    const double c = std::cos(2.0 * theta), s = std::sin(2.0 * theta);
    for (int j = 0; j < J; ++j) {
      const float* a = joints.data() + (k * J + j) * 3;
      const double dx = a[J * 3] - a[0], dy = a[J * 3 + 1] - a[1], dz = a[J * 3 + 2] - a[2];
      float* lv = f.data() + k * F + L.local_vel_index(j);
      lv[0] = static_cast<float>(c * dx + s * dz);
      lv[1] = static_cast<float>(dy);
      lv[2] = static_cast<float>(-s * dx + c * dz);
    }
    for (size_t i = 0; i < L.contact_joints.size(); ++i) {
      // Squared, as contact_threshold is (m^2), from float products (not joint_step()): a
      // step right at the threshold keeps its contact bit.
      const float* a = joints.data() + (k * J + L.contact_joints[i]) * 3;
      double d2 = 0;
      for (int x = 0; x < 3; ++x) d2 += (a[J * 3 + x] - a[x]) * (a[J * 3 + x] - a[x]);
      f[static_cast<size_t>(k * F + L.contacts.offset) + i] = d2 < L.contact_threshold ? 1.f : 0.f;
    }
  }
}

// Frames t (1 <= t < frames - 1) where some joint is farther than `limit` from the mean of
// frames t - 1 and t + 1 and got there and back (two steps longer than `limit` that point
// against each other): the signature of an alternation or a lone spike. A step between two
// poses (one-sided) is not one; the jump rule below handles those.
std::vector<char> flicker_frames(const std::vector<float>& joints, int64_t frames, int J,
                                 double limit) {
  std::vector<char> out(static_cast<size_t>(std::max<int64_t>(frames, 0)), 0);
  for (int64_t t = 1; t + 1 < frames; ++t) {
    for (int j = 0; j < J; ++j) {
      const float* b = joints.data() + (t * J + j) * 3;
      const float* a = b - J * 3;
      const float* c = b + J * 3;
      double dev2 = 0, dot = 0, in2 = 0, out2 = 0;
      for (int x = 0; x < 3; ++x) {
        const double d = b[x] - 0.5 * (a[x] + c[x]);
        dev2 += d * d;
        dot += (b[x] - a[x]) * (c[x] - b[x]);
        in2 += (b[x] - a[x]) * (b[x] - a[x]);
        out2 += (c[x] - b[x]) * (c[x] - b[x]);
      }
      // Both steps long: next to a step between two poses the joint's own slow motion can
      // point back, but that frame's other step is short.
      const double l2 = limit * limit;
      if (dot < 0.0 && dev2 > l2 && in2 > l2 && out2 > l2) {
        out[static_cast<size_t>(t)] = 1;
        break;
      }
    }
  }
  return out;
}

// [1 2 1]/4 over the rows `rows` of every channel but local_vel and contacts (recomputed later),
// from a copy, so the result does not depend on the order. It has no response at the
// alternation frequency and keeps slow motion (a walk's poses move < 0.01 m from it).
void filter_rows(const skeleton::FeatureLayout& L, std::vector<float>& f, int64_t frames,
                 int64_t first_mutable, const std::vector<int64_t>& rows) {
  const int F = L.dim;
  const std::vector<float> o = f;
  auto at = [&](const std::vector<float>& v, int64_t t, int c) {
    return static_cast<double>(v[static_cast<size_t>(t * F + c)]);
  };
  const skeleton::FeaturePart poses[] = {L.root_height, L.ric, L.rot6d};
  for (int64_t t : rows) {
    if (t < 1 || t + 1 >= frames) continue;
    for (const auto& part : poses)
      for (int c = part.offset; c < part.offset + part.size; ++c)
        f[static_cast<size_t>(t * F + c)] =
            static_cast<float>(0.25 * (at(o, t - 1, c) + at(o, t + 1, c)) + 0.5 * at(o, t, c));
  }
  // The root channels are velocities (row k moves the root from frame k to k+1), so the filter
  // runs on their running sums, the root's path: the path after the filtered rows, and so where
  // the body ends up and which way it faces, stays the same. Frame t's sum is velocity row
  // t - 1, which must not be committed.
  const skeleton::FeaturePart vels[] = {L.root_ang_vel, L.root_lin_vel};
  std::vector<double> path(static_cast<size_t>(frames));
  for (const auto& part : vels)
    for (int c = part.offset; c < part.offset + part.size; ++c) {
      path[0] = 0.0;
      for (int64_t t = 1; t < frames; ++t)
        path[static_cast<size_t>(t)] = path[static_cast<size_t>(t - 1)] + at(o, t - 1, c);
      std::vector<double> smooth = path;
      for (int64_t t : rows)
        if (t >= 1 && t + 1 < frames && t - 1 >= first_mutable)
          smooth[static_cast<size_t>(t)] =
              0.25 * (path[static_cast<size_t>(t - 1)] + path[static_cast<size_t>(t + 1)]) +
              0.5 * path[static_cast<size_t>(t)];
      for (int64_t k = std::max<int64_t>(first_mutable, 0); k + 1 < frames; ++k) {
        const double was = path[static_cast<size_t>(k + 1)] - path[static_cast<size_t>(k)];
        const double now = smooth[static_cast<size_t>(k + 1)] - smooth[static_cast<size_t>(k)];
        if (now != was) f[static_cast<size_t>(k * F + c)] = static_cast<float>(now);
      }
    }
}

// smooth_jumps' passes over one sequence: the features it edits, the joints decoded from them
// and the per-step measures the passes read.
class JumpSmoother {
 public:
  JumpSmoother(const skeleton::FeatureLayout& layout, std::vector<float>& features, int64_t frames,
               int64_t first_mutable, const JumpGuardOptions& o, std::vector<float>& joints)
      : L_(layout),
        f_(features),
        frames_(frames),
        first_mutable_(first_mutable),
        o_(o),
        joints_(joints),
        F_(layout.dim),
        J_(layout.num_joints) {}

  // Decodes the joints from the features again.
  Status recover() {
    auto p = skeleton::decode_positions(L_, f_.data(), frames_, o_.decode);
    if (!p) return p.status();
    joints_ = std::move(*p);
    return Status::ok();
  }

  Result<JumpGuardReport> run() {
    if (Status s = recover(); !s) return s;
    JumpGuardReport rep;
    steps_ = frame_steps(joints_, frames_, J_);
    for (double s : steps_) rep.max_step_before = std::max(rep.max_step_before, s);
    rep.max_step_after = rep.max_step_before;
    if (o_.max_joint_speed == 0.0) return rep;
    limit_ = o_.max_joint_speed / o_.fps;  // metres per frame
    first_mutable_ = std::clamp<int64_t>(first_mutable_, 0, frames_);
    // A jump: a step faster than the limit, or (with max_joint_deviation) one that differs from
    // its neighbouring steps by more than that: the same excess over the local velocity that
    // the ramp takes away.
    use_deviation_ = o_.max_joint_deviation > 0.0;
    if (use_deviation_) excess_ = step_excess(joints_, frames_, J_);
    rep.jumps_found = count();
    touched_.assign(static_cast<size_t>(frames_), 0);
    if (use_deviation_)
      if (Status st = remove_flickers(rep); !st) return st;
    if (rep.flickers_found > 0) measure();
    for (int pass = 0; pass < o_.max_passes && count() > 0; ++pass) {
      smooth_pass();
      if (Status st = recover(); !st) return st;
      measure();
    }
    if (std::find(touched_.begin(), touched_.end(), 1) != touched_.end())
      refresh_velocities(L_, f_, frames_, first_mutable_, joints_, touched_);
    rep.jumps_left = count();
    rep.max_step_after = 0.0;
    for (double s : steps_) rep.max_step_after = std::max(rep.max_step_after, s);
    return rep;
  }

 private:
  // Only the step that scores highest around it: the steps next to a jump score half of it,
  // and spreading them as well would push the other way.
  bool is_jump(int64_t k) const {
    if (steps_[static_cast<size_t>(k)] > limit_) return true;
    if (!use_deviation_) return false;
    const auto e = [&](int64_t i) {
      return i < 0 || i >= frames_ - 1 ? 0.0 : excess_[static_cast<size_t>(i)];
    };
    return e(k) > o_.max_joint_deviation && e(k) >= e(k - 1) && e(k) >= e(k + 1);
  }

  int count() const {
    int n = 0;
    // Steps into or inside the committed frames are history: nothing can change them.
    for (int64_t k = std::max<int64_t>(first_mutable_ - 1, 0); k < frames_ - 1; ++k)
      n += is_jump(k);
    return n;
  }

  void mark(int64_t lo, int64_t hi) {
    for (int64_t t = std::max<int64_t>(lo, 0); t < std::min(hi, frames_); ++t)
      touched_[static_cast<size_t>(t)] = 1;
  }

  void measure() {
    steps_ = frame_steps(joints_, frames_, J_);
    if (use_deviation_) excess_ = step_excess(joints_, frames_, J_);
  }

  int count_flickers(const std::vector<char>& fl) const {
    int n = 0;
    for (int64_t t = std::max<int64_t>(first_mutable_, 1); t < frames_; ++t)
      n += fl[static_cast<size_t>(t)];
    return n;
  }

  // A flicker at frame t needs rows t-1..t+1 of poses and velocity rows t-1, t (position t
  // integrates row t-1); committed rows stay as they are and only serve as neighbours.
  Status remove_flickers(JumpGuardReport& rep) {
    // Two thirds of the limit: a lone spike that far out of line has steps that score the full
    // limit against their neighbours, so the kick rule (which leaves out-and-backs to this one)
    // and this rule meet; real clips stay below it (0.108 m against 0.133 at the default 0.2).
    const double flicker_limit = o_.max_joint_deviation * (2.0 / 3.0);
    auto fl = flicker_frames(joints_, frames_, J_, flicker_limit);
    rep.flickers_found = count_flickers(fl);
    for (int pass = 0; pass < o_.max_passes + 1 && count_flickers(fl) > 0; ++pass) {
      std::vector<int64_t> rows;
      for (int64_t t = std::max<int64_t>(first_mutable_, 1); t < frames_; ++t) {
        if (!fl[static_cast<size_t>(t)]) continue;
        for (int64_t r = t - 1; r <= t + 1; ++r)
          if (r >= first_mutable_ && (rows.empty() || rows.back() < r)) rows.push_back(r);
      }
      filter_rows(L_, f_, frames_, first_mutable_, rows);
      for (int64_t r : rows) mark(r, r + 1);
      if (Status st = recover(); !st) return st;
      fl = flicker_frames(joints_, frames_, J_, flicker_limit);
    }
    rep.flickers_left = count_flickers(fl);
    return Status::ok();
  }

  // One pass over the mutable steps: an outlier frame is replaced by its neighbours, any other
  // jump is spread over a ramp (and the root's velocity spike with it).
  void smooth_pass() {
    const skeleton::FeaturePart pose_parts[] = {L_.root_height, L_.ric, L_.rot6d};
    for (int64_t k = std::max<int64_t>(first_mutable_ - 1, 0); k < frames_ - 1; ++k) {
      if (!is_jump(k)) continue;
      if (k + 2 < frames_ && k + 1 >= first_mutable_ &&
          steps_[static_cast<size_t>(k + 1)] > limit_ &&
          is_outlier(joints_, k, frames_, J_, limit_)) {
        for (const auto& part : pose_parts)
          replace_by_neighbours(f_, F_, k + 1, part.offset, part.size);
        mark(k + 1, k + 2);
        // Velocity row k leads into the outlier; it is history when k is committed.
        if (k >= first_mutable_ && joint_step(joints_, k, kRoot, J_) > limit_) {
          even_out(f_, F_, k, L_.root_ang_vel.offset, L_.root_ang_vel.size);
          even_out(f_, F_, k, L_.root_lin_vel.offset, L_.root_lin_vel.size);
          mark(k, k + 1);
        }
        ++k;  // the way back is handled with it
        continue;
      }
      const Ramp ramp = make_ramp(k, frames_, first_mutable_, o_.ramp_frames);
      if (ramp.hi - ramp.lo < 2) continue;
      for (const auto& part : pose_parts)
        spread_step(f_, F_, frames_, k, ramp, part.offset, part.size);
      mark(ramp.lo, ramp.hi);
      // The facing frame turns by 2 * root_ang_vel, so a yaw spike e swings a point 1 m from
      // the root by about 2e metres: a jump of the whole body while the root stays put.
      const bool root_jumped =
          joint_step(joints_, k, kRoot, J_) > limit_ ||
          2.0 * std::abs(spike_excess(f_, F_, frames_, k, L_.root_ang_vel.offset)) > 0.5 * limit_;
      // Velocity rows before first_mutable are committed, like every other channel there.
      if (root_jumped) {
        const int64_t lo = std::max<int64_t>(ramp.lo - 1, first_mutable_), hi = ramp.hi - 1;
        spread_spike(f_, F_, frames_, k, lo, hi, L_.root_ang_vel.offset, L_.root_ang_vel.size);
        spread_spike(f_, F_, frames_, k, lo, hi, L_.root_lin_vel.offset, L_.root_lin_vel.size);
        mark(lo, hi);
      }
    }
  }

  const skeleton::FeatureLayout& L_;
  std::vector<float>& f_;
  const int64_t frames_;
  int64_t first_mutable_;
  const JumpGuardOptions& o_;
  std::vector<float>& joints_;
  const int F_, J_;
  double limit_ = 0.0;
  bool use_deviation_ = false;
  std::vector<double> steps_, excess_;
  std::vector<char> touched_;
};

}  // namespace

Result<JumpGuardReport> smooth_jumps(const skeleton::FeatureLayout& layout,
                                     std::vector<float>& features, int64_t frames,
                                     int64_t first_mutable, const JumpGuardOptions& o,
                                     std::vector<float>& joints) {
  const int F = layout.dim;
  if (frames < 0 || static_cast<int64_t>(features.size()) != frames * F)
    return error(Errc::kInvalidArgument, "jump guard: features are not [frames, F]");
  if (!(o.max_joint_speed >= 0.0) || !(o.fps > 0.0) || o.ramp_frames < 1 || o.max_passes < 1 ||
      !(o.max_joint_deviation >= 0.0))
    return error(Errc::kInvalidArgument, "jump guard: bad options");
  return JumpSmoother(layout, features, frames, first_mutable, o, joints).run();
}

}  // namespace anim::generate
