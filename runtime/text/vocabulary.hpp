#pragma once
// The words the text encoder knows: canonical tokens (stems), synonyms folded onto them, and the
// action / style concepts used to explain what a command was understood as. Built from the
// phrase generator (runtime/labels/phrases.hpp, see from_phrases.hpp) at training time and stored
// in the model bundle, so token ids stay stable for a trained model.
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::text {

// An action such as "wave-right-hand": the verb every phrase of it contains, plus modifiers
// that tell it apart from its siblings ("right", "hand").
struct ActionConcept {
  std::string label;
  std::string verb;                       // canonical token
  std::vector<std::string> modifiers;     // canonical tokens (may repeat: "say bye bye")
  std::vector<std::string> object_words;  // canonical tokens of the phrase object, tie-breaker
};

struct StyleConcept {
  std::string label;
  std::vector<std::string> words;  // canonical tokens of the name; all present = the style
};

// A synonym phrase ("stroll", "say goodbye") standing for a concept: where its stems occur in a
// text they are replaced by the concept's own tokens, so the encoder sees the words it was
// trained on.
// An "abbreviation" (all its words are in the replacement, e.g. "wave" -> "wave right hand") is
// only applied when the text is ambiguous or names no action without it.
struct Trigger {
  std::vector<std::string> stems;        // stems of the synonym phrase, in order
  std::vector<std::string> replacement;  // canonical tokens
  bool abbreviation() const;
};

class Vocabulary {
 public:
  static constexpr int64_t kEmptyId = 0;  // used when a text has no known word at all

  // Token id (>= 1) of a word as written by a user, after stemming and synonyms; -1 if unknown.
  int64_t id_of_word(std::string_view word) const;
  int64_t id_of_token(const std::string& canonical_token) const;  // -1 if not a token
  // Canonical token for a word, or "" if unknown.
  std::string canonical(std::string_view word) const;
  const std::vector<std::string>& tokens() const { return tokens_; }
  int64_t size() const { return static_cast<int64_t>(tokens_.size()) + 1; }  // + empty id
  const std::vector<ActionConcept>& actions() const { return actions_; }
  const std::vector<StyleConcept>& styles() const { return styles_; }
  // Distinct action verbs as plain words, for "known actions: ..." messages.
  std::vector<std::string> action_words() const;

  // Building. Words are stemmed here; add_synonym maps a surface word onto a known word.
  void add_words_of(std::string_view phrase);
  void add_synonym(std::string_view word, std::string_view means);
  Status add_action(std::string_view label, std::string_view verb,
                    const std::vector<std::string>& modifiers,
                    const std::vector<std::string>& object_words = {});
  Status add_style(std::string_view label, const std::vector<std::string>& words);
  // Synonym phrase -> the words it means (which must be known, e.g. an action's name).
  Status add_trigger(std::string_view phrase, std::string_view means);
  const std::vector<Trigger>& triggers() const { return triggers_; }

  // Line-based text format ("token", "syn", "trigger", "action", "style", "display" records; labels
  // store spaces as '_').
  std::string serialize() const;
  static Result<Vocabulary> parse(const std::string& path_for_messages, const std::string& text);
  Status save(const std::string& path) const;
  static Result<Vocabulary> load(const std::string& path);

 private:
  std::string add_token(const std::string& stem_form);
  std::vector<std::string> tokens_;
  std::map<std::string, int64_t> index_;         // canonical token -> id
  std::map<std::string, std::string> synonyms_;  // stem -> canonical token
  std::map<std::string, std::string> display_;   // canonical token -> a readable word
  std::vector<ActionConcept> actions_;
  std::vector<StyleConcept> styles_;
  std::vector<Trigger> triggers_;  // longest first
};

}  // namespace anim::text
