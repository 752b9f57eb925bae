// libFuzzer target for the status and joints codecs (transports/msgpack): any byte string that
// decodes as a message must re-encode to bytes that decode again, and re-encoding those gives
// the same bytes (the encoders and decoders agree on every key and type).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "transports/msgpack/joints_codec.hpp"
#include "transports/msgpack/status_codec.hpp"
#include "transports/msgpack/value.hpp"

namespace {

std::string encode_joints_bytes(const anim::mpk::DecodedJoints& d) {
  anim::mpk::JointsView v;
  v.seq = d.seq;
  v.t_mono_ns = d.t_mono_ns;
  v.t_wall_ns = d.t_wall_ns;
  v.state = d.state.c_str();
  v.motors_enabled = d.motors_enabled;
  v.flags = d.flags;
  v.position = d.position;
  v.velocity = d.velocity;
  v.root_pos = d.root.data();
  v.root_quat = d.root.data() + 3;
  msgpack::sbuffer b;
  anim::mpk::encode_joints(v, b);
  return {b.data(), b.size()};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  if (auto j = anim::mpk::decode_joints(in)) {
    const std::string b1 = encode_joints_bytes(*j);
    auto j2 = anim::mpk::decode_joints(b1);
    if (!j2) std::abort();
    if (encode_joints_bytes(*j2) != b1) std::abort();
  }
  if (auto v = anim::mpk::decode(in)) {
    if (auto s = anim::mpk::decode_status(*v)) {
      const std::string b1 = anim::mpk::encode(anim::mpk::encode_status(*s));
      anim::mpk::DecodeLimits big;  // re-encoded numbers may take more bytes than the input's
      big.max_bytes = 1 << 24;
      auto v2 = anim::mpk::decode(b1, big);
      if (!v2) std::abort();
      auto s2 = anim::mpk::decode_status(*v2);
      if (!s2) std::abort();
      if (anim::mpk::encode(anim::mpk::encode_status(*s2)) != b1) std::abort();
    }
  }
  return 0;
}
