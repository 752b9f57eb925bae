// Label vocabulary and phrase generator coverage.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "runtime/labels/phrases.hpp"

using namespace anim::data;

namespace {
// Every label that occurs in the two Bandai archives' file names (cfg/*_label.txt).
const std::vector<std::string> kRawContents = {"walk",
                                               "run",
                                               "dash",
                                               "walk-back",
                                               "walk-left",
                                               "walk-right",
                                               "bow",
                                               "bye",
                                               "guide",
                                               "byebye",
                                               "respond",
                                               "call",
                                               "punch",
                                               "kick",
                                               "slash",
                                               "dance-long",
                                               "dance-short",
                                               "walk-turn-left",
                                               "walk-turn-right",
                                               "wave-both-hands",
                                               "wave-left-hand",
                                               "wave-right-hand",
                                               "raise-up-both-hands",
                                               "raise-up-left-hand",
                                               "raise-up-right-hand"};
const std::vector<std::string> kRawStyles = {
    "normal",   "happy",    "sad",       "angry",     "proud",   "not-confident", "masculinity",
    "feminine", "childish", "old",       "tired",     "active",  "musical",       "giant",
    "chimpira", "elderly",  "exhausted", "masculine", "youthful"};
}  // namespace

TEST(Phrases, EveryRawLabelHasACanonicalName) {
  for (const auto& c : kRawContents) EXPECT_FALSE(canonical_content(c).empty()) << c;
  for (const auto& s : kRawStyles) EXPECT_FALSE(canonical_style(s).empty()) << s;
  EXPECT_EQ(canonical_content("walk-turn-left"), "turn left");
  EXPECT_EQ(canonical_content("raise-up-both-hands"), "raise both hands");
  EXPECT_EQ(canonical_style("old"), "elderly");
  EXPECT_EQ(canonical_style("elderly"), "elderly");
  EXPECT_EQ(canonical_style("masculinity"), "masculine");
  EXPECT_TRUE(canonical_content("moonwalk").empty());
}

TEST(Phrases, VocabularyNamesAreUnique) {
  std::set<std::string> a, s;
  for (const auto& x : known_actions()) EXPECT_TRUE(a.insert(x.name).second) << x.name;
  for (const auto& x : known_styles()) EXPECT_TRUE(s.insert(x.name).second) << x.name;
  EXPECT_NE(find_action("wave right hand"), nullptr);
  EXPECT_EQ(find_action("fly"), nullptr);
}

TEST(Phrases, ExamplesFromTheIssue) {
  auto walk = phrases_for("walk", "normal");
  EXPECT_NE(std::find(walk.begin(), walk.end(), "walk"), walk.end());
  EXPECT_NE(std::find(walk.begin(), walk.end(), "a person walks forward"), walk.end());
  auto happy = phrases_for("walk", "happy");
  EXPECT_NE(std::find(happy.begin(), happy.end(), "walk happily"), happy.end());
  auto wave = phrases_for("wave right hand", "elderly");
  EXPECT_NE(std::find(wave.begin(), wave.end(), "an elderly person waves their right hand"),
            wave.end());
}

TEST(Phrases, DeterministicSeveralPerLabelAndNoDuplicates) {
  for (const auto& a : known_actions()) {
    for (const auto& s : known_styles()) {
      const auto p1 = phrases_for(a.name, s.name), p2 = phrases_for(a.name, s.name);
      EXPECT_EQ(p1, p2);
      EXPECT_GE(p1.size(), s.name == "normal" ? 3u : 6u) << a.name << "/" << s.name;
      EXPECT_EQ(std::set<std::string>(p1.begin(), p1.end()).size(), p1.size());
      for (const auto& p : p1) {
        EXPECT_EQ(p.find("  "), std::string::npos) << p;
        EXPECT_FALSE(p.empty());
      }
    }
  }
}

TEST(Phrases, EveryGeneratedPhraseParsesBackToItsLabels) {
  // The runtime's text parser and the captions must speak the same language.
  for (const auto& a : known_actions()) {
    for (const auto& s : known_styles()) {
      for (const auto& p : phrases_for(a.name, s.name)) {
        auto m = match_phrase(p);
        ASSERT_TRUE(m.has_value()) << p;
        EXPECT_EQ(m->content, a.name) << p;
        // The bare action name carries no style; all other phrases of a styled clip do.
        if (p != a.name && p.rfind("a person", 0) != 0 && p.rfind("the person", 0) != 0) {
          EXPECT_EQ(m->style, s.name) << p;
        }
      }
    }
  }
}

TEST(Phrases, FreeTextMatching) {
  auto m = match_phrase("Please make an old man wave with the right hand");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->content, "wave right hand");
  EXPECT_EQ(m->style, "elderly");
  m = match_phrase("walk_turn_left tiredly?");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->content, "turn left");
  m = match_phrase("sprint");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->content, "dash");
  EXPECT_EQ(m->style, "normal");
  EXPECT_FALSE(match_phrase("qwerty").has_value());
  EXPECT_FALSE(match_phrase("").has_value());
}
