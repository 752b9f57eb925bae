// Jerk and one-frame steps of each features -> joints decode (runtime/skeleton/decode.hpp), on
// feature files written by `motion generate --features` and on the real clips of a dataset
// cache. Torch-free: re-run it on any bundle's output. See bench/results/decode.md.
//
//   decode_bench --dataset build/dataset --weights 1,4,16 out_s1.npy out_s2.npy ...
//   decode_bench --decode fused --weight 4 --out joints.npy features.npy   (one file -> joints)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "runtime/core/npy.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/generate/jump_guard.hpp"
#include "runtime/metrics/jerk.hpp"
#include "runtime/skeleton/decode.hpp"

namespace sk = anim::skeleton;

namespace {

struct Figures {
  double jerk_sum = 0;  // sum of per-frame jerk over every frame (m/frame^3)
  int64_t jerk_frames = 0;
  double max_step = 0;  // largest one-frame joint step (m)
  double dev_sum = 0;   // sum over frames and joints of |p - p_ric| (m)
  int64_t dev_count = 0;
  double dev_max = 0;
  std::vector<float> devs;  // every joint-frame distance from ric, for the percentile
  double max_seq_jerk = 0;  // largest per-sequence mean jerk (m/frame^3)

  void add(const std::vector<float>& p, const std::vector<float>& ric, int64_t T, int J) {
    const auto jerk = anim::eval::jerk_per_frame(p.data(), T, J);
    double s = 0;
    for (double v : jerk) s += v;
    jerk_sum += s;
    jerk_frames += static_cast<int64_t>(jerk.size());
    if (!jerk.empty()) max_seq_jerk = std::max(max_seq_jerk, s / static_cast<double>(jerk.size()));
    for (int64_t k = 0; k < T; ++k)
      for (int j = 0; j < J; ++j) {
        const float* a = p.data() + (k * J + j) * 3;
        const float* r = ric.data() + (k * J + j) * 3;
        const double d = std::hypot(double{a[0]} - r[0], double{a[1]} - r[1], double{a[2]} - r[2]);
        dev_sum += d;
        ++dev_count;
        dev_max = std::max(dev_max, d);
        devs.push_back(static_cast<float>(d));
        if (k + 1 < T) {
          const float* b = a + J * 3;
          max_step = std::max(
              max_step, std::hypot(double{b[0]} - a[0], double{b[1]} - a[1], double{b[2]} - a[2]));
        }
      }
  }
  double jerk() const { return jerk_frames ? jerk_sum / static_cast<double>(jerk_frames) : 0; }
  double dev_mean() const { return dev_count ? dev_sum / static_cast<double>(dev_count) : 0; }
  double dev_p99() {
    if (devs.empty()) return 0;
    auto k =
        devs.begin() + static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(devs.size() - 1));
    std::nth_element(devs.begin(), k, devs.end());
    return *k;
  }
};

// Largest joint displacement from frame k - 1 to frame k (m).
double joint_step(const std::vector<float>& p, int64_t k, int J) {
  double m = 0;
  for (int j = 0; j < J; ++j) {
    const float* a = p.data() + ((k - 1) * J + j) * 3;
    const float* b = a + J * 3;
    m = std::max(m, std::hypot(double{b[0]} - a[0], double{b[1]} - a[1], double{b[2]} - a[2]));
  }
  return m;
}

// The joints a stream would publish from one sequence of features: windows of `context` +
// `horizon` rows every `commit` frames, each decoded on its own with its context pinned (as
// runtime/engine/model_generator.cpp does), placed in the world by the ric root and heading of
// its first frame (what the stream's aligner finds, exactly, for the ric path), and `commit`
// frames published after the context. The first window also publishes its context (ric).
// `seams` receives the first frame of every window's published frames after the first.
anim::Result<std::vector<float>> stream_publish(const sk::FeatureLayout& L,
                                                const std::vector<float>& f, int64_t T,
                                                const std::vector<float>& ric, sk::DecodeOptions o,
                                                int64_t context, int64_t horizon, int64_t commit,
                                                std::vector<int64_t>& seams) {
  const int J = L.num_joints, F = L.dim;
  std::vector<float> out(ric.begin(), ric.begin() + context * J * 3);
  double th = 0;  // integrated root_ang_vel up to the window's first frame
  int64_t at = 0;
  for (int64_t s = 0; s + context + horizon <= T; s += commit) {
    for (; at < s; ++at) th += f[static_cast<size_t>(at * F + L.root_ang_vel.offset)];
    o.pinned_frames = context;
    auto w = sk::decode_positions(L, f.data() + s * F, context + horizon, o);
    if (!w) return w.status();
    const double c = std::cos(-2 * th), sn = std::sin(-2 * th);
    const float rx = ric[static_cast<size_t>(s * J * 3)],
                rz = ric[static_cast<size_t>(s * J * 3 + 2)];
    if (s > 0) seams.push_back(s + context);
    for (int64_t k = context; k < context + commit; ++k)
      for (int j = 0; j < J; ++j) {
        const float* q = w->data() + (k * J + j) * 3;
        out.push_back(static_cast<float>(c * q[0] + sn * q[2] + rx));
        out.push_back(q[1]);
        out.push_back(static_cast<float>(-sn * q[0] + c * q[2] + rz));
      }
  }
  return out;
}

struct Method {
  std::string label;
  sk::DecodeOptions options;
};

std::vector<double> parse_list(const std::string& s) {
  std::vector<double> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(std::stod(item));
  return out;
}

void print_row(const std::string& source, const Method& m, Figures& f, double ref_jerk) {
  char ratio[32] = "-";  // no real clips read (no --dataset)
  if (ref_jerk > 0) std::snprintf(ratio, sizeof ratio, "%.2fx", f.jerk() / ref_jerk);
  std::printf("| %s | %s | %.4f | %s | %.4f | %.3f | %.4f | %.3f | %.3f |\n", source.c_str(),
              m.label.c_str(), f.jerk(), ratio, f.max_seq_jerk, f.max_step, f.dev_mean(),
              f.dev_p99(), f.dev_max);
}

}  // namespace

int main(int argc, char** argv) {
  std::string dataset;
  std::vector<double> weights = {1, 4, 16};
  std::vector<std::string> files;
  int64_t max_clips = -1;
  std::string decode, out;
  double weight = sk::kDefaultFusedVelocityWeight;
  double guard_speed = 0, guard_deviation = 0;
  std::vector<double> stream_sim;  // context, horizon, commit (frames)
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << a << " needs a value\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--dataset") {
      dataset = next();
    } else if (a == "--weights") {
      weights = parse_list(next());
    } else if (a == "--max-clips") {
      max_clips = std::stoll(next());
    } else if (a == "--decode") {
      decode = next();
    } else if (a == "--weight") {
      weight = std::stod(next());
    } else if (a == "--jump-guard") {
      // SPEED[,DEVIATION]: also measure each decode after the jump guard (as motion generate
      // runs it with the bundle's keys), model files only.
      const auto v = parse_list(next());
      guard_speed = v.empty() ? 0 : v[0];
      guard_deviation = v.size() > 1 ? v[1] : 0;
    } else if (a == "--stream-sim") {
      // CONTEXT,HORIZON,COMMIT: also decode each file window by window as the stream would
      // (context rows pinned), publishing COMMIT frames per window; see stream_publish().
      stream_sim = parse_list(next());
    } else if (a == "--out") {
      out = next();
    } else if (a == "--help" || a == "-h") {
      std::cout << "usage: decode_bench [--dataset DIR] [--weights W1,W2,..] [--max-clips N] "
                   "[--jump-guard SPEED[,DEVIATION]] "
                   "FEATURES.npy...\n  FEATURES.npy: denormalised [T, F] (motion generate "
                   "--features), bandai layout\n";
      return 0;
    } else {
      files.push_back(a);
    }
  }
  const sk::FeatureLayout& L = sk::bandai_layout();
  const int J = L.num_joints;
  if (!out.empty()) {
    // Conversion mode: joints of one features file, for scripts such as action_check.py.
    auto method = sk::parse_decode(decode.empty() ? "ric" : decode);
    if (!method || files.size() != 1) {
      std::cerr << (method ? "--out takes exactly one features file" : method.message()) << "\n";
      return 2;
    }
    auto a = anim::npy::read(files[0]);
    if (!a || a->shape.size() != 2 || a->shape[1] != L.dim) {
      std::cerr << files[0] << ": not a [T, " << L.dim << "] features file\n";
      return 1;
    }
    const std::vector<float> f = a->to_float();
    auto p = sk::decode_positions(L, f.data(), a->shape[0], {*method, weight});
    if (!p) {
      std::cerr << p.message() << "\n";
      return 1;
    }
    auto st = anim::npy::write(out, {a->shape[0], J, 3}, *p);
    if (!st) {
      std::cerr << st.message() << "\n";
      return 1;
    }
    return 0;
  }
  std::vector<Method> methods = {{"ric", {sk::Decode::kRic, 0}}, {"fk", {sk::Decode::kFk, 0}}};
  for (double w : weights) {
    std::ostringstream s;
    s << "fused w=" << w;
    methods.push_back({s.str(), {sk::Decode::kFused, w}});
  }
  auto run = [&](const float* f, int64_t T, std::vector<Figures>& figs) -> bool {
    auto ric = sk::recover_positions(L, f, T);
    if (!ric) {
      std::cerr << ric.message() << "\n";
      return false;
    }
    for (size_t m = 0; m < methods.size(); ++m) {
      auto p = sk::decode_positions(L, f, T, methods[m].options);
      if (!p) {
        std::cerr << methods[m].label << ": " << p.message() << "\n";
        return false;
      }
      figs[m].add(*p, *ric, T, J);
    }
    return true;
  };

  std::printf(
      "| source | decode | mean jerk (m/frame^3) | vs real ric | worst sequence jerk | max "
      "one-frame step (m) | dist. from ric: mean | p99 | max (m) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  double real_jerk = 0;
  if (!dataset.empty()) {
    auto ds = anim::data::MotionDataset::load(dataset);
    if (!ds) {
      std::cerr << ds.message() << "\n";
      return 1;
    }
    if (ds->feature_dim() != L.dim) {
      std::cerr << "dataset is not the bandai layout\n";
      return 1;
    }
    std::vector<Figures> figs(methods.size());
    size_t n = ds->clips().size();
    if (max_clips > 0) n = std::min(n, static_cast<size_t>(max_clips));
    for (size_t c = 0; c < n; ++c) {
      const auto& info = ds->clips()[c];
      std::vector<float> f(ds->features(c), ds->features(c) + info.length * L.dim);
      sk::denormalize(f, ds->mean(), ds->std());
      if (!run(f.data(), info.length, figs)) return 1;
    }
    real_jerk = figs[0].jerk();
    for (size_t m = 0; m < methods.size(); ++m)
      print_row("real (" + std::to_string(n) + " clips)", methods[m], figs[m], real_jerk);
  }
  if (!files.empty()) {
    std::vector<Figures> figs(methods.size());
    for (const auto& path : files) {
      auto a = anim::npy::read(path);
      if (!a) {
        std::cerr << a.message() << "\n";
        return 1;
      }
      if (a->shape.size() != 2 || a->shape[1] != L.dim) {
        std::cerr << path << ": expected [T, " << L.dim << "], got "
                  << anim::npy::shape_to_string(a->shape) << "\n";
        return 1;
      }
      const std::vector<float> f = a->to_float();
      if (!run(f.data(), a->shape[0], figs)) return 1;
    }
    for (size_t m = 0; m < methods.size(); ++m)
      print_row("model (" + std::to_string(files.size()) + " files)", methods[m], figs[m],
                real_jerk);
    if (stream_sim.size() == 3) {
      std::vector<Figures> sfigs(methods.size());
      double seam_max[2] = {0, 0};  // largest step at a window seam: fused windows, one decode
      for (const auto& path : files) {
        auto a = anim::npy::read(path);
        if (!a) return 1;
        const std::vector<float> f = a->to_float();
        const int64_t T = a->shape[0];
        auto ric = sk::recover_positions(L, f.data(), T);
        if (!ric) return 1;
        for (size_t m = 0; m < methods.size(); ++m) {
          std::vector<int64_t> seams;
          auto pub = stream_publish(
              L, f, T, *ric, methods[m].options, static_cast<int64_t>(stream_sim[0]),
              static_cast<int64_t>(stream_sim[1]), static_cast<int64_t>(stream_sim[2]), seams);
          if (!pub) {
            std::cerr << path << ": " << pub.message() << "\n";
            return 1;
          }
          const int64_t n = static_cast<int64_t>(pub->size()) / (J * 3);
          std::vector<float> ric_n(ric->begin(), ric->begin() + n * J * 3);
          sfigs[m].add(*pub, ric_n, n, J);
          if (methods[m].options.method == sk::Decode::kFused &&
              methods[m].options.velocity_weight == weight) {
            auto whole = sk::decode_positions(L, f.data(), T, methods[m].options);
            if (!whole) return 1;
            for (int64_t k : seams) {
              seam_max[0] = std::max(seam_max[0], joint_step(*pub, k, J));
              seam_max[1] = std::max(seam_max[1], joint_step(*whole, k, J));
            }
          }
        }
      }
      for (size_t m = 0; m < methods.size(); ++m)
        print_row("model, stream windows", methods[m], sfigs[m], real_jerk);
      std::printf(
          "\nfused w=%g at the window seams: largest step %.3f m window by window, %.3f m "
          "decoding the whole file at once\n",
          weight, seam_max[0], seam_max[1]);
    }
    if (guard_speed > 0) {
      // Distances stay measured from the unguarded ric joints: what the guard and the decode
      // together move.
      std::vector<Figures> gfigs(methods.size());
      for (const auto& path : files) {
        auto a = anim::npy::read(path);
        if (!a) return 1;
        const std::vector<float> f0 = a->to_float();
        const int64_t T = a->shape[0];
        auto ric = sk::recover_positions(L, f0.data(), T);
        if (!ric) return 1;
        for (size_t m = 0; m < methods.size(); ++m) {
          std::vector<float> f = f0, joints;
          anim::generate::JumpGuardOptions jg;
          jg.max_joint_speed = guard_speed;
          jg.max_joint_deviation = guard_deviation;
          jg.fps = L.fps;
          jg.decode = methods[m].options;
          auto g = anim::generate::smooth_jumps(L, f, T, 0, jg, joints);
          if (!g) {
            std::cerr << path << ": " << g.message() << "\n";
            return 1;
          }
          gfigs[m].add(joints, *ric, T, J);
        }
      }
      for (size_t m = 0; m < methods.size(); ++m)
        print_row("model + jump guard", methods[m], gfigs[m], real_jerk);
    }
  }
  return 0;
}
