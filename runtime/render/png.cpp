#include "runtime/render/png.hpp"

#include <png.h>

#include <cstdio>
#include <memory>

namespace anim::render {

Status write_png(const std::string& path, const Image& img) {
  if (img.width() <= 0 || img.height() <= 0)
    return error(Errc::kInvalidArgument, path + ": empty image");
  png_image pi{};
  pi.version = PNG_IMAGE_VERSION;
  pi.width = static_cast<png_uint_32>(img.width());
  pi.height = static_cast<png_uint_32>(img.height());
  pi.format = PNG_FORMAT_RGB;
  if (!png_image_write_to_file(&pi, path.c_str(), 0, img.rgb().data(), 0, nullptr)) {
    std::string msg = path + ": cannot write PNG (" + pi.message + ")";
    png_image_free(&pi);
    return error(Errc::kIoError, msg);
  }
  return Status::ok();
}

Result<Image> read_png(const std::string& path) {
  png_image pi{};
  pi.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&pi, path.c_str())) {
    std::string msg = path + ": cannot read PNG (" + pi.message + ")";
    png_image_free(&pi);
    return error(Errc::kParseError, msg);
  }
  pi.format = PNG_FORMAT_RGB;
  if (pi.width == 0 || pi.height == 0 || pi.width > 20000 || pi.height > 20000) {
    png_image_free(&pi);
    return error(Errc::kParseError, path + ": unreasonable PNG size");
  }
  Image img(static_cast<int>(pi.width), static_cast<int>(pi.height));
  if (!png_image_finish_read(&pi, nullptr, img.rgb().data(), 0, nullptr)) {
    std::string msg = path + ": corrupt PNG (" + pi.message + ")";
    png_image_free(&pi);
    return error(Errc::kParseError, msg);
  }
  return img;
}

}  // namespace anim::render
