#pragma once
// Animated GIF89a through giflib (libgif-dev provides the encoder, EGifPutLine), so we do not
// maintain an LZW coder. Frames are mapped onto a fixed 6x6x6 colour cube: the pictures are
// flat-coloured line drawings, a per-frame optimal palette would buy nothing.
#include <memory>
#include <string>

#include "runtime/core/status.hpp"
#include "runtime/render/image.hpp"

namespace anim::render {

class GifWriter {
 public:
  GifWriter();
  ~GifWriter();
  GifWriter(const GifWriter&) = delete;
  GifWriter& operator=(const GifWriter&) = delete;
  // Every frame must have this size. delay_cs = display time of a frame in 1/100 s.
  Status open(const std::string& path, int width, int height, int delay_cs, bool loop = true);
  Status add_frame(const Image& frame);
  Status close();
  int frames() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace anim::render
