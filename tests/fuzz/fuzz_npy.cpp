// libFuzzer target for the .npy reader (fixtures, joints and feature files the CLI reads): any
// byte string must give an array or an error, never a crash; an accepted array's shape must
// match its data, so every element it claims can be read.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "runtime/core/npy.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string in(reinterpret_cast<const char*>(data), size);
  auto a = anim::npy::parse("fuzz.npy", in);
  if (!a) {
    if (a.message().empty()) std::abort();
    return 0;
  }
  const int64_t n = a->numel();
  if (n < 0) std::abort();
  for (int64_t d : a->shape)
    if (d < 0) std::abort();
  std::size_t item = 1;
  switch (a->dtype) {
    case anim::npy::DType::kFloat32:
    case anim::npy::DType::kInt32:
      item = 4;
      break;
    case anim::npy::DType::kFloat64:
    case anim::npy::DType::kInt64:
      item = 8;
      break;
    default:
      break;
  }
  if (a->bytes.size() != static_cast<std::size_t>(n) * item) std::abort();
  // Reads every element through each accessor (ASan checks the bounds).
  const auto f = a->to_float();
  const auto d = a->to_double();
  const auto i = a->to_int64();
  if (f.size() != static_cast<std::size_t>(n) || d.size() != f.size() || i.size() != f.size())
    std::abort();
  (void)anim::npy::shape_to_string(a->shape);
  return 0;
}
