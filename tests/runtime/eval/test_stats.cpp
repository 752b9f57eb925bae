// FID / diversity / CI against closed forms, and the JSON reader/writer the protocol uses.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "runtime/eval/json_io.hpp"
#include "runtime/eval/stats.hpp"

using namespace anim::eval;

namespace {

Embeddings gaussian(int n, int d, double shift, double scale, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Embeddings e;
  for (int i = 0; i < n; ++i) {
    std::vector<float> row(static_cast<size_t>(d));
    for (auto& v : row) v = static_cast<float>(shift + scale * g(rng));
    e.add(row);
  }
  return e;
}

TEST(Stats, FidIsZeroForIdenticalSetsAndMeanShiftOtherwise) {
  const auto a = gaussian(500, 4, 0.0, 1.0, 1);
  auto same = fid(a, a);
  ASSERT_TRUE(same.ok());
  EXPECT_NEAR(*same, 0.0, 1e-6);
  // Same samples shifted by 2 on every axis: covariances equal, FID = |shift|^2 = 4 * 4.
  Embeddings b = a;
  for (auto& v : b.data) v += 2.0f;
  auto shifted = fid(a, b);
  ASSERT_TRUE(shifted.ok());
  EXPECT_NEAR(*shifted, 16.0, 1e-3);
  // Scaled by 2: cov 4x, FID = d * (1 + 4 - 2*2) * var(a) ~= 4 * 1.
  Embeddings c = a;
  for (auto& v : c.data) v *= 2.0f;
  auto scaled = fid(a, c);
  ASSERT_TRUE(scaled.ok());
  EXPECT_NEAR(*scaled, 4.0, 0.5);
  EXPECT_FALSE(fid(a, gaussian(1, 4, 0, 1, 2)).ok());
  EXPECT_FALSE(fid(a, gaussian(10, 3, 0, 1, 2)).ok());
}

TEST(Stats, DiversityOfTwoPointsIsTheirDistance) {
  Embeddings e;
  e.add({0.f, 0.f});
  e.add({3.f, 4.f});
  auto d = diversity(e, 50, 3);
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(*d, 5.0, 1e-9);
  Embeddings one;
  one.add({1.f});
  EXPECT_FALSE(diversity(one, 10, 1).ok());
}

TEST(Stats, MeanCi) {
  const auto m = mean_ci({1.0, 3.0});
  EXPECT_DOUBLE_EQ(m.mean, 2.0);
  EXPECT_NEAR(m.ci95, 1.96 * 1.0 / std::sqrt(2.0), 1e-12);
  EXPECT_EQ(mean_ci({}).n, 0);
}

TEST(Json, RoundTripAndErrors) {
  Json v = Json::object();
  v["a"] = 1;
  v["b"] = "x\"y\n";
  v["c"] = Json::array({1.5, nullptr, true});
  auto back = parse_json(v.dump(), "mem");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->dump(), v.dump());
  EXPECT_EQ(find(*back, "b")->get<std::string>(), "x\"y\n");
  EXPECT_DOUBLE_EQ(find(*back, "c")->at(0).get<double>(), 1.5);
  EXPECT_EQ(find(*back, "missing"), nullptr);
  auto bad = parse_json("{\n  \"a\": [1, 2,\n}", "f.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("f.json:3:"), std::string::npos) << bad.message();
  EXPECT_FALSE(parse_json("[1] x", "t").ok());
  EXPECT_FALSE(parse_json("\"abc", "t").ok());
  EXPECT_FALSE(parse_json(std::string(200, '['), "t").ok());
  // Well-formed but deeper than the bound.
  auto deep = parse_json(std::string(100, '[') + std::string(100, ']'), "d.json");
  ASSERT_FALSE(deep.ok());
  EXPECT_NE(deep.message().find("d.json"), std::string::npos) << deep.message();
}

TEST(Json, FilesNameThePath) {
  const std::string p = std::string(ANIM_BINARY_DIR) + "/test_tmp_json_io.json";
  Json v = Json::object();
  v["z"] = 1;
  v["a"] = 2;  // insertion order must survive writing
  ASSERT_TRUE(write_json_file(p, v).is_ok());
  auto r = read_json_file(p);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r->dump(), "{\"z\":1,\"a\":2}");
  auto missing = read_json_file(p + ".nope");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find(".nope"), std::string::npos);
}

// A small report stays in the stream buffer until close: a full disk (/dev/full fails every
// write with ENOSPC) must still be reported.
TEST(Json, WriteReportsAFullDisk) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  auto st = write_json_file("/dev/full", Json{{"a", 1}});
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("/dev/full"), std::string::npos) << st.message();
}

}  // namespace
