#pragma once
// Minimal OSC 1.0 encoder into caller-owned memory (no allocation): messages with int32 / float32
// / string arguments, and bundles with the "immediate" time tag. Why not liblo on the send path:
// liblo allocates per message, and Sink::send() must not allocate; liblo's oscdump and lo_server
// are used in the tests as independent decoders instead.
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace anim::transports::vmc {

struct OscArg {
  char type = 'f';  // 'i', 'f' or 's'
  std::int32_t i = 0;
  float f = 0.f;
  std::string_view s;
  static OscArg Int(std::int32_t v) { return {'i', v, 0.f, {}}; }
  static OscArg Float(float v) { return {'f', 0, v, {}}; }
  static OscArg Str(std::string_view v) { return {'s', 0, 0.f, v}; }
};

// Bytes an encoded message takes (multiple of 4).
std::size_t osc_message_size(std::string_view address, const OscArg* args, std::size_t n);
// Encodes one message at `out`; returns the bytes written, or 0 if it does not fit in `cap`
// (nothing meaningful is left in out then).
std::size_t osc_encode_message(char* out, std::size_t cap, std::string_view address,
                               const OscArg* args, std::size_t n);
// "#bundle\0" + immediate time tag (1): 16 bytes, or 0 if cap < 16.
std::size_t osc_encode_bundle_header(char* out, std::size_t cap);
// Bundle element = 4-byte big-endian size + message.
constexpr std::size_t kOscBundleHeaderSize = 16;

}  // namespace anim::transports::vmc
