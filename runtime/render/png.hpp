#pragma once
// PNG in/out through libpng (RGB8 only; reading converts any libpng-supported input to RGB8).
#include <string>

#include "runtime/core/status.hpp"
#include "runtime/render/image.hpp"

namespace anim::render {

Status write_png(const std::string& path, const Image& img);
Result<Image> read_png(const std::string& path);

}  // namespace anim::render
