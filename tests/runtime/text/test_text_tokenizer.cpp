#include <gtest/gtest.h>

#include <filesystem>

#include "runtime/text/stem.hpp"
#include "runtime/text/understanding.hpp"
#include "tests/runtime/text/test_vocab_fixture.hpp"

namespace anim::text {
namespace {

TEST(Stem, InflectionsAgree) {
  EXPECT_EQ(stem("waves"), stem("wave"));
  EXPECT_EQ(stem("waving"), stem("wave"));
  EXPECT_EQ(stem("waved"), stem("wave"));
  EXPECT_EQ(stem("walked"), stem("walk"));
  EXPECT_EQ(stem("walking"), stem("walks"));
  EXPECT_EQ(stem("running"), stem("run"));
  EXPECT_EQ(stem("ran"), stem("run"));
  EXPECT_EQ(stem("punches"), stem("punch"));
  EXPECT_EQ(stem("happily"), stem("happy"));
  EXPECT_EQ(stem("hands"), stem("hand"));
  EXPECT_EQ(stem("raising"), stem("raises"));
  EXPECT_EQ(stem("dancing"), stem("dance"));
  EXPECT_NE(stem("walk"), stem("wave"));
  EXPECT_NE(stem("left"), stem("right"));
  EXPECT_EQ(stem("call"), "call");  // double l is kept
  EXPECT_EQ(stem("bow"), "bow");
}

TEST(Stem, SplitWordsLowercasesAndSplitsPunctuation) {
  auto w = split_words("Wave-Right hand, please!!  NOW");
  ASSERT_EQ(w.size(), 5u);
  EXPECT_EQ(w[0], "wave");
  EXPECT_EQ(w[1], "right");
  EXPECT_EQ(w[4], "now");
  EXPECT_TRUE(split_words("  ,;  ").empty());
}

TEST(Understand, ParaphraseWithUnknownWords) {
  const auto v = testing::small_vocabulary();
  auto u = understand(v, "Could you wave with your right hand?");
  EXPECT_TRUE(u.accepted) << u.error;
  EXPECT_EQ(u.action, "wave");
  EXPECT_EQ(u.action_label, "wave right hand");
  EXPECT_EQ(u.unknown_words, (std::vector<std::string>{"could", "you", "with", "your"}));
  EXPECT_EQ(u.tokens.size(), 3u);
  EXPECT_NE(u.summary().find("unknown words ignored: could, you, with, your"), std::string::npos);
}

TEST(Understand, InflectedFormsGiveSameTokens) {
  const auto v = testing::small_vocabulary();
  EXPECT_EQ(understand(v, "waves left hand").tokens, understand(v, "waving left hands").tokens);
  EXPECT_EQ(understand(v, "walked").tokens, understand(v, "walk").tokens);
  EXPECT_EQ(understand(v, "waving left hands").action_label, "wave left hand");
}

TEST(Understand, PicksMostSpecificAction) {
  const auto v = testing::small_vocabulary();
  EXPECT_EQ(understand(v, "walk").action_label, "walk");
  EXPECT_EQ(understand(v, "turn left while walking").action_label, "turn left");
  EXPECT_EQ(understand(v, "wave both hands").action_label, "wave both hands");
  EXPECT_EQ(understand(v, "raise your right hand").action_label, "raise right hand");
}

TEST(Understand, SynonymTriggersAndStyle) {
  const auto v = testing::small_vocabulary();
  auto u = understand(v, "an old man strolls");
  EXPECT_TRUE(u.accepted);
  EXPECT_EQ(u.action_label, "walk");
  EXPECT_EQ(u.style, "elderly");
  EXPECT_EQ(u.unknown_words, (std::vector<std::string>{"man"}));
  auto g = understand(v, "say goodbye");
  EXPECT_EQ(g.action_label, "wave right hand");
  EXPECT_EQ(g.tokens, understand(v, "wave right hand").tokens);
  EXPECT_EQ(understand(v, "walk happily").style, "happy");
  EXPECT_EQ(understand(v, "walk").style, "");
  // Abbreviation: bare "wave" means the right hand, but never overrides an explicit side.
  EXPECT_EQ(understand(v, "wave").action_label, "wave right hand");
  EXPECT_EQ(understand(v, "please wave").tokens, understand(v, "wave right hand").tokens);
  EXPECT_EQ(understand(v, "wave left hand").action_label, "wave left hand");
  EXPECT_EQ(understand(v, "wave left hand").tokens.size(), 3u);
}

TEST(Understand, NoActionIsRejectedWithKnownActions) {
  const auto v = testing::small_vocabulary();
  auto u = understand(v, "do a backflip");
  EXPECT_FALSE(u.accepted);
  EXPECT_EQ(u.unknown_words, (std::vector<std::string>{"do", "backflip"}));  // "a" is known
  EXPECT_NE(u.error.find("known actions: walk, turn, wave, raise, bow, run"), std::string::npos)
      << u.error;
  EXPECT_FALSE(understand(v, "").accepted);
  EXPECT_FALSE(understand(v, "happily to the left").accepted);
}

// The file stays in the stream buffer until close; /dev/full fails every write with ENOSPC.
TEST(Vocabulary, SaveReportsAFullDisk) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  const auto st = testing::small_vocabulary().save("/dev/full");
  EXPECT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("/dev/full"), std::string::npos) << st.message();
}

TEST(Vocabulary, SerializeRoundTrip) {
  const auto v = testing::small_vocabulary();
  auto back = Vocabulary::parse("mem", v.serialize());
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back->tokens(), v.tokens());
  EXPECT_EQ(back->serialize(), v.serialize());
  for (const char* t : {"could you wave with your right hand", "an old man strolls", "bow"}) {
    auto a = understand(v, t), b = understand(*back, t);
    EXPECT_EQ(a.token_ids, b.token_ids) << t;
    EXPECT_EQ(a.action_label, b.action_label) << t;
    EXPECT_EQ(a.style, b.style) << t;
  }
}

TEST(Vocabulary, ParseErrorsNameTheLine) {
  auto r = Vocabulary::parse("v.txt", "# anim text vocabulary v1\ntoken walk\nsyn stroll run\n");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("v.txt:3"), std::string::npos) << r.message();
  auto r2 = Vocabulary::parse("v.txt", "token walk\n");
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.message().find("header"), std::string::npos);
  auto r3 = Vocabulary::parse("v.txt", "# anim text vocabulary v1\nfoo bar\n");
  ASSERT_FALSE(r3.ok());
  EXPECT_NE(r3.message().find("v.txt:2: unknown record 'foo'"), std::string::npos);
  EXPECT_FALSE(Vocabulary::load("/nonexistent/vocab.txt").ok());
}

}  // namespace
}  // namespace anim::text
