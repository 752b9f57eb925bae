#pragma once
// JSON schemas of the Foxglove schema set (MIT, Foxglove Technologies), exported from the
// published @foxglove/schemas package by tests/foxglove/export_schemas.js into schemas/ and
// embedded at build time (schemas.cpp.in).
#include <string_view>

namespace anim::foxglove {
std::string_view scene_update_schema();
std::string_view frame_transforms_schema();
}  // namespace anim::foxglove
