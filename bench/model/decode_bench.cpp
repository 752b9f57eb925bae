// Jerk and one-frame steps of each features -> joints decode (retarget/skeleton/decode.hpp), on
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

#include "retarget/skeleton/decode.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/eval/jerk.hpp"
#include "runtime/generate/jump_guard.hpp"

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
  std::printf("| %s | %s | %.4f | %.2fx | %.4f | %.3f | %.4f | %.3f | %.3f |\n", source.c_str(),
              m.label.c_str(), f.jerk(), ref_jerk > 0 ? f.jerk() / ref_jerk : 0.0, f.max_seq_jerk,
              f.max_step, f.dev_mean(), f.dev_p99(), f.dev_max);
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
