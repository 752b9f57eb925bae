#include "runtime/eval/cli_util.hpp"

#include <toml++/toml.h>

#include <charconv>
#include <sstream>

namespace anim::eval {

std::vector<std::string> split(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

Result<std::vector<int64_t>> parse_int_list(const std::string& text, const std::string& what) {
  std::vector<int64_t> out;
  if (text.empty()) return out;
  for (const auto& item : split(text, ',')) {
    int64_t v = 0;
    const char* b = item.data();
    const char* e = item.data() + item.size();
    auto [p, ec] = std::from_chars(b, e, v);
    if (ec != std::errc{} || p != e) {
      return error(Errc::kParseError,
                   what + ": '" + item + "' is not an integer (in '" + text + "')");
    }
    out.push_back(v);
  }
  return out;
}

Result<double> load_own_j_avg(const std::string& constants_toml) {
  toml::table tbl;
  try {
    tbl = toml::parse_file(constants_toml);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << constants_toml << ":" << e.source().begin.line << ": " << e.description();
    return error(Errc::kParseError, os.str());
  }
  auto v = tbl["jerk"]["j_avg_m_per_frame3"].value<double>();
  if (!v)
    return error(Errc::kNotFound,
                 constants_toml + ": key [jerk] j_avg_m_per_frame3 missing or not a number");
  return *v;
}

}  // namespace anim::eval
