#pragma once
// Small string helpers shared by the parsers and configs (one copy each).
#include <cctype>
#include <string>
#include <string_view>

namespace anim {

// ASCII lower case (bytes outside A-Z are kept).
inline std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// `s` without leading and trailing blanks (space, tab, CR, LF); empty if it is all blanks.
inline std::string trim(std::string_view s) {
  constexpr std::string_view kBlanks = " \t\r\n";
  const auto b = s.find_first_not_of(kBlanks);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(kBlanks);
  return std::string(s.substr(b, e - b + 1));
}

// The first line of `s` (LibTorch and Gloo errors append a multi-line backtrace).
inline std::string first_line(std::string_view s) { return std::string(s.substr(0, s.find('\n'))); }

}  // namespace anim
