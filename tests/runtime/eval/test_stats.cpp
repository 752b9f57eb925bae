// FID / diversity / CI against closed forms, and the JSON reader/writer the protocol uses.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "runtime/eval/json.hpp"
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
  auto v = json::Value::object();
  v.set("a", 1);
  v.set("b", "x\"y\n");
  auto arr = json::Value::array();
  arr.push(1.5);
  arr.push(nullptr);
  arr.push(true);
  v.set("c", arr);
  auto back = json::parse(v.dump(), "mem");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->dump(), v.dump());
  EXPECT_EQ(back->find("b")->str(), "x\"y\n");
  EXPECT_DOUBLE_EQ(back->find("c")->items()[0].number(), 1.5);
  auto bad = json::parse("{\n  \"a\": [1, 2,\n}", "f.json");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("f.json:3:"), std::string::npos) << bad.message();
  EXPECT_FALSE(json::parse("[1] x", "t").ok());
  EXPECT_FALSE(json::parse("\"abc", "t").ok());
  EXPECT_FALSE(json::parse(std::string(200, '['), "t").ok());  // nesting bound
}

}  // namespace
