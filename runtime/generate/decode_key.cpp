#include "runtime/generate/decode_key.hpp"

#include <cmath>

namespace anim::generate {

Result<skeleton::DecodeOptions> decode_options_from_toml(const toml::table& root,
                                                         const std::string& where) {
  skeleton::DecodeOptions o;
  if (const toml::node* n = root.at_path("sampling.decode").node()) {
    const auto name = n->value<std::string>();
    if (!name) return error(Errc::kParseError, where + ": [sampling] decode must be a string");
    auto d = skeleton::parse_decode(*name);
    if (!d) return error(Errc::kParseError, where + ": [sampling] decode: " + d.message());
    o.method = *d;
  }
  if (const toml::node* n = root.at_path("sampling.decode_velocity_weight").node()) {
    const auto w = n->value<double>();  // integers convert too
    if (!w || !std::isfinite(*w) || *w < 0.0 || *w > 1000.0)
      return error(Errc::kParseError,
                   where + ": [sampling] decode_velocity_weight must be a number in [0, 1000]");
    o.velocity_weight = *w;
  }
  return o;
}

void decode_options_to_toml(const skeleton::DecodeOptions& o, toml::table& sampling) {
  if (o.method == skeleton::Decode::kRic) return;
  sampling.insert_or_assign("decode", std::string(skeleton::decode_name(o.method)));
  if (o.method == skeleton::Decode::kFused)
    sampling.insert_or_assign("decode_velocity_weight", o.velocity_weight);
}

}  // namespace anim::generate
