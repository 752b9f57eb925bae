// PNG / GIF output decode back, and the composition pictures are not blank.
#include <gif_lib.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "runtime/render/gif.hpp"
#include "runtime/render/plot.hpp"
#include "runtime/render/png.hpp"
#include "runtime/render/sheet.hpp"

namespace fs = std::filesystem;
using namespace anim::render;

namespace {

fs::path tmp(const std::string& name) {
  fs::path d = fs::path(ANIM_BINARY_DIR) / "test_tmp" / "render";
  fs::create_directories(d);
  return d / name;
}

// A 22-joint figure walking along +z with a velocity jump at frame 40.
Skeleton3 walker(int64_t T = 80) {
  Skeleton3 s;
  s.T = T;
  s.J = 22;
  s.parents = smpl22_parents();
  s.traced = {0, 20, 21};
  s.pos.resize(static_cast<size_t>(T * 22 * 3));
  const float base[22][3] = {{0, .9f, 0},     {.1f, .85f, 0},   {-.1f, .85f, 0},  {0, 1.f, 0},
                             {.1f, .5f, 0},   {-.1f, .5f, 0},   {0, 1.1f, 0},     {.1f, .1f, 0},
                             {-.1f, .1f, 0},  {0, 1.2f, 0},     {.1f, 0, .1f},    {-.1f, 0, .1f},
                             {0, 1.4f, 0},    {.1f, 1.35f, 0},  {-.1f, 1.35f, 0}, {0, 1.6f, 0},
                             {.2f, 1.35f, 0}, {-.2f, 1.35f, 0}, {.3f, 1.1f, 0},   {-.3f, 1.1f, 0},
                             {.35f, .9f, 0},  {-.35f, .9f, 0}};
  for (int64_t t = 0; t < T; ++t) {
    const float z = t < 40 ? 0.02f * t : 0.8f + 0.05f * (t - 40);
    for (int j = 0; j < 22; ++j) {
      const float swing = (j >= 18) ? 0.1f * std::sin(0.2f * t + j) : 0.f;
      s.pos[static_cast<size_t>((t * 22 + j) * 3 + 0)] = base[j][0];
      s.pos[static_cast<size_t>((t * 22 + j) * 3 + 1)] = base[j][1];
      s.pos[static_cast<size_t>((t * 22 + j) * 3 + 2)] = base[j][2] + z + swing;
    }
  }
  return s;
}

TEST(Render, PngRoundTrip) {
  Image img(64, 32);
  img.line(0, 0, 63, 31, kRed, 2);
  img.text(2, 2, "AB 12", kBlue);
  const auto p = tmp("rt.png");
  ASSERT_TRUE(write_png(p.string(), img));
  auto back = read_png(p.string());
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->width(), 64);
  EXPECT_EQ(back->height(), 32);
  EXPECT_EQ(back->rgb(), img.rgb());
  EXPECT_GT(back->count_not(kWhite), 50);
}

TEST(Render, PngReadRejectsGarbage) {
  const auto p = tmp("bad.png");
  std::ofstream(p) << "not a png";
  EXPECT_FALSE(read_png(p.string()).ok());
  EXPECT_FALSE(read_png(tmp("missing.png").string()).ok());
  EXPECT_FALSE(write_png("/nonexistent-dir/x.png", Image(4, 4)).is_ok());
}

TEST(Render, TextDrawsGlyphsAndBoxesUnknown) {
  Image a(40, 10), b(40, 10);
  a.text(0, 0, "I", kBlack);
  b.text(0, 0, "\x01", kBlack);        // no glyph: hollow box
  EXPECT_EQ(a.count_not(kWhite), 11);  // 3 + 5 + 3 dots
  EXPECT_EQ(b.count_not(kWhite), 20);  // perimeter of a 5x7 box
  Image c(40, 10);
  c.text(0, 0, "i", kBlack);
  EXPECT_EQ(c.rgb(), a.rgb());
}

TEST(Render, GifDecodesWithFramesAndTrailer) {
  const auto p = tmp("anim.gif");
  {
    GifWriter g;
    ASSERT_TRUE(g.open(p.string(), 32, 24, 4));
    for (int i = 0; i < 3; ++i) {
      Image f(32, 24);
      f.disc(5 + 10 * i, 12, 4, kRed);
      ASSERT_TRUE(g.add_frame(f));
    }
    EXPECT_FALSE(g.add_frame(Image(10, 10)).is_ok());
    EXPECT_EQ(g.frames(), 3);
    ASSERT_TRUE(g.close());
  }
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GT(bytes.size(), 20u);
  EXPECT_EQ(bytes.substr(0, 6), "GIF89a");
  EXPECT_EQ(bytes.back(), ';');
  int err = 0;
  GifFileType* gf = DGifOpenFileName(p.string().c_str(), &err);
  ASSERT_NE(gf, nullptr);
  ASSERT_EQ(DGifSlurp(gf), GIF_OK);
  EXPECT_EQ(gf->SWidth, 32);
  EXPECT_EQ(gf->SHeight, 24);
  EXPECT_EQ(gf->ImageCount, 3);
  // The red disc of frame 0 is at x=5: its pixel maps to a red-ish palette entry.
  const SavedImage& f0 = gf->SavedImages[0];
  const GifColorType c = gf->SColorMap->Colors[f0.RasterBits[12 * 32 + 5]];
  EXPECT_GT(c.Red, 150);
  EXPECT_LT(c.Green, 100);
  const GifColorType w = gf->SColorMap->Colors[f0.RasterBits[0]];
  EXPECT_EQ(w.Red + w.Green + w.Blue, 765);
  DGifCloseFile(gf, &err);
}

TEST(Render, SheetAndGifOfAComposition) {
  const Skeleton3 s = walker();
  SheetOptions o;
  o.boundaries = {40};
  o.captions = {"walk", "run"};
  o.title = "TEST";
  auto img = render_sheet(s, o);
  ASSERT_TRUE(img.ok()) << img.message();
  EXPECT_EQ(img->width(), 8 * 150 + 20);
  EXPECT_GT(img->count_not(kWhite), 5000);
  // The velocity jump makes the root path turn red somewhere near the boundary.
  int64_t reddish = 0;
  for (size_t i = 0; i < img->rgb().size(); i += 3) {
    if (img->rgb()[i] == heat(1.0).r && img->rgb()[i + 1] == heat(1.0).g) ++reddish;
  }
  EXPECT_GT(reddish, 0);
  const auto p = tmp("sheet.png");
  ASSERT_TRUE(write_png(p.string(), *img));
  ASSERT_TRUE(read_png(p.string()).ok());

  Skeleton3 robot = s;  // a second skeleton beside the human
  auto both = render_sheet(s, o, &robot);
  ASSERT_TRUE(both.ok()) << both.message();
  EXPECT_NE(both->rgb(), img->rgb());
  ASSERT_TRUE(render_gif(tmp("comp.gif").string(), s, o, &robot, 4, 200, 160));
  EXPECT_GT(fs::file_size(tmp("comp.gif")), 500u);
}

TEST(Render, BadSkeletonsAreRejected) {
  Skeleton3 s = walker(10);
  s.parents[3] = 40;
  EXPECT_FALSE(render_sheet(s, {}).ok());
  s = walker(10);
  s.pos[5] = std::nanf("");
  EXPECT_FALSE(render_sheet(s, {}).ok());
  s = walker(10);
  s.pos.resize(7);
  EXPECT_FALSE(render_sheet(s, {}).ok());
}

TEST(Render, LinePlot) {
  std::vector<Series> ser{{"GT", {0.01, 0.02, 0.015}, series_colour(0)},
                          {"BPE", {0.02, 0.05, 0.01}, series_colour(1)}};
  PlotOptions po;
  po.title = "JERK";
  po.h_line = 0.016;
  auto img = line_plot(ser, po);
  ASSERT_TRUE(img.ok()) << img.message();
  EXPECT_GT(img->count_not(kWhite), 1000);
  EXPECT_FALSE(line_plot({}, po).ok());
  EXPECT_FALSE(line_plot({{"x", {1.0}, kBlack}}, po).ok());
}

}  // namespace
