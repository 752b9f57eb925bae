#pragma once
// The device the model, text encoder, sampler and trainer run on (`--device`, motiond's
// `[model] device`). CPU is the default and the only device tested here: Debian's LibTorch is
// CPU-only. The same code runs on a CUDA build of LibTorch (docs/training.md, "Devices").
#include <torch/torch.h>

#include <string>

#include "runtime/core/status.hpp"

namespace anim::model {

// "cpu", "cuda" or "cuda:N" (torch::Device's syntax). A malformed string, another device type,
// and a CUDA device this process cannot use (a LibTorch built without CUDA, no GPU visible, an
// index past the last GPU) are errors naming the cause; nothing throws.
Result<torch::Device> parse_device(const std::string& text);

// The usability half of parse_device, for a device given as a torch::Device.
Status check_device(const torch::Device& d);

// "cpu", "cuda:0", ...
std::string device_name(const torch::Device& d);

}  // namespace anim::model
