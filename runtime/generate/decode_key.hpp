#pragma once
// The bundle keys that choose how features become joints (runtime/skeleton/decode.hpp):
//
//   [sampling]
//   decode = "ric"                 # "ric" | "fk" | "fused"; absent = "ric", the reference path
//   decode_velocity_weight = 4.0   # "fused" only: weight of the local_vel term, [0, 1000]
//
// Torch-free (not in bundle.cpp) so the parsing is tested without LibTorch.
#include <toml++/toml.h>

#include <string>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/decode.hpp"

namespace anim::generate {

// `root` is the whole bundle.toml; errors are kParseError naming `where` and the key.
Result<skeleton::DecodeOptions> decode_options_from_toml(const toml::table& root,
                                                         const std::string& where);
// Adds the keys to a [sampling] table; nothing for the default (ric), so bundles written by
// this code read the same as before for every older reader.
void decode_options_to_toml(const skeleton::DecodeOptions& options, toml::table& sampling);

}  // namespace anim::generate
