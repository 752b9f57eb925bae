#include "runtime/model/device.hpp"

#include <ATen/Context.h>
#include <torch/cuda.h>

#include <optional>

namespace anim::model {

std::string device_name(const torch::Device& d) { return d.str(); }

Status check_device(const torch::Device& d) {
  if (d.is_cpu()) return Status::ok();
  if (!d.is_cuda())
    return error(Errc::kInvalidArgument,
                 "device '" + d.str() + "': only cpu and cuda are supported");
  // at::hasCUDA: whether this LibTorch was built with CUDA; is_available: and a GPU is visible.
  if (!at::hasCUDA())
    return error(Errc::kUnsupported,
                 "device '" + d.str() +
                     "': this LibTorch was built without CUDA (Debian's libtorch 1.13 is "
                     "CPU-only); link a CUDA build of LibTorch (cmake -DTorch_DIR=... or "
                     "CMAKE_PREFIX_PATH, docs/training.md \"Devices\") or use --device cpu");
  if (!torch::cuda::is_available())
    return error(Errc::kUnavailable, "device '" + d.str() +
                                         "': this LibTorch has CUDA but no GPU is visible (driver, "
                                         "CUDA_VISIBLE_DEVICES); use --device cpu");
  const auto n = static_cast<int64_t>(torch::cuda::device_count());
  if (d.has_index() && d.index() >= n)
    return error(Errc::kInvalidArgument, "device '" + d.str() + "': only " + std::to_string(n) +
                                             " CUDA device(s) visible (cuda:0.." +
                                             std::to_string(n - 1) + ")");
  return Status::ok();
}

Result<torch::Device> parse_device(const std::string& text) {
  std::optional<torch::Device> d;
  try {
    d.emplace(text);
  } catch (const std::exception&) {
    // c10's message carries a backtrace; ours says what is accepted.
    return error(Errc::kInvalidArgument,
                 "device '" + text + "' is not a device: expected cpu, cuda or cuda:N");
  }
  // torch::Device checks a CPU index only in debug builds.
  if (d->is_cpu() && d->has_index() && d->index() != 0)
    return error(Errc::kInvalidArgument,
                 "device '" + text + "' is not a device: expected cpu, cuda or cuda:N");
  if (auto st = check_device(*d); !st) return st;
  return *d;
}

}  // namespace anim::model
