// Split assignment: determinism, stratification, held-out combinations.
#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>

#include "runtime/data/dataset.hpp"

using namespace anim::data;

namespace {

std::vector<ClipInfo> synthetic_clips() {
  std::vector<ClipInfo> clips;
  const std::vector<std::string> contents = {"walk", "run", "wave right hand", "raise left hand",
                                             "bow",  "kick"};
  const std::vector<std::string> styles = {"normal", "elderly", "feminine", "happy"};
  int id = 0;
  for (const auto& c : contents) {
    const int per = c == "kick" ? 1 : 9;  // a rare content like the real "kick"
    for (const auto& s : styles) {
      for (int k = 0; k < per; ++k) {
        ClipInfo ci;
        ci.name = "dataset-2_" + c + "_" + s + "_" + std::to_string(id++);
        ci.content = c;
        ci.style = s;
        ci.length = 100;
        clips.push_back(ci);
      }
    }
  }
  return clips;
}

}  // namespace

TEST(Splits, DeterministicAndIndependentOfOrder) {
  BuildOptions o;
  auto a = synthetic_clips();
  auto b = a;
  std::mt19937 rng(7);
  std::shuffle(b.begin(), b.end(), rng);
  assign_splits(a, o);
  assign_splits(b, o);
  std::map<std::string, std::string> sa, sb;
  for (const auto& c : a) sa[c.name] = c.split;
  for (const auto& c : b) sb[c.name] = c.split;
  EXPECT_EQ(sa, sb);
  auto c2 = synthetic_clips();
  BuildOptions other;
  other.seed = o.seed + 1;
  assign_splits(c2, other);
  int differ = 0;
  for (const auto& c : c2) differ += sa[c.name] != c.split;
  EXPECT_GT(differ, 0) << "the seed has no effect";
}

TEST(Splits, HeldOutCombosOnlyInTest) {
  BuildOptions o;
  o.held_out = {{"walk", "elderly"}, {"bow", "happy"}};
  auto clips = synthetic_clips();
  assign_splits(clips, o);
  int held = 0;
  for (const auto& c : clips) {
    const bool should =
        (c.content == "walk" && c.style == "elderly") || (c.content == "bow" && c.style == "happy");
    EXPECT_EQ(c.held_out_combo, should) << c.name;
    if (should) {
      EXPECT_EQ(c.split, "test");
      ++held;
    }
  }
  EXPECT_EQ(held, 18);
}

TEST(Splits, StratifiedByContent) {
  BuildOptions o;
  o.held_out = {{"none", "none"}};
  auto clips = synthetic_clips();
  assign_splits(clips, o);
  std::map<std::string, std::map<std::string, int>> n;
  for (const auto& c : clips) ++n[c.content][c.split];
  for (const auto& [content, s] : n) {
    if (content == "kick") {
      EXPECT_EQ(s.at("train"), 2);  // 4 clips: 1 test, 1 val, 2 train (minimum one each)
      EXPECT_EQ(s.at("val"), 1);
      EXPECT_EQ(s.at("test"), 1);
      continue;
    }
    // 36 clips: 10% -> 4 val, 4 test.
    EXPECT_EQ(s.at("val"), 4) << content;
    EXPECT_EQ(s.at("test"), 4) << content;
    EXPECT_EQ(s.at("train"), 28) << content;
  }
}

TEST(Splits, DefaultHeldOutHasAtLeastSix) {
  const auto h = default_held_out_combos();
  EXPECT_GE(h.size(), 6u);
  const std::set<std::pair<std::string, std::string>> unique(h.begin(), h.end());
  EXPECT_EQ(unique.size(), h.size());
}

TEST(Splits, SummaryMentionsEverything) {
  BuildOptions o;
  auto clips = synthetic_clips();
  assign_splits(clips, o);
  const std::string s = summarize(clips, 30);
  EXPECT_NE(s.find("clips 184"), std::string::npos) << s;
  EXPECT_NE(s.find("per content"), std::string::npos);
  EXPECT_NE(s.find("per style"), std::string::npos);
  EXPECT_NE(s.find("per split"), std::string::npos);
  EXPECT_NE(s.find("hours 0.170"), std::string::npos) << s;
}
