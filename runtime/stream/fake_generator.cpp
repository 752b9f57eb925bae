#include "runtime/stream/fake_generator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>
#include <thread>

namespace anim::stream {
namespace {

constexpr int kF = 9;  // yaw_vel, fwd, root_y, sin, cos, arm, leg, bow, raise
constexpr double kPi = 3.14159265358979323846;

struct Target {
  double yaw_vel = 0, fwd = 0, arm = 0.05, leg = 0.0, bow = 0, raise = 0, freq_hz = 0.4;
};

const std::vector<std::string> kActions = {"walk",  "run",   "wave",  "bow",   "respond",
                                           "turn",  "dance", "kick",  "punch", "bye",
                                           "stand", "idle",  "guide", "call"};

std::vector<std::string> words_of(const std::string& text) {
  std::vector<std::string> w;
  std::string cur;
  for (char c : text) {
    if (std::isalpha(static_cast<unsigned char>(c))) {
      cur += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    } else if (!cur.empty()) {
      w.push_back(cur);
      cur.clear();
    }
  }
  if (!cur.empty()) w.push_back(cur);
  return w;
}

Target target_for(const std::string& text, double fps) {
  Target t;
  const auto w = words_of(text);
  auto has = [&](const char* s) { return std::find(w.begin(), w.end(), s) != w.end(); };
  const double per_frame = 1.0 / fps;
  if (has("walk")) t = {0, 1.3 * per_frame, 0.35, 0.5, 0, 0, 1.8};
  if (has("run")) t = {0, 3.0 * per_frame, 0.7, 0.9, 0.15, 0, 2.6};
  if (has("wave") || has("bye")) t = {0, 0, 0.1, 0.0, 0, 2.6, 1.2};
  if (has("bow")) t = {0, 0, 0.05, 0, 0.9, 0, 0.3};
  if (has("dance")) t = {0.6 * per_frame, 0, 0.9, 0.4, 0.1, 1.0, 2.0};
  if (has("kick")) t = {0, 0, 0.2, 1.1, 0, 0, 1.0};
  if (has("punch")) t = {0, 0, 1.0, 0.1, 0.1, 0.8, 1.5};
  if (has("turn") || has("left") || has("right")) {
    const double dir = has("right") ? -1.0 : 1.0;
    t.yaw_vel = dir * 1.2 * per_frame;
    if (t.leg == 0) t.leg = 0.3, t.freq_hz = 1.4;
  }
  return t;
}

double hash_unit(uint64_t seed, uint64_t salt) {
  uint64_t x = seed * 0x9E3779B97F4A7C15ull + salt * 0xBF58476D1CE4E5B9ull + 0x94D049BB133111EBull;
  x ^= x >> 31;
  x *= 0xD6E8FEB86659FD93ull;
  x ^= x >> 32;
  return static_cast<double>(x % 1000003) / 1000003.0;  // [0, 1)
}

struct State {
  double yaw_vel = 0, fwd = 0, phase = 0, arm = 0.05, leg = 0, bow = 0, raise = 0, freq = 0.4;
};

void write_features(const State& s, float* f) {
  const double bounce = 0.03 * s.leg * std::fabs(std::sin(s.phase));
  f[0] = static_cast<float>(s.yaw_vel);
  f[1] = static_cast<float>(s.fwd);
  f[2] = static_cast<float>(0.92 + bounce - 0.1 * s.bow);
  f[3] = static_cast<float>(std::sin(s.phase));
  f[4] = static_cast<float>(std::cos(s.phase));
  f[5] = static_cast<float>(s.arm);
  f[6] = static_cast<float>(s.leg);
  f[7] = static_cast<float>(s.bow);
  f[8] = static_cast<float>(s.raise);
}

State read_state(const float* f, double freq) {
  State s;
  s.yaw_vel = f[0];
  s.fwd = f[1];
  s.phase = std::atan2(f[3], f[4]);
  s.arm = f[5];
  s.leg = f[6];
  s.bow = f[7];
  s.raise = f[8];
  s.freq = freq;
  return s;
}

// Body-frame joints (faces +z, x to the character's left, y up) from one feature row.
void body_joints(const float* f, float root_y, float* j) {
  const double ph = std::atan2(f[3], f[4]);
  const double arm = f[5], leg = f[6], bow = f[7], raise = f[8];
  auto put = [&](int i, double x, double y, double z) {
    j[3 * i] = static_cast<float>(x);
    j[3 * i + 1] = static_cast<float>(y);
    j[3 * i + 2] = static_cast<float>(z);
  };
  const double y0 = root_y;
  // Upper body leans forward about the hips by `bow`.
  auto lean = [&](int i, double x, double dy, double dz) {
    const double c = std::cos(bow), s = std::sin(bow);
    put(i, x, y0 + dy * c - dz * s, dy * s + dz * c);
  };
  put(0, 0, y0, 0);
  lean(1, 0, 0.12, 0);
  lean(2, 0, 0.32, 0);
  lean(3, 0, 0.50, 0);
  lean(4, 0, 0.62, 0.02);
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;
    const int b = side == 0 ? 5 : 9;
    const double swing = (side == 0 ? 1.0 : -1.0) * arm * std::sin(ph) +
                         (side == 1 ? raise + 0.3 * raise * std::sin(2 * ph) : 0.0);
    lean(b, 0.08 * sx, 0.45, 0);
    lean(b + 1, 0.19 * sx, 0.45, 0);
    const double ex = 0.19 * sx, ey = 0.45 - 0.28 * std::cos(swing), ez = 0.28 * std::sin(swing);
    lean(b + 2, ex, ey, ez);
    lean(b + 3, ex, ey - 0.25 * std::cos(swing * 1.2), ez + 0.25 * std::sin(swing * 1.2));
  }
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;
    const int b = side == 0 ? 13 : 16;
    const double l = (side == 0 ? -1.0 : 1.0) * 0.5 * leg * std::sin(ph);
    const double hx = 0.1 * sx, hy = y0 - 0.05;
    put(b, hx, hy, 0);
    const double ky = hy - 0.42 * std::cos(l), kz = 0.42 * std::sin(l);
    put(b + 1, hx, ky, kz);
    const double knee_bend = std::max(0.0, -l) * 0.8;
    put(b + 2, hx, ky - 0.42 * std::cos(l - knee_bend), kz + 0.42 * std::sin(l - knee_bend));
  }
}

class FakeGenerator final : public WindowGenerator {
 public:
  explicit FakeGenerator(const FakeGeneratorParams& p) : p_(p) {
    skel_.joint_names = {"Hips",       "Spine",      "Chest",      "Neck",       "Head",
                         "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",     "Shoulder_R",
                         "UpperArm_R", "LowerArm_R", "Hand_R",     "UpperLeg_L", "LowerLeg_L",
                         "Foot_L",     "UpperLeg_R", "LowerLeg_R", "Foot_R"};
    skel_.parents = {-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 0, 16, 17};
  }
  int feature_dim() const override { return kF; }
  double fps() const override { return p_.fps; }
  const SkeletonInfo& skeleton() const override { return skel_; }
  std::string describe() const override { return "fake (synthetic stick figure, not a model)"; }
  bool is_fake() const override { return true; }
  std::vector<std::string> known_actions() const override { return kActions; }

  Result<Understanding> understand(const std::string& text) override {
    Understanding u;
    for (const auto& w : words_of(text)) {
      if (std::find(kActions.begin(), kActions.end(), w) != kActions.end()) {
        u.known_words.push_back(w);
        if (u.action.empty()) u.action = w;
      } else if (w == "left" || w == "right") {
        u.known_words.push_back(w);
      } else {
        u.unknown_words.push_back(w);
      }
    }
    if (u.action.empty()) {
      std::ostringstream m;
      m << "no known action in \"" << text << "\"; known actions:";
      for (const auto& a : kActions) m << ' ' << a;
      return error(Errc::kInvalidArgument, m.str());
    }
    return u;
  }

  Status generate(const WindowRequest& req, WindowResult& out) override {
    if (req.total_frames <= 0 || req.context_frames < 0 || req.context_frames > req.total_frames ||
        static_cast<int>(req.known.size()) != req.context_frames * kF ||
        static_cast<int>(req.frame_segment.size()) != req.total_frames)
      return error(Errc::kInvalidArgument, "fake generator: inconsistent window request");
    const int T = req.total_frames, C = req.context_frames;
    out.features.assign(static_cast<size_t>(T) * kF, 0.f);
    std::copy(req.known.begin(), req.known.end(), out.features.begin());
    std::vector<Target> targets;
    for (size_t s = 0; s < req.segments.size(); ++s) {
      Target t = target_for(req.segments[s].text, p_.fps);
      const double jit = 1.0 + 0.1 * (hash_unit(req.seed, s) - 0.5);
      t.arm *= jit;
      t.leg *= jit;
      t.fwd *= jit;
      targets.push_back(t);
    }
    State st;
    if (C > 0) {
      st = read_state(&out.features[static_cast<size_t>(C - 1) * kF],
                      targets[req.frame_segment[C - 1]].freq_hz);
    } else {
      const Target& t0 = targets[req.frame_segment[0]];
      st = {t0.yaw_vel, t0.fwd, 0, t0.arm, t0.leg, t0.bow, t0.raise, t0.freq_hz};
      write_features(st, &out.features[0]);
    }
    const double a = 0.12;
    for (int i = std::max(C, 1); i < T; ++i) {
      const Target& t = targets[req.frame_segment[i]];
      st.yaw_vel += a * (t.yaw_vel - st.yaw_vel);
      st.fwd += a * (t.fwd - st.fwd);
      st.arm += a * (t.arm - st.arm);
      st.leg += a * (t.leg - st.leg);
      st.bow += a * (t.bow - st.bow);
      st.raise += a * (t.raise - st.raise);
      st.freq += a * (t.freq_hz - st.freq);
      st.phase += 2 * kPi * st.freq / p_.fps;
      if (st.phase > kPi) st.phase -= 2 * kPi;
      write_features(st, &out.features[static_cast<size_t>(i) * kF]);
    }
    decode(out.features, T, out.joints);
    if (p_.delay_ms_per_frame > 0) {
      // Sleeps in slices like a sampler's steps, so a cancel is seen as a real model would.
      const auto until = std::chrono::steady_clock::now() +
                         std::chrono::microseconds(static_cast<int64_t>(
                             1000.0 * p_.delay_ms_per_frame * T * req.steps / 10.0));
      while (std::chrono::steady_clock::now() < until) {
        if (req.cancel && req.cancel->load()) return error(Errc::kUnavailable, "cancelled");
        std::this_thread::sleep_until(
            std::min(until, std::chrono::steady_clock::now() + std::chrono::milliseconds(2)));
      }
    }
    return Status::ok();
  }

 private:
  // Causal integration of root velocities from window frame 0 (like HumanML3D's recovery).
  void decode(const std::vector<float>& f, int T, std::vector<float>& joints) const {
    const int J = skel_.joint_count();
    joints.assign(static_cast<size_t>(T) * J * 3, 0.f);
    double yaw = 0, x = 0, z = 0;
    std::vector<float> body(static_cast<size_t>(J) * 3);
    for (int i = 0; i < T; ++i) {
      const float* fi = &f[static_cast<size_t>(i) * kF];
      if (i > 0) {
        const float* fp = &f[static_cast<size_t>(i - 1) * kF];
        x += std::sin(yaw) * fp[1];
        z += std::cos(yaw) * fp[1];
        yaw += fp[0];
      }
      body_joints(fi, fi[2], body.data());
      const double c = std::cos(yaw), s = std::sin(yaw);
      for (int j = 0; j < J; ++j) {
        const double bx = body[3 * j], by = body[3 * j + 1], bz = body[3 * j + 2];
        float* o = &joints[(static_cast<size_t>(i) * J + j) * 3];
        o[0] = static_cast<float>(c * bx + s * bz + x);
        o[1] = static_cast<float>(by);
        o[2] = static_cast<float>(-s * bx + c * bz + z);
      }
    }
  }

  FakeGeneratorParams p_;
  SkeletonInfo skel_;
};

}  // namespace

const std::vector<std::string>& fake_actions() { return kActions; }

std::unique_ptr<WindowGenerator> make_fake_generator(const FakeGeneratorParams& p) {
  return std::make_unique<FakeGenerator>(p);
}

}  // namespace anim::stream
