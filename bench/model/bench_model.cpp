// Forward and generation time of FlowMDM sizes on this machine (random weights: speed only).
// Usage: bench_model [--threads N] [--frames T] [--ddpm] [--quick]
#include <time.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "runtime/diffusion/sampler.hpp"
#include "runtime/model/flowmdm.hpp"

namespace {

using Clock = std::chrono::steady_clock;
double secs(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}
// Process CPU time: on a shared, overloaded machine wall time mostly measures the queue.
double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

struct Size {
  const char* name;
  int64_t d, layers, ff;
};

}  // namespace

int main(int argc, char** argv) {
  int threads = 2;
  int64_t T = 300;
  bool ddpm = false, quick = false, fwd_only = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--threads") && i + 1 < argc)
      threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc)
      T = std::atoll(argv[++i]);
    else if (!std::strcmp(argv[i], "--ddpm"))
      ddpm = true;
    else if (!std::strcmp(argv[i], "--quick"))
      quick = true;
    else if (!std::strcmp(argv[i], "--fwd-only"))
      fwd_only = true;
  }
  at::set_num_threads(threads);
  torch::manual_seed(1);
  torch::NoGradGuard ng;
  const double seconds_of_motion = double(T) / 30.0;
  std::vector<Size> sizes = {{"d512_L8_ff1024 (reference)", 512, 8, 1024},
                             {"d384_L6_ff768", 384, 6, 768},
                             {"d256_L6_ff512", 256, 6, 512},
                             {"d256_L4_ff512", 256, 4, 512},
                             {"d192_L4_ff384", 192, 4, 384},
                             {"d128_L4_ff256", 128, 4, 256}};
  std::printf("threads=%d frames=%lld (%.1f s at 30 fps), CFG batch 2, H=100, F=263\n", threads,
              static_cast<long long>(T), seconds_of_motion);
  std::printf(
      "| model | params | fwd B=2 wall ms min/med | fwd CPU ms med | K=10 s | K=20 s | K=50 s | "
      "DDPM-1000 s | RTF K=10/20/50 |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& sz : sizes) {
    anim::model::FlowMDMConfig cfg;
    cfg.input_feats = 263;
    cfg.latent_dim = sz.d;
    cfg.num_layers = sz.layers;
    cfg.ff_size = sz.ff;
    cfg.clip_dim = 256;
    cfg.rpe_horizon = 100;
    anim::model::FlowMDM m(cfg);
    m->eval();
    auto emb = torch::randn({3, cfg.clip_dim});
    auto cond = anim::model::make_composition_conditions({T / 3, T / 3, T - 2 * (T / 3)}, emb);
    auto x = torch::randn({T, 263});
    // Forward timing = one guided step (cond+uncond batched).
    std::vector<double> ft, fc;
    const int reps = quick ? 3 : 7;
    for (int r = 0; r < reps + 1; ++r) {
      auto a = Clock::now();
      const double c0 = cpu_now();
      auto g = anim::diffusion::guided_x0(m, cond, x, 500, r % 2 == 0, 1.5);
      const double c1 = cpu_now();
      auto b = Clock::now();
      if (!g) return 1;
      if (r > 0) {
        ft.push_back(secs(a, b));
        fc.push_back(c1 - c0);
      }
    }
    std::sort(ft.begin(), ft.end());
    std::sort(fc.begin(), fc.end());
    const double fmin = ft.front(), fmed = ft[ft.size() / 2], cmed = fc[fc.size() / 2];
    double ks[3] = {0, 0, 0};
    const int kv[3] = {10, 20, 50};
    for (int i = 0; i < 3; ++i) {
      if (fwd_only) {
        ks[i] = cmed * kv[i];  // estimate from the CPU time of one step
        continue;
      }
      if (quick && kv[i] > 10) {
        ks[i] = ks[0] / 10 * kv[i];
        continue;
      }
      anim::diffusion::SampleOptions o;
      o.steps = kv[i];
      o.seed = 3;
      auto a = Clock::now();
      auto r = anim::diffusion::sample(m, cond, T, 263, o);
      auto b = Clock::now();
      if (!r) {
        std::fprintf(stderr, "%s\n", r.message().c_str());
        return 1;
      }
      ks[i] = secs(a, b);
    }
    char ddpm_s[64];
    if (ddpm) {
      anim::diffusion::SampleOptions o;
      o.steps = 1000;
      auto a = Clock::now();
      auto r = anim::diffusion::sample(m, cond, T, 263, o);
      auto b = Clock::now();
      if (!r) return 1;
      std::snprintf(ddpm_s, sizeof ddpm_s, "%.1f (measured)", secs(a, b));
    } else {
      std::snprintf(ddpm_s, sizeof ddpm_s, "~%.0f (1000 x median fwd)", 1000 * fmed);
    }
    std::printf(
        "| %s | %.2f M | %.1f / %.1f | %.1f | %.2f | %.2f%s | %.2f%s | %s | %.1fx / %.1fx / %.1fx "
        "|\n",
        sz.name, double(m->num_parameters()) / 1e6, 1e3 * fmin, 1e3 * fmed, 1e3 * cmed, ks[0],
        ks[1], quick ? " (extrap.)" : "", ks[2], quick ? " (extrap.)" : "", ddpm_s,
        seconds_of_motion / ks[0], seconds_of_motion / ks[1], seconds_of_motion / ks[2]);
    std::fflush(stdout);
  }
  return 0;
}
