#pragma once
// Loading config/motiond.toml onto RuntimeParams. Errors name the file, line, key, what was
// expected and what was found; unknown keys are errors too (typos must not pass silently).
#include <string>

#include "runtime/core/status.hpp"
#include "runtime/engine/params.hpp"

namespace anim::engine {

Result<RuntimeParams> load_config(const std::string& path, RuntimeParams base = default_params());
Result<RuntimeParams> parse_config(const std::string& toml_text,
                                   const std::string& path_for_messages,
                                   RuntimeParams base = default_params());

}  // namespace anim::engine
