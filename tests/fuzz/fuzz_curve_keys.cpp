// libFuzzer target for the CURVE key file and allowlist parsers (motionctl keygen's files, edited
// and copied around by users; the allowlist may be assembled from files clients sent): any
// text gives keys or an error naming the source, never a crash; every accepted key is valid
// Z85, a secret file's public key is the one its secret derives, and no error repeats a key.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "transports/zmq/curve_keys.hpp"

using namespace anim::zmqt;

namespace {

void check_error(const std::string& message) {
  if (message.rfind("fuzz.key", 0) != 0) std::abort();  // errors name the source
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  if (auto s = parse_secret_key_text(text, "fuzz.key")) {
    if (!is_z85_key(s->secret_key) || !is_z85_key(s->public_key)) std::abort();
    auto pub = public_key_of(s->secret_key);
    if (!pub || *pub != s->public_key) std::abort();
    // The secret must not leak into messages of the other parsers either.
    auto p = parse_public_key_text(text, "fuzz.key");
    if (p || p.message().find(s->secret_key) != std::string::npos) std::abort();
  } else {
    check_error(s.message());
  }
  if (auto p = parse_public_key_text(text, "fuzz.key")) {
    if (!is_z85_key(*p)) std::abort();
  } else {
    check_error(p.message());
  }
  if (auto l = parse_allowlist_text(text, "fuzz.key")) {
    if (l->empty()) std::abort();
    for (const auto& k : *l)
      if (!is_z85_key(k)) std::abort();
  } else {
    check_error(l.message());
  }
  return 0;
}
