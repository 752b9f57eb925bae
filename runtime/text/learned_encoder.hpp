#pragma once
// The built-in text encoder, trained jointly with the denoiser (no CLIP can be downloaded here):
// token embeddings + learned positions, optional small transformer layers, attention pooling
// concatenated with mean pooling, then an MLP and LayerNorm to the condition width.
#include <torch/torch.h>

#include <memory>
#include <string>

#include "runtime/core/status.hpp"
#include "runtime/text/text_encoder.hpp"
#include "runtime/text/vocabulary.hpp"

namespace anim::text {

struct LearnedEncoderConfig {
  int64_t embed_dim = 128;
  int64_t hidden_dim = 256;
  int64_t out_dim = 256;  // = the denoiser's clip_dim
  int64_t layers = 1;     // transformer layers over the tokens (0 = bag of words)
  int64_t heads = 4;
  int64_t max_tokens = 24;  // longer texts are truncated
};

class LearnedEncoderNetImpl : public torch::nn::Module {
 public:
  LearnedEncoderNetImpl(const LearnedEncoderConfig& cfg, int64_t vocab_size);
  // ids [N, L] int64, valid [N, L] bool -> [N, out_dim]
  torch::Tensor forward(const torch::Tensor& ids, const torch::Tensor& valid);
  torch::Device device() const { return tok_->weight.device(); }

 private:
  LearnedEncoderConfig cfg_;
  torch::nn::Embedding tok_{nullptr};
  torch::nn::Embedding pos_{nullptr};
  torch::nn::ModuleList blocks_{nullptr};
  torch::nn::Linear pool_score_{nullptr};
  torch::nn::Sequential mlp_{nullptr};
  torch::nn::LayerNorm out_norm_{nullptr};
};
TORCH_MODULE(LearnedEncoderNet);

class LearnedTextEncoder : public TextEncoder {
 public:
  LearnedTextEncoder(Vocabulary vocab, const LearnedEncoderConfig& cfg);

  int64_t dim() const override { return cfg_.out_dim; }
  torch::Tensor encode(const std::vector<std::string>& texts) override;
  Understanding understand(const std::string& text) const override;
  std::vector<torch::Tensor> trainable_parameters() override { return net_->parameters(); }
  void set_training(bool on) override { net_->train(on); }
  // The network's device: encode() returns its [N, out_dim] there. Built on the CPU; to() moves
  // it (weight files stay CPU tensors either way).
  void to(const torch::Device& device) { net_->to(device); }
  torch::Device device() const;

  const Vocabulary& vocabulary() const { return vocab_; }
  const LearnedEncoderConfig& config() const { return cfg_; }
  LearnedEncoderNet& net() { return net_; }

  Status save_weights(const std::string& path) const;
  Status load_weights(const std::string& path);

 private:
  Vocabulary vocab_;
  LearnedEncoderConfig cfg_;
  LearnedEncoderNet net_{nullptr};
};

}  // namespace anim::text
