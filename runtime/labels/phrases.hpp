#pragma once
// The one place that turns (content, style) labels into text and back. The dataset builder uses
// phrases_for() to caption every clip; the runtime's text parser and the text encoder use the
// vocabulary below (and match_phrase) so training and runtime speak the same language.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace anim::data {

struct ActionWord {
  std::string name;      // canonical, user-facing: "wave right hand", "walk", "turn left"
  std::string verb;      // "wave"
  std::string verb_s;    // "waves"
  std::string verb_ing;  // "waving"
  std::string object;    // "their right hand", "forward", "" ...
  std::vector<std::string> synonyms;    // extra lowercase phrases that mean this action
  std::vector<std::string> raw_labels;  // Bandai labels mapped here ("wave-right-hand")
};

struct StyleWord {
  std::string name;    // canonical: "normal", "happy", "elderly", ...
  std::string adverb;  // "happily" ("" for normal)
  std::string person;  // "a happy person", "an elderly person" ("a person" for normal)
  std::vector<std::string> synonyms;
  std::vector<std::string> raw_labels;  // Bandai labels mapped here ("old", "elderly")
};

const std::vector<ActionWord>& known_actions();
const std::vector<StyleWord>& known_styles();
const ActionWord* find_action(std::string_view name);  // canonical name; null if unknown
const StyleWord* find_style(std::string_view name);

// Raw Bandai label ("walk-turn-left", "old") -> canonical name ("turn left", "elderly"); "" if
// the label is unknown.
std::string canonical_content(std::string_view raw_label);
std::string canonical_style(std::string_view raw_label);

// Deterministic captions for a clip, most specific last. Always contains the bare action name
// (e.g. "walk") and "a person <verb_s> <object>"; for a non-normal style also e.g.
// "walk happily", "a happy person walks forward", "walking forward happily". Unknown labels give
// a single phrase made of the words themselves.
std::vector<std::string> phrases_for(std::string_view content, std::string_view style);

// Best-effort parse of free text into known labels (lowercased, longest synonym wins).
struct PhraseMatch {
  std::string content;  // canonical action name
  std::string style;    // canonical style, "normal" if none mentioned
};
std::optional<PhraseMatch> match_phrase(std::string_view text);

}  // namespace anim::data
