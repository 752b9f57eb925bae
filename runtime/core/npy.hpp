#pragma once
// NumPy .npy reader/writer (format versions 1-3, little-endian, C order). Used for the shared
// fixtures, the HumanML3D sample and every joints/feature file the CLI reads or writes.
// Hand-written because no Debian package provides a C++ .npy codec; the format is tiny.
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::npy {

enum class DType { kFloat32, kFloat64, kInt64, kInt32, kUInt8, kBool };

struct Array {
  DType dtype = DType::kFloat32;
  std::vector<int64_t> shape;
  std::vector<unsigned char> bytes;  // raw little-endian C-order data

  int64_t numel() const;
  // Element i converted to double / float, whatever the stored dtype. to_int64 truncates float
  // data toward zero; NaN gives 0 and values beyond the int64 range saturate.
  double at(int64_t i) const;
  std::vector<float> to_float() const;
  std::vector<double> to_double() const;
  std::vector<int64_t> to_int64() const;
};

Result<Array> read(const std::string& path);
Result<Array> parse(const std::string& path_for_messages, const std::string& contents);

Status write(const std::string& path, const std::vector<int64_t>& shape, const float* data);
Status write(const std::string& path, const std::vector<int64_t>& shape, const double* data);
Status write(const std::string& path, const std::vector<int64_t>& shape, const int64_t* data);
inline Status write(const std::string& path, const std::vector<int64_t>& shape,
                    const std::vector<float>& data) {
  return write(path, shape, data.data());
}

std::string shape_to_string(const std::vector<int64_t>& shape);

}  // namespace anim::npy
