#include "runtime/render/image.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/render/font.hpp"

namespace anim::render {

Image::Image(int width, int height, Rgb fill)
    : w_(std::max(0, width)), h_(std::max(0, height)), px_(static_cast<size_t>(w_) * h_ * 3) {
  for (size_t i = 0; i < px_.size(); i += 3) {
    px_[i] = fill.r;
    px_[i + 1] = fill.g;
    px_[i + 2] = fill.b;
  }
}

Rgb Image::at(int x, int y) const {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) return {};
  const size_t i = (static_cast<size_t>(y) * w_ + x) * 3;
  return {px_[i], px_[i + 1], px_[i + 2]};
}

void Image::set(int x, int y, Rgb c) {
  if (x < 0 || y < 0 || x >= w_ || y >= h_) return;
  const size_t i = (static_cast<size_t>(y) * w_ + x) * 3;
  px_[i] = c.r;
  px_[i + 1] = c.g;
  px_[i + 2] = c.b;
}

void Image::fill_rect(int x0, int y0, int x1, int y1, Rgb c) {
  if (x0 > x1) std::swap(x0, x1);
  if (y0 > y1) std::swap(y0, y1);
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, w_ - 1);
  y1 = std::min(y1, h_ - 1);
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) set(x, y, c);
  }
}

void Image::rect(int x0, int y0, int x1, int y1, Rgb c) {
  line(x0, y0, x1, y0, c);
  line(x1, y0, x1, y1, c);
  line(x1, y1, x0, y1, c);
  line(x0, y1, x0, y0, c);
}

void Image::line(double x0, double y0, double x1, double y1, Rgb c, int thickness) {
  if (!std::isfinite(x0) || !std::isfinite(y0) || !std::isfinite(x1) || !std::isfinite(y1)) return;
  // Sample along the segment at sub-pixel steps; bounded so a wild coordinate cannot hang us.
  const double len = std::hypot(x1 - x0, y1 - y0);
  const int steps = static_cast<int>(std::min(std::ceil(len * 2.0), 20000.0)) + 1;
  const int r = std::max(0, thickness / 2);
  for (int i = 0; i <= steps; ++i) {
    const double t = static_cast<double>(i) / steps;
    const int x = static_cast<int>(std::lround(x0 + (x1 - x0) * t));
    const int y = static_cast<int>(std::lround(y0 + (y1 - y0) * t));
    if (r == 0) {
      set(x, y, c);
    } else {
      fill_rect(x - r, y - r, x + r - (thickness % 2 == 0 ? 1 : 0),
                y + r - (thickness % 2 == 0 ? 1 : 0), c);
    }
  }
}

void Image::disc(double cx, double cy, double radius, Rgb c) {
  if (!std::isfinite(cx) || !std::isfinite(cy) || !(radius >= 0) || radius > 4096) return;
  const int x0 = static_cast<int>(std::floor(cx - radius)),
            x1 = static_cast<int>(std::ceil(cx + radius));
  const int y0 = static_cast<int>(std::floor(cy - radius)),
            y1 = static_cast<int>(std::ceil(cy + radius));
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      if ((x - cx) * (x - cx) + (y - cy) * (y - cy) <= radius * radius + 0.25) set(x, y, c);
    }
  }
}

int text_width(const std::string& s, int scale) { return static_cast<int>(s.size()) * 6 * scale; }

void Image::text(int x, int y, const std::string& s, Rgb c, int scale) {
  scale = std::max(1, scale);
  int cx = x;
  for (char ch : s) {
    const auto* g = glyph(ch);
    if (g == nullptr) {
      rect(cx, y, cx + 5 * scale - 1, y + 7 * scale - 1, c);
    } else {
      for (int row = 0; row < 7; ++row) {
        for (int col = 0; col < 5; ++col) {
          if ((*g)[row][col] == '#') {
            fill_rect(cx + col * scale, y + row * scale, cx + (col + 1) * scale - 1,
                      y + (row + 1) * scale - 1, c);
          }
        }
      }
    }
    cx += 6 * scale;
  }
}

void Image::blit(const Image& src, int x, int y) {
  for (int yy = 0; yy < src.height(); ++yy) {
    for (int xx = 0; xx < src.width(); ++xx) set(x + xx, y + yy, src.at(xx, yy));
  }
}

int64_t Image::count_not(Rgb c) const {
  int64_t n = 0;
  for (size_t i = 0; i < px_.size(); i += 3) {
    if (px_[i] != c.r || px_[i + 1] != c.g || px_[i + 2] != c.b) ++n;
  }
  return n;
}

Rgb heat(double t) {
  if (!std::isfinite(t)) t = 1.0;
  t = std::clamp(t, 0.0, 1.0);
  auto mix = [](Rgb a, Rgb b, double u) {
    return Rgb{static_cast<uint8_t>(std::lround(a.r + (b.r - a.r) * u)),
               static_cast<uint8_t>(std::lround(a.g + (b.g - a.g) * u)),
               static_cast<uint8_t>(std::lround(a.b + (b.b - a.b) * u))};
  };
  const Rgb lo{40, 90, 230}, mid{40, 180, 70}, hi{230, 40, 30};
  return t < 0.5 ? mix(lo, mid, t * 2.0) : mix(mid, hi, (t - 0.5) * 2.0);
}

}  // namespace anim::render
