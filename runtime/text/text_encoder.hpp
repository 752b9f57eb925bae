#pragma once
// Pluggable text -> condition-vector encoder. The denoiser only sees [N, dim()] tensors, so a
// different encoder (e.g. a TorchScript module, see torchscript_encoder.hpp) can replace the
// built-in learned one without touching the model.
#include <torch/torch.h>

#include <string>
#include <vector>

#include "runtime/text/understanding.hpp"

namespace anim::text {

class TextEncoder {
 public:
  virtual ~TextEncoder() = default;
  virtual int64_t dim() const = 0;
  // Condition vectors [N, dim()] float32. Differentiable when the encoder is trainable and
  // grad mode is on.
  virtual torch::Tensor encode(const std::vector<std::string>& texts) = 0;
  virtual Understanding understand(const std::string& text) const = 0;
  // Parameters to optimise jointly with the denoiser (empty for frozen encoders).
  virtual std::vector<torch::Tensor> trainable_parameters() { return {}; }
  virtual void set_training(bool /*on*/) {}
};

}  // namespace anim::text
