#pragma once
// RGB8 raster and the few drawing primitives the evaluation pictures need (lines, discs, boxes,
// text). Deliberately tiny: no antialiasing, so the output is deterministic and testable.
#include <cstdint>
#include <string>
#include <vector>

namespace anim::render {

struct Rgb {
  uint8_t r = 0, g = 0, b = 0;
  bool operator==(const Rgb&) const = default;
};

inline constexpr Rgb kWhite{255, 255, 255};
inline constexpr Rgb kBlack{0, 0, 0};
inline constexpr Rgb kGrey{160, 160, 160};
inline constexpr Rgb kLightGrey{225, 225, 225};
inline constexpr Rgb kRed{220, 40, 40};
inline constexpr Rgb kBlue{40, 80, 220};
inline constexpr Rgb kGreen{30, 150, 60};
inline constexpr Rgb kOrange{240, 140, 20};

class Image {
 public:
  Image() = default;
  Image(int width, int height, Rgb fill = kWhite);
  int width() const { return w_; }
  int height() const { return h_; }
  const std::vector<uint8_t>& rgb() const { return px_; }
  std::vector<uint8_t>& rgb() { return px_; }
  Rgb at(int x, int y) const;
  // Out-of-bounds writes are ignored, so callers can draw partly outside the canvas.
  void set(int x, int y, Rgb c);
  void fill_rect(int x0, int y0, int x1, int y1, Rgb c);  // inclusive corners
  void rect(int x0, int y0, int x1, int y1, Rgb c);
  void line(double x0, double y0, double x1, double y1, Rgb c, int thickness = 1);
  void disc(double cx, double cy, double radius, Rgb c);
  // Built-in 5x7 font, scale = pixel size of one font dot. Lower case is drawn as upper case;
  // characters without a glyph are drawn as a hollow box.
  void text(int x, int y, const std::string& s, Rgb c, int scale = 1);
  // Copies `src` with its top-left corner at (x, y).
  void blit(const Image& src, int x, int y);
  // Number of pixels that differ from `c` (tests use it to check a picture is not blank).
  int64_t count_not(Rgb c) const;

 private:
  int w_ = 0, h_ = 0;
  std::vector<uint8_t> px_;
};

int text_width(const std::string& s, int scale = 1);
inline constexpr int kGlyphH = 7;

// Blue (0) -> green (0.5) -> red (1) ramp for "how far from normal" colouring; t is clamped.
Rgb heat(double t);

}  // namespace anim::render
