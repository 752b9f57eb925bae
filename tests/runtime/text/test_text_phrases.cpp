// The real phrase vocabulary (runtime/labels/phrases.hpp): every generated caption is understood
// as its own action and style, and paraphrases that appear in no template are too.
#include <gtest/gtest.h>

#include "runtime/labels/phrases.hpp"
#include "runtime/text/from_phrases.hpp"
#include "runtime/text/understanding.hpp"

namespace anim::text {
namespace {

const Vocabulary& vocab() {
  static const Vocabulary v = [] {
    auto r = vocabulary_from_phrases();
    EXPECT_TRUE(r.ok()) << r.message();
    return r.ok() ? *r : Vocabulary{};
  }();
  return v;
}

TEST(PhraseVocabulary, EveryCaptionIsUnderstoodAsItsLabels) {
  int checked = 0;
  for (const auto& a : data::known_actions()) {
    for (const auto& s : data::known_styles()) {
      for (const auto& p : data::phrases_for(a.name, s.name)) {
        auto u = understand(vocab(), p);
        ASSERT_TRUE(u.accepted) << p << ": " << u.error;
        EXPECT_EQ(u.action_label, a.name) << p;
        EXPECT_TRUE(u.unknown_words.empty()) << p;
        // The style is recognised whenever the caption mentions it.
        if (s.name != "normal" && p != a.name && p.find("a person") != 0 &&
            p.find("the person") != 0) {
          EXPECT_EQ(u.style, s.name) << p;
        }
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 500);
}

TEST(PhraseVocabulary, ParaphrasesNotInAnyTemplate) {
  struct Case {
    const char* text;
    const char* action;
    const char* style;
  };
  const Case cases[] = {
      {"could you wave with your right hand", "wave right hand", ""},
      {"walking forward quickly", "walk", ""},
      {"waves", "wave right hand", ""},
      {"waving", "wave right hand", ""},
      {"walked", "walk", ""},
      {"wave your left hand please", "wave left hand", ""},
      {"Raise both arms!", "raise both hands", ""},
      {"an old man strolls", "walk", "elderly"},
      {"jog happily", "run", "happy"},
      {"say goodbye", "say bye", ""},
      {"bye", "say bye", ""},
      {"bye bye", "say bye bye", ""},
      {"turn to the left", "turn left", ""},
      {"a tired person turning right", "turn right", "exhausted"},
      {"walk not confident", "walk", "not confident"},
      {"bowing politely", "bow", ""},
  };
  for (const auto& c : cases) {
    auto u = understand(vocab(), c.text);
    ASSERT_TRUE(u.accepted) << c.text << ": " << u.error;
    EXPECT_EQ(u.action_label, c.action) << c.text;
    EXPECT_EQ(u.style, c.style) << c.text;
  }
  auto q = understand(vocab(), "could you wave with your right hand");
  EXPECT_EQ(q.unknown_words, (std::vector<std::string>{"could", "you", "your"}));
  EXPECT_EQ(q.tokens, understand(vocab(), "wave with right hand").tokens);
  auto r = understand(vocab(), "do a backflip");
  ASSERT_FALSE(r.accepted);
  EXPECT_NE(r.error.find("known actions: walk, run, dash"), std::string::npos) << r.error;
}

TEST(PhraseVocabulary, SurvivesSerialization) {
  auto back = Vocabulary::parse("mem", vocab().serialize());
  ASSERT_TRUE(back.ok()) << back.message();
  for (const auto& a : data::known_actions())
    for (const auto& p : data::phrases_for(a.name, "happy"))
      EXPECT_EQ(understand(*back, p).token_ids, understand(vocab(), p).token_ids) << p;
}

}  // namespace
}  // namespace anim::text
