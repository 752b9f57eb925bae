#pragma once
// What the text encoder made of a command: which words it knows, which it ignored, and the
// action / style it recognised. Commands without an action word are rejected with the list of
// actions the model knows, so a user learns the vocabulary from the error itself.
#include <string>
#include <vector>

#include "runtime/text/vocabulary.hpp"

namespace anim::text {

struct Understanding {
  std::string text;
  std::vector<std::string> tokens;         // canonical tokens fed to the encoder, in order
  std::vector<int64_t> token_ids;          // ids of `tokens`
  std::vector<std::string> known_words;    // words of the text that were recognised
  std::vector<std::string> unknown_words;  // words ignored by the encoder
  std::string action;                      // recognised action word, e.g. "wave" ("" = none)
  std::string action_label;                // best matching concept, e.g. "wave-right-hand"
  std::string style;                       // recognised style label ("" = none)
  std::vector<std::string> known_actions;  // filled when rejected
  bool accepted = false;
  std::string error;  // why it was rejected

  // One-line human readable summary, e.g. for CLI output and daemon replies.
  std::string summary() const;
};

Understanding understand(const Vocabulary& vocab, const std::string& text);

}  // namespace anim::text
