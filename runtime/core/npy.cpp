#include "runtime/core/npy.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace anim::npy {
namespace {

size_t item_size(DType d) {
  switch (d) {
    case DType::kFloat32:
    case DType::kInt32:
      return 4;
    case DType::kFloat64:
    case DType::kInt64:
      return 8;
    case DType::kUInt8:
    case DType::kBool:
      return 1;
  }
  return 1;
}

Status fail(const std::string& path, const std::string& what) {
  return error(Errc::kParseError, path + ": not a supported .npy file: " + what);
}

// Finds the value text after 'key': in the header dict.
bool header_value(const std::string& header, const std::string& key, std::string& out) {
  auto pos = header.find("'" + key + "'");
  if (pos == std::string::npos) return false;
  pos = header.find(':', pos);
  if (pos == std::string::npos) return false;
  ++pos;
  while (pos < header.size() && header[pos] == ' ') ++pos;
  if (pos >= header.size()) return false;
  if (header[pos] == '(') {
    auto end = header.find(')', pos);
    if (end == std::string::npos) return false;
    out = header.substr(pos, end - pos + 1);
  } else if (header[pos] == '\'') {
    auto end = header.find('\'', pos + 1);
    if (end == std::string::npos) return false;
    out = header.substr(pos + 1, end - pos - 1);
  } else {
    auto end = header.find_first_of(",}", pos);
    if (end == std::string::npos) return false;
    out = header.substr(pos, end - pos);
  }
  return true;
}

}  // namespace

int64_t Array::numel() const {
  int64_t n = 1;
  for (auto s : shape) n *= s;
  return n;
}

double Array::at(int64_t i) const {
  const unsigned char* p = bytes.data() + static_cast<size_t>(i) * item_size(dtype);
  switch (dtype) {
    case DType::kFloat32: {
      float v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case DType::kFloat64: {
      double v;
      std::memcpy(&v, p, 8);
      return v;
    }
    case DType::kInt64: {
      int64_t v;
      std::memcpy(&v, p, 8);
      return static_cast<double>(v);
    }
    case DType::kInt32: {
      int32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case DType::kUInt8:
    case DType::kBool:
      return *p;
  }
  return 0.0;
}

std::vector<float> Array::to_float() const {
  std::vector<float> out(static_cast<size_t>(numel()));
  if (out.empty()) return out;  // memcpy from an empty vector's null data() is undefined
  if (dtype == DType::kFloat32) {
    std::memcpy(out.data(), bytes.data(), out.size() * 4);
  } else {
    for (size_t i = 0; i < out.size(); ++i)
      out[i] = static_cast<float>(at(static_cast<int64_t>(i)));
  }
  return out;
}

std::vector<double> Array::to_double() const {
  std::vector<double> out(static_cast<size_t>(numel()));
  for (size_t i = 0; i < out.size(); ++i) out[i] = at(static_cast<int64_t>(i));
  return out;
}

std::vector<int64_t> Array::to_int64() const {
  std::vector<int64_t> out(static_cast<size_t>(numel()));
  if (out.empty()) return out;
  if (dtype == DType::kInt64) {
    std::memcpy(out.data(), bytes.data(), out.size() * 8);
  } else {
    for (size_t i = 0; i < out.size(); ++i) {
      // Float files: a plain cast of NaN or of |x| >= 2^63 is undefined, so saturate instead.
      const double v = at(static_cast<int64_t>(i));
      if (std::isnan(v))
        out[i] = 0;
      else if (v >= 9223372036854775808.0)
        out[i] = std::numeric_limits<int64_t>::max();
      else if (v < -9223372036854775808.0)
        out[i] = std::numeric_limits<int64_t>::min();
      else
        out[i] = static_cast<int64_t>(v);
    }
  }
  return out;
}

std::string shape_to_string(const std::vector<int64_t>& shape) {
  std::ostringstream s;
  s << '[';
  for (size_t i = 0; i < shape.size(); ++i) s << (i ? "," : "") << shape[i];
  s << ']';
  return s.str();
}

Result<Array> parse(const std::string& path, const std::string& c) {
  if (c.size() < 10 || std::memcmp(c.data(), "\x93NUMPY", 6) != 0)
    return fail(path, "missing \\x93NUMPY magic");
  const int major = static_cast<unsigned char>(c[6]);
  size_t header_len = 0;
  size_t offset = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(c[8]) | (static_cast<unsigned char>(c[9]) << 8);
    offset = 10;
  } else if (major == 2 || major == 3) {
    if (c.size() < 12) return fail(path, "truncated header");
    uint32_t hl = 0;
    std::memcpy(&hl, c.data() + 8, 4);
    header_len = hl;
    offset = 12;
  } else {
    return fail(path, "format version " + std::to_string(major));
  }
  if (offset + header_len > c.size()) return fail(path, "truncated header");
  const std::string header = c.substr(offset, header_len);
  std::string descr, order, shape_s;
  if (!header_value(header, "descr", descr) || !header_value(header, "fortran_order", order) ||
      !header_value(header, "shape", shape_s))
    return fail(path, "header lacks descr/fortran_order/shape");
  if (order.find("True") != std::string::npos) return fail(path, "Fortran order not supported");
  Array a;
  if (descr == "<f4")
    a.dtype = DType::kFloat32;
  else if (descr == "<f8")
    a.dtype = DType::kFloat64;
  else if (descr == "<i8")
    a.dtype = DType::kInt64;
  else if (descr == "<i4")
    a.dtype = DType::kInt32;
  else if (descr == "|u1")
    a.dtype = DType::kUInt8;
  else if (descr == "|b1")
    a.dtype = DType::kBool;
  else
    return fail(path, "dtype '" + descr + "' (want <f4, <f8, <i8, <i4, |u1 or |b1)");
  // shape "(a, b, )": a tuple of non-negative integers. The element count is checked for
  // overflow in the order numel() multiplies, so numel() of an accepted array is exact.
  if (shape_s.size() < 2 || shape_s.front() != '(' || shape_s.back() != ')')
    return fail(path, "shape '" + shape_s + "' is not a tuple");
  std::string inner = shape_s.substr(1, shape_s.size() - 2);
  std::stringstream ss(inner);
  std::string tok;
  int64_t count = 1;
  while (std::getline(ss, tok, ',')) {
    const size_t b = tok.find_first_not_of(' ');
    if (b == std::string::npos) continue;
    const size_t e = tok.find_last_not_of(' ');
    if (tok[b] == '-') return fail(path, "negative dimension");
    int64_t v = 0;
    for (size_t i = b; i <= e; ++i) {
      if (tok[i] < '0' || tok[i] > '9' || __builtin_mul_overflow(v, 10, &v) ||
          __builtin_add_overflow(v, tok[i] - '0', &v))
        return fail(path, "bad shape '" + shape_s + "'");
    }
    if (__builtin_mul_overflow(count, v, &count)) return fail(path, "shape too large");
    a.shape.push_back(v);
  }
  const size_t data_off = offset + header_len;
  int64_t want = 0;
  if (__builtin_mul_overflow(count, static_cast<int64_t>(item_size(a.dtype)), &want))
    return fail(path, "shape too large");
  if (static_cast<uint64_t>(want) > c.size() - data_off)
    return fail(path, "data truncated: shape " + shape_to_string(a.shape) + " needs " +
                          std::to_string(want) + " bytes, file has " +
                          std::to_string(c.size() - data_off));
  a.bytes.assign(c.begin() + static_cast<std::ptrdiff_t>(data_off),
                 c.begin() + static_cast<std::ptrdiff_t>(data_off + static_cast<size_t>(want)));
  return a;
}

Result<Array> read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return error(Errc::kNotFound, path + ": cannot open");
  std::ostringstream buf;
  buf << f.rdbuf();
  return parse(path, buf.str());
}

namespace {
Status write_raw(const std::string& path, const std::vector<int64_t>& shape, const char* descr,
                 const void* data, size_t item) {
  std::string dict = std::string("{'descr': '") + descr + "', 'fortran_order': False, 'shape': (";
  int64_t n = 1;
  for (size_t i = 0; i < shape.size(); ++i) {
    dict += std::to_string(shape[i]);
    dict += (shape.size() == 1 || i + 1 < shape.size()) ? ", " : "";
    n *= shape[i];
  }
  dict += "), }";
  size_t total = 10 + dict.size() + 1;
  size_t pad = (64 - total % 64) % 64;
  dict.append(pad, ' ');
  dict += '\n';
  std::ofstream f(path, std::ios::binary);
  if (!f) return error(Errc::kIoError, path + ": cannot open for writing");
  f.write("\x93NUMPY\x01\x00", 8);
  uint16_t hl = static_cast<uint16_t>(dict.size());
  f.put(static_cast<char>(hl & 0xff));
  f.put(static_cast<char>(hl >> 8));
  f.write(dict.data(), static_cast<std::streamsize>(dict.size()));
  f.write(static_cast<const char*>(data),
          static_cast<std::streamsize>(n * static_cast<int64_t>(item)));
  // Small arrays (mean/std) sit in the buffer until close, which is where a full disk shows.
  f.close();
  if (!f) return error(Errc::kIoError, path + ": write failed");
  return Status::ok();
}
}  // namespace

Status write(const std::string& path, const std::vector<int64_t>& shape, const float* data) {
  return write_raw(path, shape, "<f4", data, 4);
}
Status write(const std::string& path, const std::vector<int64_t>& shape, const double* data) {
  return write_raw(path, shape, "<f8", data, 8);
}
Status write(const std::string& path, const std::vector<int64_t>& shape, const int64_t* data) {
  return write_raw(path, shape, "<i8", data, 8);
}

}  // namespace anim::npy
