#include "runtime/render/sheet.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "runtime/metrics/jerk.hpp"
#include "runtime/render/gif.hpp"

namespace anim::render {

std::vector<int> smpl22_parents() {
  return {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19};
}

Status validate(const Skeleton3& s, const std::string& what) {
  if (s.T <= 0 || s.J <= 0 || static_cast<int64_t>(s.pos.size()) != s.T * s.J * 3) {
    return error(Errc::kInvalidArgument, what + ": positions must be [T,J,3] with T,J > 0");
  }
  if (!s.parents.empty()) {
    if (static_cast<int64_t>(s.parents.size()) != s.J) {
      return error(Errc::kInvalidArgument, what + ": " + std::to_string(s.parents.size()) +
                                               " parents for " + std::to_string(s.J) + " joints");
    }
    for (size_t j = 0; j < s.parents.size(); ++j) {
      if (s.parents[j] < -1 || s.parents[j] >= s.J || s.parents[j] == static_cast<int>(j)) {
        return error(Errc::kInvalidArgument, what + ": parent of joint " + std::to_string(j) +
                                                 " is " + std::to_string(s.parents[j]));
      }
    }
  }
  for (const auto& [a, b] : s.edges) {
    if (a < 0 || b < 0 || a >= s.J || b >= s.J) {
      return error(Errc::kInvalidArgument, what + ": edge (" + std::to_string(a) + ", " +
                                               std::to_string(b) + ") out of range");
    }
  }
  for (int j : s.traced) {
    if (j < 0 || j >= s.J)
      return error(Errc::kInvalidArgument,
                   what + ": traced joint " + std::to_string(j) + " out of range");
  }
  for (float v : s.pos) {
    if (!std::isfinite(v))
      return error(Errc::kInvalidArgument, what + ": positions contain NaN/Inf");
  }
  return Status::ok();
}

namespace {

// Side view: horizontal = the ground axis (x or z) along which the root travels most, vertical = y.
struct View {
  int axis = 2;
  double h_min = 0, h_max = 0, y_min = 0, y_max = 0;
  double body_w = 1.0;  // widest horizontal extent of one pose over the sequence
};

float P(const Skeleton3& s, int64_t t, int64_t j, int c) {
  return s.pos[static_cast<size_t>((t * s.J + j) * 3 + c)];
}

View make_view(const Skeleton3& s) {
  View v;
  double rx[2] = {1e30, -1e30}, rz[2] = {1e30, -1e30};
  v.y_min = 1e30;
  v.y_max = -1e30;
  for (int64_t t = 0; t < s.T; ++t) {
    rx[0] = std::min<double>(rx[0], P(s, t, 0, 0));
    rx[1] = std::max<double>(rx[1], P(s, t, 0, 0));
    rz[0] = std::min<double>(rz[0], P(s, t, 0, 2));
    rz[1] = std::max<double>(rz[1], P(s, t, 0, 2));
    for (int64_t j = 0; j < s.J; ++j) {
      v.y_min = std::min<double>(v.y_min, P(s, t, j, 1));
      v.y_max = std::max<double>(v.y_max, P(s, t, j, 1));
    }
  }
  v.axis = (rx[1] - rx[0] > rz[1] - rz[0]) ? 0 : 2;
  v.h_min = 1e30;
  v.h_max = -1e30;
  for (int64_t t = 0; t < s.T; ++t) {
    for (int64_t j = 0; j < s.J; ++j) {
      v.h_min = std::min<double>(v.h_min, P(s, t, j, v.axis));
      v.h_max = std::max<double>(v.h_max, P(s, t, j, v.axis));
    }
  }
  v.body_w = 1e-3;
  for (int64_t t = 0; t < s.T; ++t) {
    double lo = 1e30, hi = -1e30;
    for (int64_t j = 0; j < s.J; ++j) {
      lo = std::min<double>(lo, P(s, t, j, v.axis));
      hi = std::max<double>(hi, P(s, t, j, v.axis));
    }
    v.body_w = std::max(v.body_w, hi - lo);
  }
  if (v.y_max - v.y_min < 1e-6) v.y_max = v.y_min + 1.0;
  if (v.h_max - v.h_min < 1e-6) v.h_max = v.h_min + 1.0;
  return v;
}

// Maps metres to pixels inside a box.
struct Mapper {
  double ox = 0, oy = 0, scale = 1, h0 = 0, y0 = 0;
  int axis = 2;
  double x(double h) const { return ox + (h - h0) * scale; }
  double y(double yy) const { return oy - (yy - y0) * scale; }
};

void draw_pose(Image& img, const Skeleton3& s, int64_t t, const Mapper& m, Rgb bone, Rgb joint,
               int thick) {
  for (const auto& [a, b] : s.edges) {
    img.line(m.x(P(s, t, a, m.axis)), m.y(P(s, t, a, 1)), m.x(P(s, t, b, m.axis)),
             m.y(P(s, t, b, 1)), bone, thick);
  }
  for (int64_t j = 0; j < s.J; ++j) {
    const int p = (s.parents.empty() || !s.edges.empty()) ? -1 : s.parents[static_cast<size_t>(j)];
    if (p >= 0) {
      img.line(m.x(P(s, t, j, m.axis)), m.y(P(s, t, j, 1)), m.x(P(s, t, p, m.axis)),
               m.y(P(s, t, p, 1)), bone, thick);
    }
  }
  for (int64_t j = 0; j < s.J; ++j)
    img.disc(m.x(P(s, t, j, m.axis)), m.y(P(s, t, j, 1)), thick * 0.9 + 0.5, joint);
}

int segment_of(int64_t t, const std::vector<int64_t>& b) {
  int s = 0;
  for (int64_t tau : b) {
    if (t >= tau) ++s;
  }
  return s;
}

std::string caption_of(int seg, const SheetOptions& o) {
  if (seg < static_cast<int>(o.captions.size())) return o.captions[static_cast<size_t>(seg)];
  return "segment " + std::to_string(seg);
}

// Jerk of one joint per frame (L1 over xyz, m/frame^3), indexed like eval::jerk_per_frame.
std::vector<double> joint_jerk(const Skeleton3& s, int64_t j) {
  std::vector<float> one(static_cast<size_t>(s.T * 3));
  for (int64_t t = 0; t < s.T; ++t) {
    for (int c = 0; c < 3; ++c) one[static_cast<size_t>(t * 3 + c)] = P(s, t, j, c);
  }
  return eval::jerk_per_frame(one.data(), s.T, 1);
}

// Colour of the trajectory at frame t from the jerk index nearest to it (jerk k spans k..k+3).
Rgb dev_colour(const std::vector<double>& jerk, int64_t t, const SheetOptions& o) {
  if (jerk.empty()) return kGrey;
  const int64_t k = std::clamp<int64_t>(t - 1, 0, static_cast<int64_t>(jerk.size()) - 1);
  const double dev = std::fabs(jerk[static_cast<size_t>(k)] - o.j_avg);
  return heat(dev / (o.deviation_scale * std::max(o.j_avg, 1e-9)));
}

void draw_overview(Image& img, int x0, int y0, int w, int h, const Skeleton3& s, const View& v,
                   const SheetOptions& o) {
  img.rect(x0, y0, x0 + w - 1, y0 + h - 1, kGrey);
  img.text(x0 + 6, y0 + 6, "SIDE VIEW: ROOT AND HAND PATHS, COLOUR = |JERK - J_AVG|", kBlack);
  const double sx = (w - 40) / (v.h_max - v.h_min), sy = (h - 50) / (v.y_max - v.y_min);
  Mapper m;
  m.scale = std::min(sx, sy);
  m.axis = v.axis;
  m.h0 = v.h_min;
  m.y0 = v.y_min;
  m.ox = x0 + 20 + ((w - 40) - (v.h_max - v.h_min) * m.scale) / 2;
  m.oy = y0 + h - 15;
  img.line(x0 + 5, m.oy, x0 + w - 5, m.oy, kLightGrey);
  for (int64_t tau : o.boundaries) {
    if (tau >= 0 && tau < s.T) draw_pose(img, s, tau, m, kLightGrey, kGrey, 1);
  }
  std::vector<int> traced = s.traced.empty() ? std::vector<int>{0} : s.traced;
  for (int j : traced) {
    const auto jerk = joint_jerk(s, j);
    for (int64_t t = 0; t + 1 < s.T; ++t) {
      img.line(m.x(P(s, t, j, v.axis)), m.y(P(s, t, j, 1)), m.x(P(s, t + 1, j, v.axis)),
               m.y(P(s, t + 1, j, 1)), dev_colour(jerk, t, o), 2);
    }
    for (size_t i = 0; i < o.boundaries.size(); ++i) {
      const int64_t tau = o.boundaries[i];
      if (tau < 0 || tau >= s.T) continue;
      img.disc(m.x(P(s, tau, j, v.axis)), m.y(P(s, tau, j, 1)), 3.5, kBlack);
    }
  }
  // Legend of the colour ramp.
  for (int i = 0; i < 100; ++i)
    img.line(x0 + w - 120 + i, y0 + 20, x0 + w - 120 + i, y0 + 28, heat(i / 99.0));
  img.text(x0 + w - 150, y0 + 32, "0", kBlack);
  img.text(x0 + w - 40, y0 + 32, std::to_string(static_cast<int>(o.deviation_scale)) + "J", kBlack);
}

void draw_timeline(Image& img, int x0, int y0, int w, int h, const Skeleton3& s,
                   const SheetOptions& o) {
  img.rect(x0, y0, x0 + w - 1, y0 + h - 1, kGrey);
  const auto jerk = eval::jerk_per_frame(s.pos.data(), s.T, s.J);
  double mx = o.j_avg * 2;
  for (double j : jerk) mx = std::max(mx, j);
  const int px0 = x0 + 10, px1 = x0 + w - 10, py0 = y0 + 18, py1 = y0 + h - 22;
  auto X = [&](double t) {
    return px0 + (px1 - px0) * t / std::max<double>(1.0, static_cast<double>(s.T - 1));
  };
  auto Y = [&](double j) { return py1 - (py1 - py0) * j / mx; };
  char buf[96];
  std::snprintf(buf, sizeof buf, "JERK MAX OVER JOINTS (M/FRAME3), PEAK %.4f, J_AVG %.4f", mx,
                o.j_avg);
  img.text(x0 + 6, y0 + 5, buf, kBlack);
  for (int x = px0; x < px1; x += 6) img.line(x, Y(o.j_avg), x + 2, Y(o.j_avg), kGreen);
  for (size_t k = 0; k + 1 < jerk.size(); ++k) {
    img.line(X(k + 1.5), Y(jerk[k]), X(k + 2.5), Y(jerk[k + 1]), kBlue, 1);
  }
  std::vector<int64_t> edges{0};
  for (int64_t b : o.boundaries) edges.push_back(b);
  edges.push_back(s.T);
  for (size_t i = 0; i + 1 < edges.size(); ++i) {
    if (i > 0) img.line(X(edges[i]), py0, X(edges[i]), py1, kRed, 1);
    std::string cap = caption_of(static_cast<int>(i), o);
    const int room = static_cast<int>(X(edges[i + 1]) - X(edges[i])) / 6;
    if (room >= 2) {
      if (static_cast<int>(cap.size()) > room) cap = cap.substr(0, static_cast<size_t>(room));
      img.text(static_cast<int>(X(edges[i])) + 2, py1 + 6, cap, kBlack);
    }
  }
}

// Pose of frame t centred (horizontally) in a box `box_w` wide with its floor at `bottom`.
Mapper panel_mapper(const Skeleton3& s, const View& v, int64_t t, double cx, double bottom,
                    double avail_h, double box_w) {
  Mapper m;
  m.axis = v.axis;
  m.scale = std::min(avail_h / (v.y_max - v.y_min), 0.9 * box_w / v.body_w);
  double lo = 1e30, hi = -1e30;
  for (int64_t j = 0; j < s.J; ++j) {
    lo = std::min<double>(lo, P(s, t, j, v.axis));
    hi = std::max<double>(hi, P(s, t, j, v.axis));
  }
  m.h0 = 0.5 * (lo + hi);
  m.y0 = v.y_min;
  m.ox = cx;
  m.oy = bottom;
  return m;
}

void draw_panel(Image& img, int x0, int y0, int w, int h, const Skeleton3& s, const View& v,
                int64_t t, const SheetOptions& o, const Skeleton3* robot, const View* rv) {
  bool near = false;
  for (int64_t tau : o.boundaries) near = near || std::llabs(t - tau) <= 15;
  img.rect(x0, y0, x0 + w - 1, y0 + h - 1, near ? kRed : kGrey);
  const int seg = segment_of(t, o.boundaries);
  std::string cap = caption_of(seg, o);
  const size_t room = static_cast<size_t>(std::max(1, (w - 8) / 6));
  if (cap.size() > room) cap = cap.substr(0, room);
  img.text(x0 + 4, y0 + 4, "F" + std::to_string(t), kBlack);
  img.text(x0 + 4, y0 + h - 12, cap, kBlack);
  const double avail_h = h - 34;
  if (robot == nullptr) {
    draw_pose(img, s, t, panel_mapper(s, v, t, x0 + w / 2.0, y0 + h - 18, avail_h, w), kBlack,
              kBlue, 2);
    return;
  }
  draw_pose(img, s, t, panel_mapper(s, v, t, x0 + w * 0.27, y0 + h - 18, avail_h, w * 0.5), kBlack,
            kBlue, 2);
  const int64_t rt = std::min<int64_t>(t, robot->T - 1);
  draw_pose(img, *robot, rt,
            panel_mapper(*robot, *rv, rt, x0 + w * 0.75, y0 + h - 18, avail_h, w * 0.46), kOrange,
            kRed, 2);
}

}  // namespace

Result<Image> render_sheet(const Skeleton3& human, const SheetOptions& opt,
                           const Skeleton3* robot) {
  if (auto st = validate(human, "human joints"); !st) return st;
  if (robot != nullptr) {
    if (auto st = validate(*robot, "robot links"); !st) return st;
  }
  if (opt.panels_per_row <= 0 || opt.keyframes <= 0 || opt.panel_w < 40 || opt.panel_h < 60) {
    return error(Errc::kInvalidArgument, "render_sheet: bad layout options");
  }
  const View v = make_view(human);
  View rv;
  if (robot != nullptr) rv = make_view(*robot);
  const int kf = static_cast<int>(std::min<int64_t>(opt.keyframes, human.T));
  const int rows = (kf + opt.panels_per_row - 1) / opt.panels_per_row;
  const int W = opt.panels_per_row * opt.panel_w + 20;
  const int title_h = 24, over_h = 240, line_h = 110;
  const int H = title_h + over_h + line_h + rows * opt.panel_h + 40;
  Image img(W, H);
  img.text(10, 8, opt.title.empty() ? "COMPOSITION" : opt.title, kBlack, 2);
  draw_overview(img, 10, title_h, W - 20, over_h, human, v, opt);
  draw_timeline(img, 10, title_h + over_h + 6, W - 20, line_h, human, opt);
  const int top = title_h + over_h + line_h + 16;
  for (int i = 0; i < kf; ++i) {
    const int64_t t =
        kf == 1
            ? 0
            : static_cast<int64_t>(std::llround(static_cast<double>(i) * (human.T - 1) / (kf - 1)));
    const int r = i / opt.panels_per_row, c = i % opt.panels_per_row;
    // Drawn into its own image so long limbs or a far-off joint cannot spill into the neighbours.
    Image panel(opt.panel_w - 4, opt.panel_h - 4);
    draw_panel(panel, 0, 0, panel.width(), panel.height(), human, v, t, opt, robot,
               robot ? &rv : nullptr);
    img.blit(panel, 10 + c * opt.panel_w, top + r * opt.panel_h);
  }
  return img;
}

Status render_gif(const std::string& path, const Skeleton3& human, const SheetOptions& opt,
                  const Skeleton3* robot, int stride, int width, int height) {
  if (auto st = validate(human, "human joints"); !st) return st;
  if (robot != nullptr) {
    if (auto st = validate(*robot, "robot links"); !st) return st;
  }
  if (stride < 1 || width < 64 || height < 64)
    return error(Errc::kInvalidArgument, "render_gif: bad options");
  const View v = make_view(human);
  View rv;
  if (robot != nullptr) rv = make_view(*robot);
  GifWriter gif;
  const int delay =
      std::max(1, static_cast<int>(std::lround(100.0 * stride / std::max(1.0, opt.fps))));
  if (auto st = gif.open(path, width, height, delay); !st) return st;
  for (int64_t t = 0; t < human.T; t += stride) {
    Image f(width, height);
    draw_panel(f, 0, 0, width, height, human, v, t, opt, robot, robot ? &rv : nullptr);
    if (auto st = gif.add_frame(f); !st) return st;
  }
  return gif.close();
}

}  // namespace anim::render
