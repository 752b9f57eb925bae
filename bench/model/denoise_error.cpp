// x0-prediction error of a trained bundle on real training clips, per content label and noise
// level: with the clip's own label (conditional), with the null condition (unconditional), and
// the error of the trivial estimator x_t / sqrt(alpha_bar) that ignores the model. Used to tell
// an undertrained denoiser (error above the trivial one at low noise) from a conditioning
// problem (conditional error not below the unconditional one at high noise); see
// models/MODEL_CARD.md.
//
// Usage: denoise_error [--model DIR] [--data DIR] [--frames 90] [--clips 8] [--reps 4]
//                      [--content walk --content bow ...] [--t 999 --t 100 ...]
#include <torch/torch.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "runtime/data/dataset.hpp"
#include "runtime/diffusion/sampler.hpp"
#include "runtime/generate/bundle.hpp"

using namespace anim;

int main(int argc, char** argv) {
  CLI::App app{"x0 error of a bundle on real training clips, per content and noise level"};
  std::string model_dir = std::string(ANIM_SOURCE_DIR) + "/models/default";
  std::string data_dir = std::string(ANIM_BINARY_DIR) + "/dataset";
  int64_t frames = 90, max_clips = 8;
  int reps = 4;
  std::vector<std::string> contents{
      "walk", "run", "bow", "wave right hand", "turn left", "raise right hand"};
  app.add_option("--model", model_dir)->capture_default_str();
  app.add_option("--data", data_dir, "dataset cache (motion dataset build)")->capture_default_str();
  app.add_option("--frames", frames)->capture_default_str()->check(CLI::Range(8, 1000));
  app.add_option("--clips", max_clips, "clips per content")->capture_default_str();
  app.add_option("--reps", reps, "noise draws per level")->capture_default_str();
  app.add_option("--content", contents, "content labels (repeatable)");
  std::vector<int64_t> levels{999, 900, 600, 300, 100, 30, 10};
  app.add_option("--t", levels, "noise levels, original timesteps 0-999 (repeatable)")
      ->check(CLI::Range(0, 999));
  CLI11_PARSE(app, argc, argv);

  auto bundle = generate::load_bundle(model_dir);
  if (!bundle) {
    std::fprintf(stderr, "denoise_error: %s\n", bundle.message().c_str());
    return 1;
  }
  auto ds = data::MotionDataset::load(data_dir);
  if (!ds) {
    std::fprintf(stderr, "denoise_error: %s\n", ds.message().c_str());
    return 1;
  }
  auto& b = **bundle;
  torch::NoGradGuard no_grad;
  torch::manual_seed(1);
  // A model with T != 1000 steps is measured at its step nearest each level (0..999 scale);
  // the t column is that step on the 0..999 scale.
  const int T_steps = b.model->config().diffusion_steps;
  const auto sched = diffusion::Schedule::cosine(T_steps);
  const int64_t F = ds->feature_dim();
  std::printf(
      "model %s (diffusion_steps %d), %ld frames per crop, %d noise draws; MSE in normalised "
      "units\n",
      model_dir.c_str(), T_steps, static_cast<long>(frames), reps);
  std::printf("%-18s %3s %4s %5s | %-7s %-7s %-7s\n", "content", "n", "pe", "t", "cond", "uncond",
              "trivial");
  for (const auto& content : contents) {
    std::vector<torch::Tensor> crops;
    for (size_t i : ds->clips_in_split("train")) {
      const auto& c = ds->clips()[i];
      if (c.content != content || c.held_out_combo || c.length < frames + 10) continue;
      // Skip the first 10 frames: many clips start from a held rest pose.
      crops.push_back(
          torch::from_blob(const_cast<float*>(ds->features(i)) + 10 * F, {frames, F}).clone());
      if (static_cast<int64_t>(crops.size()) == max_clips) break;
    }
    if (crops.empty()) {
      std::printf("%-18s no training clip of %ld+ frames\n", content.c_str(),
                  static_cast<long>(frames + 10));
      continue;
    }
    auto x0 = torch::stack(crops);
    const int64_t B = x0.size(0);
    model::Conditions cond;
    cond.text_embeddings = b.encoder->encode(std::vector<std::string>(B, content));
    cond.mask = torch::ones({B, frames}, torch::kBool);
    for (float rpe : {1.0f, 0.0f}) {
      auto w = torch::full({B}, rpe);
      for (int64_t level : levels) {
        double ec = 0, eu = 0, et = 0;
        const int64_t k = std::clamp<int64_t>(
            std::llround(static_cast<double>(level + 1) * T_steps / 1000.0 - 1.0), 0, T_steps - 1);
        auto t = torch::full({B}, k, torch::kLong);
        const double sab = sched.sqrt_alphas_cumprod[static_cast<size_t>(k)];
        for (int r = 0; r < reps; ++r) {
          auto x_t = diffusion::q_sample(sched, x0, t, torch::randn_like(x0));
          ec += (b.model->forward(x_t, t, cond, w, false) - x0).pow(2).mean().item<double>();
          eu += (b.model->forward(x_t, t, cond, w, true) - x0).pow(2).mean().item<double>();
          et += (x_t / sab - x0).pow(2).mean().item<double>();
        }
        std::printf("%-18s %3ld %4s %5ld | %7.4f %7.4f %7.4f\n", content.c_str(),
                    static_cast<long>(B), rpe > 0 ? "RPE" : "APE",
                    static_cast<long>(std::llround(diffusion::network_timestep(k, T_steps))),
                    ec / reps, eu / reps, et / reps);
      }
    }
  }
  return 0;
}
