// Protocol file: parse errors name the place; with the dataset present, make_protocol is
// deterministic, has the required shape and equals the committed config/eval/protocol_v1.json.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "runtime/data/dataset.hpp"
#include "runtime/eval/protocol.hpp"
#include "tests/support/dataset_cache.hpp"

namespace fs = std::filesystem;
using namespace anim::eval;

namespace {

fs::path tmp(const std::string& name) {
  fs::path d = fs::path(ANIM_BINARY_DIR) / "test_tmp" / "eval";
  fs::create_directories(d);
  return d / name;
}

TEST(Protocol, BadFilesAreRejectedWithThePlace) {
  const auto p = tmp("bad.json");
  std::ofstream(p) << R"({"compositions": [{"lengths": [30, 40], "text": ["walk"]}]})";
  auto r = load_protocol(p.string());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("compositions[0]"), std::string::npos) << r.message();
  std::ofstream(p) << R"({"compositions": [{"lengths": [30, -4], "text": ["walk", "run"]}]})";
  r = load_protocol(p.string());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("segment 1"), std::string::npos) << r.message();
  std::ofstream(p) << R"({"compositions": [})";
  EXPECT_FALSE(load_protocol(p.string()).ok());
  EXPECT_FALSE(load_protocol(tmp("missing.json").string()).ok());
}

TEST(Protocol, SaveLoadRoundTrip) {
  Protocol p;
  p.seed = 5;
  Composition c;
  c.id = 3;
  c.scenario = "in-distribution";
  c.segments = {{"walk happily", 40, "walk", "happy"},
                {"a person runs forward", 60, "run", "normal"}};
  p.compositions.push_back(c);
  ASSERT_TRUE(save_protocol(tmp("rt.json").string(), p).is_ok());
  auto r = load_protocol(tmp("rt.json").string());
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r->compositions.size(), 1u);
  EXPECT_EQ(r->compositions[0].id, 3);
  EXPECT_EQ(r->compositions[0].segments[1].text, "a person runs forward");
  EXPECT_EQ(r->compositions[0].segments[1].frames, 60);
  EXPECT_EQ(r->compositions[0].segments[0].style, "happy");
  EXPECT_EQ(r->seed, 5u);
}

TEST(Protocol, GeneratedFromTheDatasetMatchesTheCommittedFile) {
  const std::string dir = anim::test::dataset_dir();
  if (!fs::exists(dir + "/READY"))
    GTEST_SKIP() << "dataset cache " << dir << " not built (see docs/data.md)";
  auto ds = anim::data::MotionDataset::load(dir);
  ASSERT_TRUE(ds.ok()) << ds.message();
  auto a = make_protocol(*ds, {});
  auto b = make_protocol(*ds, {});
  ASSERT_TRUE(a.ok()) << a.message();
  ASSERT_TRUE(save_protocol(tmp("p1.json").string(), *a).is_ok());
  ASSERT_TRUE(save_protocol(tmp("p2.json").string(), *b).is_ok());
  auto slurp = [](const fs::path& p) {
    std::ifstream in(p);
    return std::string((std::istreambuf_iterator<char>(in)), {});
  };
  EXPECT_EQ(slurp(tmp("p1.json")), slurp(tmp("p2.json")));
  std::map<std::string, int> n;
  for (const auto& c : a->compositions) {
    ++n[c.scenario];
    EXPECT_EQ(c.segments.size(), 32u);
    for (const auto& s : c.segments) {
      EXPECT_GE(s.frames, 30);
      EXPECT_LE(s.frames, 200);
    }
  }
  EXPECT_EQ(n["in-distribution"], 16);
  EXPECT_EQ(n["out-of-distribution"], 16);
  EXPECT_GE(n["extrapolation"], 1);
  EXPECT_LE(n["extrapolation"], 32);
  // Scenario labels agree with the dataset's held-out combos.
  std::set<std::pair<std::string, std::string>> held;
  for (const auto& c : ds->clips()) {
    if (c.held_out_combo) held.insert({c.content, c.style});
  }
  for (const auto& c : a->compositions) {
    if (c.scenario == "extrapolation") continue;
    for (const auto& s : c.segments) {
      EXPECT_EQ(held.count({s.content, s.style}) > 0, c.scenario == "out-of-distribution")
          << s.content << "/" << s.style;
    }
  }
  const fs::path committed = fs::path(ANIM_SOURCE_DIR) / "config/eval/protocol_v1.json";
  if (fs::exists(committed)) {
    EXPECT_EQ(slurp(tmp("p1.json")), slurp(committed)) << "protocol_v1.json is stale";
  }
}

}  // namespace
