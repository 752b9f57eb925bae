#include "runtime/text/stem.hpp"

#include <array>
#include <cctype>
#include <utility>

namespace anim::text {

std::vector<std::string> split_words(std::string_view text) {
  std::vector<std::string> out;
  std::string cur;
  for (char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (std::isalnum(c) != 0 && c < 128) {
      cur.push_back(static_cast<char>(std::tolower(c)));
    } else if (!cur.empty()) {
      out.push_back(std::move(cur));
      cur.clear();
    }
  }
  if (!cur.empty()) out.push_back(std::move(cur));
  return out;
}

namespace {

bool ends_with(const std::string& s, std::string_view suf) {
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

bool is_vowel(char c) { return c == 'a' || c == 'e' || c == 'i' || c == 'o' || c == 'u'; }

// Forms no suffix rule reaches; mapped to the form the rules produce for the base word.
constexpr std::array<std::pair<std::string_view, std::string_view>, 14> kIrregular{{
    {"ran", "run"},
    {"went", "go"},
    {"feet", "foot"},
    {"men", "man"},
    {"women", "woman"},
    {"children", "child"},
    {"people", "person"},
    {"strode", "stride"},
    {"threw", "throw"},
    {"fought", "fight"},
    {"swung", "swing"},
    {"danced", "dance"},
    {"bye", "bye"},
    {"goodbye", "goodbye"},
}};

}  // namespace

std::string stem(std::string_view word_in) {
  std::string w(word_in);
  for (const auto& [from, to] : kIrregular) {
    if (w == from) {
      w = std::string(to);
      break;
    }
  }
  // Keep at least three letters so short words ("is", "bow") survive unchanged.
  auto strip = [&w](std::string_view suf, std::string_view repl = {}) {
    if (ends_with(w, suf) && w.size() - suf.size() + repl.size() >= 3) {
      w = w.substr(0, w.size() - suf.size()) + std::string(repl);
      return true;
    }
    return false;
  };
  if (!strip("ily", "y")) strip("ly");
  if (!strip("ies", "y") && !strip("ied", "y")) {
    if (!strip("ing") && !strip("ed")) {
      if (!ends_with(w, "ss")) strip("s");
    }
  }
  strip("e");
  // "running" -> "runn" -> "run"; "stopped" -> "stopp" -> "stop"; but keep "ll"/"ss" ("call").
  const size_t n = w.size();
  if (n >= 4 && w[n - 1] == w[n - 2] && !is_vowel(w[n - 1]) && w[n - 1] != 'l' && w[n - 1] != 's' &&
      w[n - 1] != 'z') {
    w.pop_back();
  }
  return w;
}

}  // namespace anim::text
