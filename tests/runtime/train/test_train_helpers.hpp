#pragma once
// Synthetic clips and a tiny configuration for trainer tests (no dataset needed).
#include <cmath>

#include "runtime/text/vocabulary.hpp"
#include "runtime/train/batch_sampler.hpp"
#include "runtime/train/train_config.hpp"

namespace anim::train::testing {

// Smooth, clip-specific curves (like normalised motion features) so the model has something
// learnable: feature f of clip c at frame t = sin(0.1 (f+1) t + c) * (1 + 0.1 f).
inline std::vector<float> synthetic_features(int clip, int64_t frames, int64_t F) {
  std::vector<float> v(static_cast<size_t>(frames * F));
  for (int64_t t = 0; t < frames; ++t)
    for (int64_t f = 0; f < F; ++f)
      v[static_cast<size_t>(t * F + f)] = static_cast<float>(
          std::sin(0.1 * static_cast<double>(f + 1) * static_cast<double>(t) + clip) *
          (1.0 + 0.1 * static_cast<double>(f)));
  return v;
}

// A ClipSet of one synthetic "walk" clip; it owns the features the set points to (keep the
// struct alive while the set is used).
struct OneClip {
  std::vector<float> features;
  ClipSet set;
  OneClip(int64_t frames, int64_t F) : features(synthetic_features(0, frames, F)) {
    set.feature_dim = F;
    set.clips.push_back({"one", features.data(), frames, {"walk"}, "walk"});
  }
  OneClip(const OneClip&) = delete;  // set.clips points into features
  OneClip& operator=(const OneClip&) = delete;
};

inline text::Vocabulary tiny_vocabulary() {
  text::Vocabulary v;
  v.add_words_of("a person walks forward");
  v.add_words_of("a person waves their right hand");
  (void)v.add_action("walk", "walk", {});
  (void)v.add_action("wave right hand", "wave", {"right", "hand"});
  return v;
}

inline TrainConfig tiny_config() {
  TrainConfig c;
  c.source = "test";
  c.model.input_feats = 12;
  c.model.latent_dim = 64;
  c.model.num_layers = 1;
  c.model.heads = 2;
  c.model.dim_head = 32;
  c.model.ff_size = 128;
  c.model.clip_dim = 32;
  c.model.rotary_dim = 16;
  c.model.rpe_horizon = 100;
  c.model.dropout = 0.0;
  c.model.layer_dropout = 0.0;
  c.text.embed_dim = 16;
  c.text.hidden_dim = 32;
  c.text.out_dim = 32;
  c.text.layers = 0;
  c.optim.seed = 3;
  c.optim.batch_size = 4;
  c.optim.lr = 1e-3;
  c.optim.min_crop = 30;
  c.optim.max_crop = 60;
  c.optim.val_batches = 1;
  c.optim.threads = 1;
  return c;
}

}  // namespace anim::train::testing
