// Dataset cache: write/load of a synthetic cache, corrupt files, and checks of the real cache
// (build/dataset, skipped when it has not been built).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "bandai_fixture.hpp"
#include "runtime/data/bandai.hpp"
#include "runtime/data/cache_format.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/features.hpp"

using namespace anim::data;
namespace fs = std::filesystem;

namespace {

std::string write_synthetic(const std::string& name, int64_t rows_per_clip = 3) {
  const std::string dir = ::testing::TempDir() + "/" + name + std::to_string(::getpid());
  fs::create_directories(dir);
  cache::Header h;
  h.layout = "bandai";
  h.fps = 30;
  h.dim = anim::skeleton::bandai_layout().dim;
  h.skeleton = anim::skeleton::bandai_layout().skeleton;
  for (int i = 0; i < 2; ++i) {
    ClipInfo c;
    c.name = "clip" + std::to_string(i);
    c.content = i == 0 ? "walk" : "wave right hand";
    c.style = i == 0 ? "normal" : "elderly";
    c.raw_content = i == 0 ? "walk" : "wave-right-hand";
    c.raw_style = i == 0 ? "normal" : "elderly";
    c.dataset = 2;
    c.split = i == 0 ? "train" : "test";
    c.held_out_combo = i == 1;
    c.offset = i * rows_per_clip;
    c.length = rows_per_clip;
    h.clips.push_back(c);
  }
  h.rows = 2 * rows_per_clip;
  std::vector<float> mean(static_cast<size_t>(h.dim), 0.5f), stdv(static_cast<size_t>(h.dim), 2.0f);
  std::vector<float> f(static_cast<size_t>(h.rows * h.dim));
  for (size_t i = 0; i < f.size(); ++i) f[i] = static_cast<float>(i);
  EXPECT_TRUE(cache::write(dir + "/dataset.bin", h, mean, stdv, f.data()).is_ok());
  return dir;
}

std::string real_dir() {
  if (const char* e = std::getenv("ANIM_DATASET_DIR")) return e;
  return std::string(ANIM_SOURCE_DIR) + "/build/dataset";
}

}  // namespace

TEST(DatasetCache, WriteAndLoad) {
  const std::string dir = write_synthetic("cache_ok");
  auto ds = MotionDataset::load(dir);
  ASSERT_TRUE(ds.ok()) << ds.message();
  EXPECT_EQ(ds->feature_dim(), 251);
  EXPECT_EQ(ds->fps(), 30);
  ASSERT_EQ(ds->clips().size(), 2u);
  EXPECT_EQ(ds->clips()[1].content, "wave right hand");
  EXPECT_TRUE(ds->clips()[1].held_out_combo);
  EXPECT_EQ(ds->features(1)[0], static_cast<float>(3 * 251));
  EXPECT_EQ(ds->mean()[7], 0.5f);
  EXPECT_EQ(ds->std()[7], 2.0f);
  EXPECT_EQ(ds->skeleton().num_joints(), 21);
  EXPECT_EQ(ds->layout().name, "bandai");
  EXPECT_EQ(ds->clips_in_split("test"), (std::vector<size_t>{1}));
  EXPECT_EQ(ds->features(5), nullptr);
  const auto p = ds->phrases(1);
  EXPECT_NE(std::find(p.begin(), p.end(), "an elderly person waves their right hand"), p.end());
  fs::remove_all(dir);
}

TEST(DatasetCache, CorruptFilesGiveErrors) {
  const std::string dir = write_synthetic("cache_bad");
  const std::string bin = dir + "/dataset.bin";
  const auto size = fs::file_size(bin);
  fs::resize_file(bin, size - 100);
  auto t = MotionDataset::load(dir);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.message().find("truncated"), std::string::npos) << t.message();
  {
    std::ofstream o(bin, std::ios::binary | std::ios::trunc);
    o << "NOTADATASET and some bytes";
  }
  auto m = MotionDataset::load(dir);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.message().find("bad magic"), std::string::npos) << m.message();
  auto missing = MotionDataset::load(dir + "/nope");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), anim::Errc::kNotFound);
  fs::remove_all(dir);
}

TEST(RealDataset, Invariants) {
  auto ds = MotionDataset::load(real_dir());
  if (!ds) GTEST_SKIP() << "no built dataset at " << real_dir() << " (motion dataset build)";
  EXPECT_EQ(ds->clips().size(), 3076u);
  EXPECT_EQ(ds->feature_dim(), 251);
  EXPECT_EQ(ds->fps(), 30);
  const int64_t F = ds->feature_dim();
  std::set<std::pair<std::string, std::string>> held, train_combos;
  std::vector<double> sum(static_cast<size_t>(F), 0.0);
  int64_t train_rows = 0, rows = 0;
  for (size_t i = 0; i < ds->clips().size(); ++i) {
    const auto& c = ds->clips()[i];
    rows += c.length;
    if (c.held_out_combo) {
      EXPECT_EQ(c.split, "test") << c.name;
      held.insert({c.content, c.style});
    }
    if (c.split == "train") train_combos.insert({c.content, c.style});
    const float* f = ds->features(i);
    for (int64_t k = 0; k < c.length * F; ++k) ASSERT_TRUE(std::isfinite(f[k])) << c.name;
    if (c.split == "train") {
      for (int64_t r = 0; r < c.length; ++r) {
        for (int64_t d = 0; d < F; ++d) sum[static_cast<size_t>(d)] += f[r * F + d];
      }
      train_rows += c.length;
    }
  }
  EXPECT_EQ(rows, ds->total_frames());
  EXPECT_GE(held.size(), 6u);
  for (const auto& h : held) EXPECT_EQ(train_combos.count(h), 0u) << h.first << "/" << h.second;
  for (int64_t d = 0; d < F; ++d) {
    EXPECT_NEAR(sum[static_cast<size_t>(d)] / static_cast<double>(train_rows), 0.0, 1e-3)
        << "dim " << d;
  }
}

TEST(RealDataset, ClipDecodesToItsMotion) {
  auto ds = MotionDataset::load(real_dir());
  if (!ds) GTEST_SKIP() << "no built dataset at " << real_dir();
  if (anim::test::bandai_sample_dir().empty()) GTEST_SKIP() << "Bandai archive not available";
  const std::string name = "dataset-1_walk_normal_001";
  size_t idx = ds->clips().size();
  for (size_t i = 0; i < ds->clips().size(); ++i) {
    if (ds->clips()[i].name == name) idx = i;
  }
  ASSERT_LT(idx, ds->clips().size());
  const auto& c = ds->clips()[idx];
  std::vector<float> f(ds->features(idx), ds->features(idx) + c.length * ds->feature_dim());
  anim::skeleton::denormalize(f, ds->mean(), ds->std());
  int64_t n = 0;
  auto direct =
      bandai_clip_features(anim::test::bandai_sample_dir() + "/" + name + ".bvh", &n, nullptr);
  ASSERT_TRUE(direct.ok()) << direct.message();
  ASSERT_EQ(n, c.length);
  double err = 0;
  for (size_t i = 0; i < f.size(); ++i) err = std::max(err, double(std::abs(f[i] - (*direct)[i])));
  EXPECT_LT(err, 1e-4) << "cache features differ from a fresh encode";
}
