// Where a training step's time goes: runs STEPS steps of `motion train`'s session on the
// dataset cache under LibTorch's CPU profiler and prints the operators by self time (their own
// time, children excluded), forward and backward (autograd's *Backward nodes) together.
// This VM has no hardware sampling (perf records no samples), so the operator-level profiler
// is the tool. Usage:
//   train_profile --config config/train/v2.toml [--steps 20] [--warmup 3] [--top 30]
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include "runtime/data/dataset.hpp"
#include "runtime/text/from_phrases.hpp"
#include "runtime/train/batch_sampler.hpp"
#include "runtime/train/session.hpp"
#include "runtime/train/train_config.hpp"

namespace {

struct OpTime {
  double self_us = 0;
  int64_t calls = 0;
};

// Self time per operator name from the profiler's push/pop ranges of every thread.
std::map<std::string, OpTime> self_times(
    const torch::autograd::profiler::thread_event_lists& lists) {
  using torch::autograd::profiler::EventKind;
  using torch::autograd::profiler::LegacyEvent;
  std::map<std::string, OpTime> out;
  for (const auto& list : lists) {
    struct Open {
      const LegacyEvent* start;
      double children_us;
    };
    std::vector<Open> stack;
    for (const auto& e : list) {
      if (e.kind() == EventKind::PushRange) {
        stack.push_back({&e, 0.0});
      } else if (e.kind() == EventKind::PopRange && !stack.empty()) {
        const Open o = stack.back();
        stack.pop_back();
        const double incl = o.start->cpuElapsedUs(e);
        auto& t = out[o.start->name()];
        t.self_us += incl - o.children_us;
        ++t.calls;
        if (!stack.empty()) stack.back().children_us += incl;
      }
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Operator self times of training steps"};
  std::string config, data_dir;
  int steps = 20, warmup = 3, top = 30;
  app.add_option("--config", config, "training config TOML")->required();
  app.add_option("--data", data_dir, "dataset cache (default: the config's [data] dir)");
  app.add_option("--steps", steps, "profiled steps")->check(CLI::Range(1, 10000));
  app.add_option("--warmup", warmup, "unprofiled steps first")->check(CLI::Range(0, 10000));
  app.add_option("--top", top, "operators listed")->check(CLI::Range(1, 1000));
  CLI11_PARSE(app, argc, argv);

  auto cfg = anim::train::load_train_config(config);
  if (!cfg) {
    std::cerr << "train_profile: " << cfg.message() << "\n";
    return 1;
  }
  if (!data_dir.empty()) cfg->data_dir = data_dir;
  auto ds = anim::data::MotionDataset::load(cfg->data_dir);
  if (!ds) {
    std::cerr << "train_profile: dataset: " << ds.message() << "\n";
    return 1;
  }
  cfg->model.input_feats = ds->feature_dim();
  auto vocab = anim::text::vocabulary_from_phrases();
  if (!vocab) {
    std::cerr << "train_profile: " << vocab.message() << "\n";
    return 1;
  }
  torch::set_num_threads(cfg->optim.threads);
  const auto train = anim::train::clips_from_dataset(*ds, "train");
  anim::train::TrainingSession s(*cfg, std::move(*vocab), train, nullptr);
  for (int i = 0; i < warmup; ++i) s.step();

  using torch::autograd::profiler::ProfilerConfig;
  using torch::autograd::profiler::ProfilerState;
  torch::autograd::profiler::enableProfilerLegacy(ProfilerConfig(ProfilerState::CPU));
  const auto t0 = std::chrono::steady_clock::now();
  int64_t frames = 0;
  for (int i = 0; i < steps; ++i) frames += s.step().valid_frames;
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto lists = torch::autograd::profiler::disableProfilerLegacy();

  auto times = self_times(lists);
  std::vector<std::pair<std::string, OpTime>> v(times.begin(), times.end());
  std::sort(v.begin(), v.end(),
            [](const auto& a, const auto& b) { return a.second.self_us > b.second.self_us; });
  double total_us = 0;
  for (const auto& [name, t] : v) total_us += t.self_us;
  std::printf(
      "train_profile: %d steps of %s, threads %d, batch %lld: %.1f s wall (profiled), "
      "%.0f valid frames/s; operators account for %.1f s\n",
      steps, config.c_str(), cfg->optim.threads, static_cast<long long>(cfg->optim.batch_size),
      wall, static_cast<double>(frames) / wall, total_us / 1e6);
  std::printf("%-44s %10s %7s %9s\n", "operator", "self ms", "share", "calls");
  for (int i = 0; i < top && i < static_cast<int>(v.size()); ++i) {
    const auto& [name, t] = v[static_cast<size_t>(i)];
    std::printf("%-44s %10.0f %6.1f%% %9lld\n", name.c_str(), t.self_us / 1e3,
                100.0 * t.self_us / total_us, static_cast<long long>(t.calls));
  }
  return 0;
}
