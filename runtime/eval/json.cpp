#include "runtime/eval/json.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace anim::eval::json {

Value& Value::set(const std::string& key, Value v) {
  for (auto& kv : o_) {
    if (kv.first == key) {
      kv.second = std::move(v);
      return kv.second;
    }
  }
  o_.emplace_back(key, std::move(v));
  return o_.back().second;
}

const Value* Value::find(const std::string& key) const {
  for (const auto& kv : o_) {
    if (kv.first == key) return &kv.second;
  }
  return nullptr;
}

namespace {
void dump_string(std::string& out, const std::string& s) {
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          out += b;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  out += '"';
}
// Short arrays of numbers stay on one line so protocol files remain readable.
bool flat(const Value& v) {
  if (!v.is_array()) return false;
  for (const auto& x : v.items()) {
    if (x.is_array() || x.is_object()) return false;
  }
  return true;
}
}  // namespace

void Value::dump_to(std::string& out, int indent, int depth) const {
  const std::string pad(static_cast<size_t>(indent * (depth + 1)), ' ');
  const std::string pad0(static_cast<size_t>(indent * depth), ' ');
  const char* nl = indent > 0 ? "\n" : "";
  switch (kind_) {
    case Kind::kNull:
      out += "null";
      break;
    case Kind::kBool:
      out += b_ ? "true" : "false";
      break;
    case Kind::kNumber: {
      if (!std::isfinite(d_)) {
        out += "null";
      } else if (d_ == std::floor(d_) && std::fabs(d_) < 1e15) {
        out += std::to_string(static_cast<long long>(d_));
      } else {
        char b[32];
        std::snprintf(b, sizeof b, "%.9g", d_);
        out += b;
      }
      break;
    }
    case Kind::kString:
      dump_string(out, s_);
      break;
    case Kind::kArray: {
      if (a_.empty()) {
        out += "[]";
        break;
      }
      if (flat(*this) || indent == 0) {
        out += '[';
        for (size_t i = 0; i < a_.size(); ++i) {
          if (i) out += ", ";
          a_[i].dump_to(out, 0, 0);
        }
        out += ']';
        break;
      }
      out += '[';
      out += nl;
      for (size_t i = 0; i < a_.size(); ++i) {
        out += pad;
        a_[i].dump_to(out, indent, depth + 1);
        if (i + 1 < a_.size()) out += ',';
        out += nl;
      }
      out += pad0 + "]";
      break;
    }
    case Kind::kObject: {
      if (o_.empty()) {
        out += "{}";
        break;
      }
      out += '{';
      out += nl;
      for (size_t i = 0; i < o_.size(); ++i) {
        out += pad;
        dump_string(out, o_[i].first);
        out += indent > 0 ? ": " : ":";
        o_[i].second.dump_to(out, indent, depth + 1);
        if (i + 1 < o_.size()) out += ',';
        out += nl;
      }
      out += pad0 + "}";
      break;
    }
  }
}

std::string Value::dump(int indent) const {
  std::string out;
  dump_to(out, indent, 0);
  return out;
}

namespace {
struct Parser {
  const std::string& t;
  const std::string& src;
  size_t i = 0;
  int depth = 0;

  Status fail(const std::string& what) const {
    int line = 1, col = 1;
    for (size_t k = 0; k < i && k < t.size(); ++k) {
      if (t[k] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    return error(Errc::kParseError,
                 src + ":" + std::to_string(line) + ":" + std::to_string(col) + ": " + what);
  }
  void ws() {
    while (i < t.size() && (t[i] == ' ' || t[i] == '\n' || t[i] == '\t' || t[i] == '\r')) ++i;
  }
  Result<Value> value() {
    ws();
    if (i >= t.size()) return fail("unexpected end of input");
    if (++depth > 64) return fail("nesting too deep");
    Result<Value> r = parse_any();
    --depth;
    return r;
  }
  Result<Value> parse_any() {
    const char c = t[i];
    if (c == '{') return obj();
    if (c == '[') return arr();
    if (c == '"') {
      auto s = str();
      if (!s) return s.status();
      return Value(*s);
    }
    if (t.compare(i, 4, "true") == 0) {
      i += 4;
      return Value(true);
    }
    if (t.compare(i, 5, "false") == 0) {
      i += 5;
      return Value(false);
    }
    if (t.compare(i, 4, "null") == 0) {
      i += 4;
      return Value();
    }
    if (c == '-' || (c >= '0' && c <= '9')) {
      size_t end = i;
      while (end < t.size() && std::string("+-0123456789.eE").find(t[end]) != std::string::npos)
        ++end;
      try {
        size_t used = 0;
        const double d = std::stod(t.substr(i, end - i), &used);
        if (used != end - i) return fail("bad number");
        i = end;
        return Value(d);
      } catch (...) {
        return fail("bad number");
      }
    }
    return fail(std::string("unexpected character '") + c + "'");
  }
  Result<std::string> str() {
    ++i;  // opening quote
    std::string s;
    while (i < t.size() && t[i] != '"') {
      if (t[i] == '\\') {
        if (++i >= t.size()) break;
        const char e = t[i];
        if (e == 'n')
          s += '\n';
        else if (e == 't')
          s += '\t';
        else if (e == 'r')
          s += '\r';
        else if (e == 'b')
          s += '\b';
        else if (e == 'f')
          s += '\f';
        else if (e == 'u') {
          if (i + 4 >= t.size()) return fail("bad \\u escape");
          const unsigned cp = static_cast<unsigned>(std::stoul(t.substr(i + 1, 4), nullptr, 16));
          i += 4;
          // Only the BMP, encoded as UTF-8; enough for our own files.
          if (cp < 0x80) {
            s += static_cast<char>(cp);
          } else if (cp < 0x800) {
            s += static_cast<char>(0xC0 | (cp >> 6));
            s += static_cast<char>(0x80 | (cp & 0x3F));
          } else {
            s += static_cast<char>(0xE0 | (cp >> 12));
            s += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
            s += static_cast<char>(0x80 | (cp & 0x3F));
          }
        } else {
          s += e;
        }
        ++i;
      } else {
        s += t[i++];
      }
    }
    if (i >= t.size()) return fail("unterminated string");
    ++i;
    return s;
  }
  Result<Value> arr() {
    ++i;
    Value v = Value::array();
    ws();
    if (i < t.size() && t[i] == ']') {
      ++i;
      return v;
    }
    while (true) {
      auto x = value();
      if (!x) return x;
      v.push(std::move(x).value());
      ws();
      if (i < t.size() && t[i] == ',') {
        ++i;
        continue;
      }
      if (i < t.size() && t[i] == ']') {
        ++i;
        return v;
      }
      return fail("expected ',' or ']'");
    }
  }
  Result<Value> obj() {
    ++i;
    Value v = Value::object();
    ws();
    if (i < t.size() && t[i] == '}') {
      ++i;
      return v;
    }
    while (true) {
      ws();
      if (i >= t.size() || t[i] != '"') return fail("expected a key string");
      auto k = str();
      if (!k) return k.status();
      ws();
      if (i >= t.size() || t[i] != ':') return fail("expected ':'");
      ++i;
      auto x = value();
      if (!x) return x;
      v.set(*k, std::move(x).value());
      ws();
      if (i < t.size() && t[i] == ',') {
        ++i;
        continue;
      }
      if (i < t.size() && t[i] == '}') {
        ++i;
        return v;
      }
      return fail("expected ',' or '}'");
    }
  }
};
}  // namespace

Result<Value> parse(const std::string& text, const std::string& source) {
  Parser p{text, source};
  auto v = p.value();
  if (!v) return v;
  p.ws();
  if (p.i != text.size()) return p.fail("trailing characters");
  return v;
}

Result<Value> parse_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return error(Errc::kNotFound, path + ": cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

Status write_file(const std::string& path, const Value& v) {
  std::ofstream out(path, std::ios::binary);
  if (!out) return error(Errc::kIoError, path + ": cannot write");
  out << v.dump(2) << "\n";
  if (!out) return error(Errc::kIoError, path + ": write failed");
  return Status::ok();
}

}  // namespace anim::eval::json
