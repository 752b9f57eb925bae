// Retargeting throughput on one core: steady-state per-frame IK (warm-started) over a real mocap
// clip played forward and backward (so there is no reset / cold first frame inside the timing).
// Usage: bench_retarget [CLIP.bvh] [passes]; default clip is extracted from the shared Bandai
// tarball into /tmp.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "retarget/robot/retargeter.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

int main(int argc, char** argv) {
  std::string clip = argc > 1 ? argv[1] : "";
  const int passes = argc > 2 ? std::atoi(argv[2]) : 20;
  if (clip.empty()) {
    const std::string member =
        "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk_normal_001.bvh";
    const std::string cmd = "mkdir -p /tmp/anim_bench_retarget && tar -xJf '" +
                            std::string(ANIM_SHARED_DIR) +
                            "/data/bandai-namco/Bandai-Namco-Research-Motiondataset-1.tar.xz' -C "
                            "/tmp/anim_bench_retarget '" +
                            member + "'";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "cannot extract the benchmark clip\n");
      return 1;
    }
    clip = "/tmp/anim_bench_retarget/" + member;
  }
  auto m = anim::skeleton::read_bvh(clip, 0.01);
  if (!m) {
    std::fprintf(stderr, "%s\n", m.message().c_str());
    return 1;
  }
  const std::vector<float> pos = anim::skeleton::world_positions(*m);
  const size_t J = static_cast<size_t>(m->num_joints());
  const int T = static_cast<int>(m->frames);
  std::printf("clip %s: %d frames, %zu joints\n", clip.c_str(), T, J);
  for (const char* cfg : {"g1.toml", "h1.toml", "default_humanoid.toml"}) {
    auto r = anim::retarget::Retargeter::from_config_file(
        std::string(ANIM_SOURCE_DIR) + "/config/robots/" + cfg, m->skeleton.names);
    if (!r) {
      std::fprintf(stderr, "%s\n", r.message().c_str());
      return 1;
    }
    (void)(*r)->step(pos.data());  // cold first frame outside the timing
    std::vector<double> rates;
    for (int p = 0; p < passes; ++p) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < T; ++k) {
        const int f = (p % 2 == 0) ? k : T - 1 - k;
        auto s = (*r)->step(pos.data() + static_cast<size_t>(f) * J * 3);
        if (!s) return 1;
      }
      const double dt =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      rates.push_back(T / dt);
    }
    std::sort(rates.begin(), rates.end());
    std::printf(
        "%-22s dof %2d  iterations/frame %d  frames/s median %.0f  min %.0f  max %.0f  (%.1f "
        "us/frame)\n",
        cfg, (*r)->model().dof(), (*r)->config().solver.iterations, rates[rates.size() / 2],
        rates.front(), rates.back(), 1e6 / rates[rates.size() / 2]);
  }
  return 0;
}
