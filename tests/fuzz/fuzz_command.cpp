// libFuzzer target for the command codec: any byte string must give exactly one of a request
// or an error, and the error reply must itself decode.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  auto r = anim::mpk::parse_request(in);
  if (r.request.has_value() == r.error.has_value()) std::abort();
  if (r.error) {
    auto back = anim::mpk::decode(anim::mpk::encode_error_reply(*r.error));
    if (!back) std::abort();
  }
  (void)anim::mpk::decode_frame(in);
  return 0;
}
