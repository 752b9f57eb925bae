#include "runtime/render/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace anim::render {

Rgb series_colour(int i) {
  static const Rgb k[] = {kBlack,  kBlue,          kRed,          kGreen,
                          kOrange, {150, 60, 190}, {0, 160, 170}, {120, 90, 40}};
  return k[static_cast<size_t>(i) % (sizeof k / sizeof k[0])];
}

Result<Image> line_plot(const std::vector<Series>& series, const PlotOptions& opt) {
  if (series.empty()) return error(Errc::kInvalidArgument, "line_plot: no series");
  if (opt.width < 200 || opt.height < 150)
    return error(Errc::kInvalidArgument, "line_plot: image too small");
  size_t n = 0;
  double lo = 0, hi = -1e300;
  for (const auto& s : series) {
    n = std::max(n, s.y.size());
    for (double v : s.y) {
      if (!std::isfinite(v))
        return error(Errc::kInvalidArgument, "line_plot: series '" + s.name + "' has NaN/Inf");
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
  }
  if (std::isfinite(opt.h_line)) hi = std::max(hi, opt.h_line);
  if (n < 2) return error(Errc::kInvalidArgument, "line_plot: series need at least 2 points");
  if (hi <= lo) hi = lo + 1;
  hi *= 1.08;
  Image img(opt.width, opt.height);
  const int l = 70, r = opt.width - 20, t = 34, b = opt.height - 60;
  img.text(l, 10, opt.title, kBlack, 2);
  img.rect(l, t, r, b, kBlack);
  auto X = [&](double i) { return l + (r - l) * i / static_cast<double>(n - 1); };
  auto Y = [&](double v) { return b - (b - t) * (v - lo) / (hi - lo); };
  char buf[32];
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (hi - lo) * k / 4.0;
    img.line(l - 4, Y(v), l, Y(v), kBlack);
    std::snprintf(buf, sizeof buf, "%.3g", v);
    img.text(2, static_cast<int>(Y(v)) - 3, buf, kBlack);
  }
  for (size_t i = 0; i < n; i += std::max<size_t>(1, n / 9)) {
    img.line(X(i), b, X(i), b + 4, kBlack);
    img.text(static_cast<int>(X(i)) - 3, b + 8, std::to_string(i), kBlack);
  }
  img.text(l + (r - l) / 2 - text_width(opt.x_label) / 2, b + 22, opt.x_label, kBlack);
  img.text(l, t - 10, opt.y_label, kBlack);
  if (std::isfinite(opt.h_line)) {
    for (int x = l; x < r; x += 8) img.line(x, Y(opt.h_line), x + 3, Y(opt.h_line), kGrey);
  }
  int lx = l;
  for (const auto& s : series) {
    for (size_t i = 0; i + 1 < s.y.size(); ++i)
      img.line(X(i), Y(s.y[i]), X(i + 1), Y(s.y[i + 1]), s.colour, 2);
    img.fill_rect(lx, b + 40, lx + 14, b + 46, s.colour);
    img.text(lx + 18, b + 40, s.name, kBlack);
    lx += 18 + text_width(s.name) + 20;
  }
  return img;
}

}  // namespace anim::render
