#pragma once
// A frozen text encoder given as a TorchScript module whose forward takes List[str] and returns
// a float tensor [N, dim]. The vocabulary is still used to explain/validate commands, so users
// get the same "unknown words / known actions" feedback whatever encoder is plugged in.
#include <torch/script.h>

#include <string>

#include "runtime/core/status.hpp"
#include "runtime/text/text_encoder.hpp"

namespace anim::text {

class TorchScriptTextEncoder : public TextEncoder {
 public:
  static Result<std::unique_ptr<TorchScriptTextEncoder>> load(const std::string& module_path,
                                                              Vocabulary vocab);
  int64_t dim() const override { return dim_; }
  torch::Tensor encode(const std::vector<std::string>& texts) override;
  Understanding understand(const std::string& text) const override;

 private:
  TorchScriptTextEncoder(torch::jit::script::Module m, Vocabulary v, int64_t dim)
      : module_(std::move(m)), vocab_(std::move(v)), dim_(dim) {}
  torch::jit::script::Module module_;
  Vocabulary vocab_;
  int64_t dim_;
};

}  // namespace anim::text
