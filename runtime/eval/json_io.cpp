#include "runtime/eval/json_io.hpp"

#include <fstream>
#include <sstream>

namespace anim::eval {

namespace {
// nlohmann reports a byte offset; users fix files by line, so translate it.
std::string place(const std::string& text, size_t byte) {
  int line = 1, col = 1;
  for (size_t k = 0; k + 1 < byte && k < text.size(); ++k) {
    if (text[k] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return std::to_string(line) + ":" + std::to_string(col);
}
}  // namespace

namespace {
struct TooDeep {};
constexpr int kMaxDepth = 64;  // our files are shallow; deeper input is malformed or hostile
}  // namespace

Result<Json> parse_json(const std::string& text, const std::string& source) {
  try {
    return Json::parse(text, [](int depth, Json::parse_event_t, Json&) {
      if (depth > kMaxDepth) throw TooDeep{};
      return true;
    });
  } catch (const TooDeep&) {
    return error(Errc::kParseError, source + ": nesting deeper than " + std::to_string(kMaxDepth));
  } catch (const nlohmann::json::parse_error& e) {
    return error(Errc::kParseError, source + ":" + place(text, e.byte) + ": " + e.what());
  } catch (const nlohmann::json::exception& e) {
    return error(Errc::kParseError, source + ": " + e.what());
  }
}

Result<Json> read_json_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return error(Errc::kNotFound, path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_json(ss.str(), path);
}

Status write_json_file(const std::string& path, const Json& v) {
  std::string text;
  try {
    // replace: invalid UTF-8 in a string must not abort a report write.
    text = v.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (const nlohmann::json::exception& e) {
    return error(Errc::kInternal, path + ": " + e.what());
  }
  std::ofstream out(path, std::ios::binary);
  if (!out) return error(Errc::kIoError, path + ": cannot write");
  out << text << "\n";
  out.close();  // a small report sits in the buffer until here, where a full disk shows
  if (!out) return error(Errc::kIoError, path + ": write failed");
  return Status::ok();
}

const Json* find(const Json& v, const std::string& key) {
  if (!v.is_object()) return nullptr;
  auto it = v.find(key);
  return it == v.end() ? nullptr : &*it;
}

}  // namespace anim::eval
