#include "runtime/labels/phrases.hpp"

#include <algorithm>
#include <cctype>

#include "runtime/core/strings.hpp"

namespace anim::data {
namespace {

std::string join(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (std::string_view p : parts) {
    if (p.empty()) continue;
    if (!out.empty()) out += ' ';
    out += p;
  }
  return out;
}

}  // namespace

const std::vector<ActionWord>& known_actions() {
  // Canonical names are what a user would type; raw_labels are the Bandai file-name labels of both
  // archives (dataset-1 and dataset-2 "walk"/"run" are the same action).
  static const std::vector<ActionWord> kActions = {
      {"walk",
       "walk",
       "walks",
       "walking",
       "forward",
       {"walk forward", "walking", "stroll", "go forward"},
       {"walk"}},
      {"run", "run", "runs", "running", "forward", {"jog", "running", "run forward"}, {"run"}},
      {"dash",
       "dash",
       "dashes",
       "dashing",
       "forward",
       {"sprint", "dashing", "run fast", "sprinting"},
       {"dash"}},
      {"walk backward",
       "walk",
       "walks",
       "walking",
       "backward",
       {"walk backwards", "walk back", "back up", "step back"},
       {"walk-back"}},
      {"walk left",
       "walk",
       "walks",
       "walking",
       "to the left",
       {"sidestep left", "step left", "walk to the left"},
       {"walk-left"}},
      {"walk right",
       "walk",
       "walks",
       "walking",
       "to the right",
       {"sidestep right", "step right", "walk to the right"},
       {"walk-right"}},
      {"turn left",
       "turn",
       "turns",
       "turning",
       "left while walking",
       {"walk and turn left", "turn to the left", "walk turn left"},
       {"walk-turn-left"}},
      {"turn right",
       "turn",
       "turns",
       "turning",
       "right while walking",
       {"walk and turn right", "turn to the right", "walk turn right"},
       {"walk-turn-right"}},
      {"bow", "bow", "bows", "bowing", "", {"take a bow", "bowing"}, {"bow"}},
      {"say bye",
       "say",
       "says",
       "saying",
       "bye with one hand",
       {"bye", "goodbye", "say goodbye", "wave goodbye"},
       {"bye"}},
      {"say bye bye",
       "say",
       "says",
       "saying",
       "bye bye with both hands",
       {"bye bye", "byebye", "wave bye bye"},
       {"byebye"}},
      {"guide",
       "guide",
       "guides",
       "guiding",
       "someone the way",
       {"show the way", "point the way", "guiding"},
       {"guide"}},
      {"respond",
       "respond",
       "responds",
       "responding",
       "to someone",
       {"answer", "reply", "responding"},
       {"respond"}},
      {"call",
       "call",
       "calls",
       "calling",
       "someone over",
       {"beckon", "call someone", "calling"},
       {"call"}},
      {"punch", "punch", "punches", "punching", "", {"hit", "jab", "punching"}, {"punch"}},
      {"kick", "kick", "kicks", "kicking", "", {"kicking"}, {"kick"}},
      {"slash",
       "slash",
       "slashes",
       "slashing",
       "with a sword",
       {"swing a sword", "sword slash", "slashing"},
       {"slash"}},
      {"dance",
       "dance",
       "dances",
       "dancing",
       "",
       {"dancing", "short dance"},
       {"dance-short", "dance-long"}},
      {"wave both hands",
       "wave",
       "waves",
       "waving",
       "both hands",
       {"wave with both hands", "wave both arms"},
       {"wave-both-hands"}},
      {"wave left hand",
       "wave",
       "waves",
       "waving",
       "their left hand",
       {"wave with the left hand", "wave the left hand", "wave left arm"},
       {"wave-left-hand"}},
      {"wave right hand",
       "wave",
       "waves",
       "waving",
       "their right hand",
       {"wave with the right hand", "wave the right hand", "wave right arm", "wave"},
       {"wave-right-hand"}},
      {"raise both hands",
       "raise",
       "raises",
       "raising",
       "both hands",
       {"raise both arms", "hands up", "put both hands up", "raise up both hands"},
       {"raise-up-both-hands"}},
      {"raise left hand",
       "raise",
       "raises",
       "raising",
       "their left hand",
       {"raise the left hand", "raise left arm", "left hand up", "raise up left hand"},
       {"raise-up-left-hand"}},
      {"raise right hand",
       "raise",
       "raises",
       "raising",
       "their right hand",
       {"raise the right hand", "raise right arm", "right hand up", "raise up right hand",
        "raise hand"},
       {"raise-up-right-hand"}},
  };
  return kActions;
}

const std::vector<StyleWord>& known_styles() {
  // Dataset-1 and dataset-2 name some styles differently; synonyms are merged so one style has
  // one name ("old" == "elderly", "tired" == "exhausted", "masculinity" == "masculine").
  static const std::vector<StyleWord> kStyles = {
      {"normal", "", "a person", {"neutral", "normally", "regular"}, {"normal"}},
      {"happy", "happily", "a happy person", {"joyful", "cheerful", "joyfully"}, {"happy"}},
      {"sad", "sadly", "a sad person", {"unhappy", "sorrowful"}, {"sad"}},
      {"angry", "angrily", "an angry person", {"furious", "mad"}, {"angry"}},
      {"proud", "proudly", "a proud person", {"confident", "confidently"}, {"proud"}},
      {"not confident",
       "timidly",
       "an unconfident person",
       {"unconfident", "timid", "shy", "shyly", "insecure"},
       {"not-confident"}},
      {"masculine",
       "in a masculine way",
       "a masculine person",
       {"manly", "masculinity"},
       {"masculinity", "masculine"}},
      {"feminine", "in a feminine way", "a feminine person", {"girly", "femininely"}, {"feminine"}},
      {"childish", "childishly", "a child", {"like a child", "childlike", "kid"}, {"childish"}},
      {"elderly",
       "like an old person",
       "an elderly person",
       {"old", "old man", "old woman", "aged", "senior"},
       {"old", "elderly"}},
      {"exhausted",
       "wearily",
       "an exhausted person",
       {"tired", "weary", "tiredly", "exhaustedly"},
       {"tired", "exhausted"}},
      {"active",
       "energetically",
       "an energetic person",
       {"energetic", "lively", "actively", "vigorously"},
       {"active"}},
      {"musical",
       "like in a musical",
       "a musical performer",
       {"theatrical", "theatrically", "musically"},
       {"musical"}},
      {"giant", "like a giant", "a giant", {"huge", "heavy", "heavily"}, {"giant"}},
      {"chimpira",
       "like a thug",
       "a thug",
       {"thug", "thuggish", "delinquent", "gangster"},
       {"chimpira"}},
      {"youthful", "youthfully", "a young person", {"young", "youth", "juvenile"}, {"youthful"}},
  };
  return kStyles;
}

const ActionWord* find_action(std::string_view name) {
  for (const auto& a : known_actions()) {
    if (a.name == name) return &a;
  }
  return nullptr;
}

const StyleWord* find_style(std::string_view name) {
  for (const auto& s : known_styles()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

std::string canonical_content(std::string_view raw_label) {
  const std::string l = lower(raw_label);
  for (const auto& a : known_actions()) {
    if (std::find(a.raw_labels.begin(), a.raw_labels.end(), l) != a.raw_labels.end()) return a.name;
  }
  return "";
}

std::string canonical_style(std::string_view raw_label) {
  const std::string l = lower(raw_label);
  for (const auto& s : known_styles()) {
    if (std::find(s.raw_labels.begin(), s.raw_labels.end(), l) != s.raw_labels.end()) return s.name;
  }
  return "";
}

std::vector<std::string> phrases_for(std::string_view content, std::string_view style) {
  const ActionWord* a = find_action(content);
  const StyleWord* s = find_style(style);
  if (a == nullptr) {
    std::string p(content);
    if (!style.empty() && style != "normal") p += " " + std::string(style);
    return {p};
  }
  std::vector<std::string> out;
  out.push_back(a->name);                                          // "walk"
  out.push_back(join({"a person", a->verb_s, a->object}));         // "a person walks forward"
  out.push_back(join({"the person is", a->verb_ing, a->object}));  // "the person is walking..."
  if (s != nullptr && s->name != "normal") {
    out.push_back(join({a->name, s->adverb}));                 // "walk happily"
    out.push_back(join({s->person, a->verb_s, a->object}));    // "a happy person walks ..."
    out.push_back(join({a->verb_ing, a->object, s->adverb}));  // "walking forward happily"
    out.push_back(join({"a person", a->verb_s, a->object, s->adverb}));
  } else if (s != nullptr) {
    out.push_back(join({a->verb_ing, a->object}));  // "walking forward"
  }
  // Drop accidental duplicates (e.g. actions without an object) but keep the order.
  std::vector<std::string> unique;
  for (auto& p : out) {
    if (std::find(unique.begin(), unique.end(), p) == unique.end()) unique.push_back(p);
  }
  return unique;
}

namespace {

// Whole-word containment: `needle` occurs in `hay` bounded by non-letters.
size_t find_words(const std::string& hay, const std::string& needle) {
  if (needle.empty()) return std::string::npos;
  size_t pos = 0;
  while ((pos = hay.find(needle, pos)) != std::string::npos) {
    const bool left = pos == 0 || !std::isalpha(static_cast<unsigned char>(hay[pos - 1]));
    const size_t end = pos + needle.size();
    const bool right = end >= hay.size() || !std::isalpha(static_cast<unsigned char>(hay[end]));
    if (left && right) return pos;
    ++pos;
  }
  return std::string::npos;
}

}  // namespace

std::optional<PhraseMatch> match_phrase(std::string_view text) {
  std::string t = lower(text);
  for (char& c : t) {
    if (c == '-' || c == '_') c = ' ';
  }
  // Every phrase the generator produces maps back to its labels, so try those first (longest
  // first), then the names and synonyms.
  size_t best_len = 0;
  PhraseMatch best;
  for (const auto& a : known_actions()) {
    std::vector<std::string> cands = a.synonyms;
    cands.push_back(a.name);
    cands.push_back(join({a.verb, a.object}));
    cands.push_back(join({a.verb_s, a.object}));
    cands.push_back(join({a.verb_ing, a.object}));
    for (const auto& c : cands) {
      if (c.size() > best_len && find_words(t, c) != std::string::npos) {
        best_len = c.size();
        best.content = a.name;
      }
    }
  }
  if (best_len == 0) return std::nullopt;
  best.style = "normal";
  size_t best_style = 0;
  for (const auto& s : known_styles()) {
    std::vector<std::string> cands = s.synonyms;
    cands.push_back(s.name);
    if (!s.adverb.empty()) cands.push_back(s.adverb);
    if (s.name != "normal") cands.push_back(s.person);
    for (const auto& c : cands) {
      if (c.size() > best_style && find_words(t, c) != std::string::npos) {
        best_style = c.size();
        best.style = s.name;
      }
    }
  }
  return best;
}

}  // namespace anim::data
