#pragma once
// The vocabulary of the phrase generator (runtime/labels/phrases.hpp): every word of every caption
// it can produce, its actions (verb + distinguishing words) and styles, and its synonyms as
// triggers. Training builds the vocabulary here and stores it in the bundle.
#include "runtime/text/vocabulary.hpp"

namespace anim::text {

Result<Vocabulary> vocabulary_from_phrases();

}  // namespace anim::text
