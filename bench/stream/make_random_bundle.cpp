// Writes a bundle with the default model's architecture (config/train/default.toml: d=256,
// 4 layers, clip 256) but RANDOM weights, so the streaming benchmark can time the real network
// before a trained models/default exists. Its motion is meaningless; timing is not.
#include <torch/torch.h>

#include <iostream>

#include "runtime/generate/bundle.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/text/from_phrases.hpp"

using namespace anim;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: make_random_bundle OUT_DIR\n";
    return 2;
  }
  torch::manual_seed(0);
  auto lay = skeleton::layout_by_name("bandai");
  if (!lay) {
    std::cerr << lay.message() << "\n";
    return 1;
  }
  model::FlowMDMConfig mc;
  mc.input_feats = lay->dim;
  mc.latent_dim = 256;
  mc.num_layers = 4;
  mc.heads = 4;
  mc.dim_head = 64;
  mc.ff_size = 512;
  mc.clip_dim = 256;
  mc.rpe_horizon = 100;
  model::FlowMDM m(mc);
  m->eval();
  auto vocab = text::vocabulary_from_phrases();
  if (!vocab) {
    std::cerr << vocab.message() << "\n";
    return 1;
  }
  text::LearnedEncoderConfig tc;
  tc.out_dim = 256;
  text::LearnedTextEncoder enc(*vocab, tc);
  enc.set_training(false);
  std::vector<float> mean(static_cast<size_t>(lay->dim), 0.f),
      std(static_cast<size_t>(lay->dim), 1.f);
  generate::BundleContents c;
  c.name = "random-timing-only";
  c.layout_name = "bandai";
  c.skeleton = &lay->skeleton;
  c.mean = &mean;
  c.std = &std;
  c.model = &m;
  c.encoder = &enc;
  c.training = {{"note", "RANDOM weights: for timing benchmarks only"}};
  if (Status s = generate::write_bundle(argv[1], c); !s) {
    std::cerr << s.message() << "\n";
    return 1;
  }
  std::cout << "wrote random-weight bundle to " << argv[1] << "\n";
  return 0;
}
