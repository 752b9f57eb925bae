#include "runtime/text/from_phrases.hpp"

#include <set>

#include "runtime/labels/phrases.hpp"
#include "runtime/text/stem.hpp"

namespace anim::text {

namespace {
// Words too common to tell concepts apart ("a person", "their right hand").
const std::set<std::string> kFiller = {"a",  "an",   "the", "person", "their", "to",
                                       "of", "with", "in",  "way",    "like"};

std::vector<std::string> content_words(const std::string& phrase) {
  std::vector<std::string> out;
  for (const auto& w : split_words(phrase))
    if (!kFiller.count(w)) out.push_back(w);
  return out;
}
}  // namespace

Result<Vocabulary> vocabulary_from_phrases() {
  Vocabulary v;
  const auto& actions = data::known_actions();
  const auto& styles = data::known_styles();
  for (const auto& a : actions) {
    for (const auto* p : {&a.name, &a.verb, &a.verb_s, &a.verb_ing, &a.object}) v.add_words_of(*p);
    std::vector<std::string> mods;
    const std::string verb_stem = stem(a.verb);
    for (const auto& w : split_words(a.name))
      if (stem(w) != verb_stem) mods.push_back(w);
    if (auto st = v.add_action(a.name, a.verb, mods, content_words(a.object)); !st) return st;
  }
  for (const auto& s : styles) {
    for (const auto* p : {&s.name, &s.adverb, &s.person}) v.add_words_of(*p);
    if (auto st = v.add_style(s.name, {s.name}); !st) return st;
  }
  for (const auto& a : actions)
    for (const auto& s : styles)
      for (const auto& p : data::phrases_for(a.name, s.name)) v.add_words_of(p);
  // Names first (multi-word names protect themselves), then synonyms; first definition wins.
  for (const auto& a : actions)
    if (auto st = v.add_trigger(a.name, a.name); !st) return st;
  for (const auto& s : styles)
    if (auto st = v.add_trigger(s.name, s.name); !st) return st;
  for (const auto& a : actions)
    for (const auto& syn : a.synonyms)
      if (auto st = v.add_trigger(syn, a.name); !st) return st;
  for (const auto& s : styles) {
    for (const auto& syn : s.synonyms)
      if (auto st = v.add_trigger(syn, s.name); !st) return st;
    if (!s.adverb.empty())
      if (auto st = v.add_trigger(s.adverb, s.name); !st) return st;
    if (s.name != "normal")
      if (auto st = v.add_trigger(s.person, s.name); !st) return st;
  }
  return v;
}

}  // namespace anim::text
