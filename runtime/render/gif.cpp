#include "runtime/render/gif.hpp"

#include <gif_lib.h>

#include <vector>

namespace anim::render {

struct GifWriter::Impl {
  GifFileType* gif = nullptr;
  std::string path;
  int w = 0, h = 0, delay = 3, count = 0;
};

GifWriter::GifWriter() : impl_(std::make_unique<Impl>()) {}
GifWriter::~GifWriter() { (void)close(); }
int GifWriter::frames() const { return impl_->count; }

namespace {
int cube_index(uint8_t r, uint8_t g, uint8_t b) {
  auto q = [](uint8_t v) { return (v * 5 + 127) / 255; };
  return q(r) * 36 + q(g) * 6 + q(b);
}
std::string gif_err(int code) {
  const char* s = GifErrorString(code);
  return s ? s : ("giflib error " + std::to_string(code));
}
}  // namespace

Status GifWriter::open(const std::string& path, int width, int height, int delay_cs, bool loop) {
  if (impl_->gif) return error(Errc::kInvalidArgument, path + ": GIF writer already open");
  if (width <= 0 || height <= 0 || width > 65535 || height > 65535) {
    return error(Errc::kInvalidArgument, path + ": bad GIF size");
  }
  int err = 0;
  impl_->gif = EGifOpenFileName(path.c_str(), false, &err);
  if (!impl_->gif) return error(Errc::kIoError, path + ": cannot create GIF: " + gif_err(err));
  impl_->path = path;
  impl_->w = width;
  impl_->h = height;
  impl_->delay = delay_cs;
  impl_->count = 0;
  EGifSetGifVersion(impl_->gif, true);  // GIF89a: needed for the delay and loop extensions
  std::vector<GifColorType> colours(256, GifColorType{0, 0, 0});
  for (int i = 0; i < 216; ++i) {
    colours[i] = GifColorType{static_cast<GifByteType>((i / 36) * 51),
                              static_cast<GifByteType>(((i / 6) % 6) * 51),
                              static_cast<GifByteType>((i % 6) * 51)};
  }
  ColorMapObject* map = GifMakeMapObject(256, colours.data());
  const int rc = EGifPutScreenDesc(impl_->gif, width, height, 8, 0, map);
  GifFreeMapObject(map);
  if (rc == GIF_ERROR)
    return error(Errc::kIoError, path + ": GIF screen descriptor: " + gif_err(impl_->gif->Error));
  if (loop) {
    const unsigned char app[] = "NETSCAPE2.0";
    const unsigned char sub[] = {1, 0, 0};  // loop forever
    if (EGifPutExtensionLeader(impl_->gif, APPLICATION_EXT_FUNC_CODE) == GIF_ERROR ||
        EGifPutExtensionBlock(impl_->gif, 11, app) == GIF_ERROR ||
        EGifPutExtensionBlock(impl_->gif, 3, sub) == GIF_ERROR ||
        EGifPutExtensionTrailer(impl_->gif) == GIF_ERROR) {
      return error(Errc::kIoError, path + ": GIF loop extension: " + gif_err(impl_->gif->Error));
    }
  }
  return Status::ok();
}

Status GifWriter::add_frame(const Image& frame) {
  if (!impl_->gif) return error(Errc::kInvalidArgument, "GIF writer not open");
  if (frame.width() != impl_->w || frame.height() != impl_->h) {
    return error(Errc::kInvalidArgument, impl_->path + ": frame size differs from the GIF size");
  }
  GraphicsControlBlock gcb{};
  gcb.DisposalMode = DISPOSE_DO_NOT;
  gcb.DelayTime = impl_->delay;
  gcb.TransparentColor = NO_TRANSPARENT_COLOR;
  GifByteType ext[4];
  const size_t n = EGifGCBToExtension(&gcb, ext);
  if (EGifPutExtension(impl_->gif, GRAPHICS_EXT_FUNC_CODE, static_cast<int>(n), ext) == GIF_ERROR ||
      EGifPutImageDesc(impl_->gif, 0, 0, impl_->w, impl_->h, false, nullptr) == GIF_ERROR) {
    return error(Errc::kIoError, impl_->path + ": GIF frame header: " + gif_err(impl_->gif->Error));
  }
  std::vector<GifPixelType> row(static_cast<size_t>(impl_->w));
  const auto& px = frame.rgb();
  for (int y = 0; y < impl_->h; ++y) {
    for (int x = 0; x < impl_->w; ++x) {
      const size_t i = (static_cast<size_t>(y) * impl_->w + x) * 3;
      row[x] = static_cast<GifPixelType>(cube_index(px[i], px[i + 1], px[i + 2]));
    }
    if (EGifPutLine(impl_->gif, row.data(), impl_->w) == GIF_ERROR) {
      return error(Errc::kIoError, impl_->path + ": GIF line: " + gif_err(impl_->gif->Error));
    }
  }
  ++impl_->count;
  return Status::ok();
}

Status GifWriter::close() {
  if (!impl_->gif) return Status::ok();
  int err = 0;
  const int rc = EGifCloseFile(impl_->gif, &err);
  impl_->gif = nullptr;
  if (rc == GIF_ERROR) return error(Errc::kIoError, impl_->path + ": closing GIF: " + gif_err(err));
  return Status::ok();
}

}  // namespace anim::render
