// Cycle time of one streaming window on the model, per window size, steps and guidance: the
// figures the commit horizon and the interrupt cycle are sized from (bench/results/stream.md).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <sstream>
#include <vector>

#include "runtime/engine/model_generator.hpp"

using namespace anim;

namespace {
std::vector<int> parse_list(const std::string& s) {
  std::vector<int> v;
  std::stringstream ss(s);
  std::string t;
  while (std::getline(ss, t, ','))
    if (!t.empty()) v.push_back(std::stoi(t));
  return v;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_window: model cycle time per window size / steps / guidance"};
  engine::ModelParams mp;
  std::string horizons = "10,15,20,30,60", steps_list = "2,4,10", guid = "1,1.5";
  int context = 30, reps = 3;
  app.add_option("--bundle", mp.bundle)->required();
  app.add_option("--context", context)->capture_default_str();
  app.add_option("--horizons", horizons, "comma list of upcoming frames")->capture_default_str();
  app.add_option("--steps", steps_list, "comma list")->capture_default_str();
  app.add_option("--guidance", guid, "comma list")->capture_default_str();
  app.add_option("--reps", reps)->capture_default_str();
  app.add_option("--torch-threads", mp.torch_threads)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  std::vector<double> gs;
  {
    std::stringstream ss(guid);
    std::string t;
    while (std::getline(ss, t, ',')) gs.push_back(std::stod(t));
  }
  auto gen = engine::make_model_generator(mp);
  if (!gen) {
    std::cerr << "bench_window: " << gen.message() << "\n";
    return 1;
  }
  auto& g = **gen;
  const auto actions = g.known_actions();
  if (actions.empty()) {
    std::cerr << "bench_window: the model knows no actions\n";
    return 1;
  }
  const int F = g.feature_dim();
  std::printf("model: %s, context %d, reps %d (median ms, min ms)\n", g.describe().c_str(), context,
              reps);
  std::printf("%8s %6s %8s %10s %10s %8s\n", "horizon", "steps", "guidance", "median_ms", "min_ms",
              "RTF");
  for (double gd : gs)
    for (int st : parse_list(steps_list))
      for (int h : parse_list(horizons)) {
        stream::WindowRequest req;
        req.context_frames = context;
        req.total_frames = context + h;
        req.known.assign(static_cast<size_t>(context) * F, 0.f);
        stream::WindowSegment seg;
        seg.text = actions[0];
        seg.first = 0;
        seg.length = req.total_frames;
        req.segments = {seg};
        req.frame_segment.assign(static_cast<size_t>(req.total_frames), 0);
        req.steps = st;
        req.guidance = gd;
        std::vector<double> ms;
        for (int r = 0; r < reps + 1; ++r) {  // first run is warm-up
          stream::WindowResult out;
          req.seed = static_cast<uint64_t>(r);
          const auto t0 = std::chrono::steady_clock::now();
          if (auto s = g.generate(req, out); !s.is_ok()) {
            std::cerr << "bench_window: " << s.message() << "\n";
            return 1;
          }
          if (r > 0)
            ms.push_back(
                std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                    .count());
        }
        std::sort(ms.begin(), ms.end());
        const double med = ms[ms.size() / 2];
        std::printf("%8d %6d %8.2f %10.1f %10.1f %7.1fx\n", h, st, gd, med, ms.front(),
                    h / g.fps() / (med / 1000.0));
        std::fflush(stdout);
      }
  return 0;
}
