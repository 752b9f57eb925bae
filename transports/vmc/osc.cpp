#include "transports/vmc/osc.hpp"

#include <cstring>

namespace anim::transports::vmc {
namespace {

constexpr std::size_t padded(std::size_t n) { return (n + 4) & ~std::size_t{3}; }  // with NUL

void put_u32(char* p, std::uint32_t v) {
  p[0] = static_cast<char>(v >> 24);
  p[1] = static_cast<char>(v >> 16);
  p[2] = static_cast<char>(v >> 8);
  p[3] = static_cast<char>(v);
}

std::size_t put_string(char* p, std::string_view s) {
  const std::size_t n = padded(s.size());
  std::memcpy(p, s.data(), s.size());
  std::memset(p + s.size(), 0, n - s.size());
  return n;
}

}  // namespace

std::size_t osc_message_size(std::string_view address, const OscArg* args, std::size_t n) {
  std::size_t size = padded(address.size()) + padded(n + 1);  // address, ",tags"
  for (std::size_t k = 0; k < n; ++k) size += args[k].type == 's' ? padded(args[k].s.size()) : 4;
  return size;
}

std::size_t osc_encode_message(char* out, std::size_t cap, std::string_view address,
                               const OscArg* args, std::size_t n) {
  const std::size_t size = osc_message_size(address, args, n);
  if (size > cap || n > 62) return 0;
  char* p = out;
  p += put_string(p, address);
  char tags[64];
  tags[0] = ',';
  for (std::size_t k = 0; k < n; ++k) tags[k + 1] = args[k].type;
  p += put_string(p, std::string_view(tags, n + 1));
  for (std::size_t k = 0; k < n; ++k) {
    const OscArg& a = args[k];
    if (a.type == 's') {
      p += put_string(p, a.s);
    } else if (a.type == 'i') {
      put_u32(p, static_cast<std::uint32_t>(a.i));
      p += 4;
    } else {
      std::uint32_t bits;
      std::memcpy(&bits, &a.f, 4);
      put_u32(p, bits);
      p += 4;
    }
  }
  return static_cast<std::size_t>(p - out);
}

std::size_t osc_encode_bundle_header(char* out, std::size_t cap) {
  if (cap < kOscBundleHeaderSize) return 0;
  static constexpr char kBundleTag[8] = {'#', 'b', 'u', 'n', 'd', 'l', 'e', '\0'};  // OSC-string
  std::memcpy(out, kBundleTag, sizeof kBundleTag);
  put_u32(out + 8, 0);
  put_u32(out + 12, 1);  // time tag 1 = "immediately"
  return kOscBundleHeaderSize;
}

}  // namespace anim::transports::vmc
