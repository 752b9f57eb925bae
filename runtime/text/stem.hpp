#pragma once
// Word normalisation shared by the tokenizer and the vocabulary builder. Both sides of every
// comparison go through the same functions, so the stems only need to agree with each other
// ("waves", "waving", "waved", "wave" -> "wav"), not to be linguistically pretty.
#include <string>
#include <string_view>
#include <vector>

namespace anim::text {

// Lower-case ASCII words of `text`; every non-alphanumeric character separates words
// (hyphens too, so "wave-right-hand" gives three words).
std::vector<std::string> split_words(std::string_view text);

// Light suffix stripping plus a few irregular forms (ran -> run, feet -> foot).
std::string stem(std::string_view word);

}  // namespace anim::text
