#include "transports/msgpack/value.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <msgpack.hpp>

namespace anim::mpk {

bool Value::is_number() const {
  return std::holds_alternative<int64_t>(v) || std::holds_alternative<uint64_t>(v) ||
         std::holds_alternative<double>(v);
}
bool Value::is_integer() const {
  return std::holds_alternative<int64_t>(v) || std::holds_alternative<uint64_t>(v);
}
double Value::as_double() const {
  if (auto* i = std::get_if<int64_t>(&v)) return static_cast<double>(*i);
  if (auto* u = std::get_if<uint64_t>(&v)) return static_cast<double>(*u);
  if (auto* d = std::get_if<double>(&v)) return *d;
  return 0.0;
}
const std::string* Value::as_string() const { return std::get_if<std::string>(&v); }
const Map* Value::as_map() const { return std::get_if<Map>(&v); }
const Array* Value::as_array() const { return std::get_if<Array>(&v); }
const Value* Value::find(std::string_view key) const {
  const Map* m = as_map();
  if (!m) return nullptr;
  for (const auto& [k, val] : *m)
    if (k == key) return &val;
  return nullptr;
}
const char* Value::type_name() const {
  switch (v.index()) {
    case 0:
      return "nil";
    case 1:
      return "bool";
    case 2:
    case 3:
      return "int";
    case 4:
      return "float";
    case 5:
      return "str";
    case 6:
      return "array";
    default:
      return "map";
  }
}

namespace {

Status convert(const msgpack::object& o, Value& out, size_t depth, const DecodeLimits& lim) {
  if (depth > lim.max_depth)
    return error(Errc::kParseError,
                 "malformed: nesting deeper than " + std::to_string(lim.max_depth));
  switch (o.type) {
    case msgpack::type::NIL:
      out.v = std::monostate{};
      return {};
    case msgpack::type::BOOLEAN:
      out.v = o.via.boolean;
      return {};
    case msgpack::type::POSITIVE_INTEGER:
      out.v = static_cast<uint64_t>(o.via.u64);
      return {};
    case msgpack::type::NEGATIVE_INTEGER:
      out.v = static_cast<int64_t>(o.via.i64);
      return {};
    case msgpack::type::FLOAT32:
    case msgpack::type::FLOAT64:
      out.v = o.via.f64;
      return {};
    case msgpack::type::STR:
      out.v = std::string(o.via.str.ptr, o.via.str.size);
      return {};
    case msgpack::type::BIN:
      out.v = std::string(o.via.bin.ptr, o.via.bin.size);
      return {};
    case msgpack::type::ARRAY: {
      Array a;
      a.resize(o.via.array.size);
      for (uint32_t i = 0; i < o.via.array.size; ++i) {
        Status s = convert(o.via.array.ptr[i], a[i], depth + 1, lim);
        if (!s) return s;
      }
      out.v = std::move(a);
      return {};
    }
    case msgpack::type::MAP: {
      Map m;
      m.reserve(o.via.map.size);
      for (uint32_t i = 0; i < o.via.map.size; ++i) {
        const auto& kv = o.via.map.ptr[i];
        if (kv.key.type != msgpack::type::STR)
          return error(Errc::kParseError, "malformed: map keys must be strings");
        Value val;
        Status s = convert(kv.val, val, depth + 1, lim);
        if (!s) return s;
        m.emplace_back(std::string(kv.key.via.str.ptr, kv.key.via.str.size), std::move(val));
      }
      out.v = std::move(m);
      return {};
    }
    default:
      return error(Errc::kParseError, "malformed: unsupported msgpack type (ext)");
  }
}

void pack(msgpack::sbuffer& sb, msgpack::packer<msgpack::sbuffer>& pk, const Value& v) {
  switch (v.v.index()) {
    case 0:
      pk.pack_nil();
      break;
    case 1:
      std::get<bool>(v.v) ? pk.pack_true() : pk.pack_false();
      break;
    case 2:
      pk.pack_int64(std::get<int64_t>(v.v));
      break;
    case 3:
      pk.pack_uint64(std::get<uint64_t>(v.v));
      break;
    case 4: {
      std::string b;
      write_f64(b, std::get<double>(v.v));
      sb.write(b.data(), b.size());
      break;
    }
    case 5: {
      const auto& s = std::get<std::string>(v.v);
      pk.pack_str(static_cast<uint32_t>(s.size()));
      pk.pack_str_body(s.data(), static_cast<uint32_t>(s.size()));
      break;
    }
    case 6: {
      const auto& a = std::get<Array>(v.v);
      pk.pack_array(static_cast<uint32_t>(a.size()));
      for (const auto& x : a) pack(sb, pk, x);
      break;
    }
    default: {
      const auto& m = std::get<Map>(v.v);
      pk.pack_map(static_cast<uint32_t>(m.size()));
      for (const auto& [k, x] : m) {
        pk.pack_str(static_cast<uint32_t>(k.size()));
        pk.pack_str_body(k.data(), static_cast<uint32_t>(k.size()));
        pack(sb, pk, x);
      }
    }
  }
}

}  // namespace

void write_f32(std::string& out, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  out.push_back(static_cast<char>(0xca));
  for (int i = 3; i >= 0; --i) out.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}

void write_f64(std::string& out, double d) {
  uint64_t u;
  std::memcpy(&u, &d, 8);
  out.push_back(static_cast<char>(0xcb));
  for (int i = 7; i >= 0; --i) out.push_back(static_cast<char>((u >> (8 * i)) & 0xff));
}

Result<Value> decode(std::string_view bytes, const DecodeLimits& lim) {
  if (bytes.size() > lim.max_bytes)
    return error(Errc::kOutOfRange, "too_long: message has " + std::to_string(bytes.size()) +
                                        " bytes, limit " + std::to_string(lim.max_bytes));
  if (bytes.empty()) return error(Errc::kParseError, "malformed: empty message");
  try {
    const msgpack::unpack_limit ul(lim.max_items, lim.max_items, lim.max_string, lim.max_string,
                                   lim.max_string, lim.max_depth + 1);
    size_t off = 0;
    msgpack::object_handle oh =
        msgpack::unpack(bytes.data(), bytes.size(), off, nullptr, nullptr, ul);
    if (off != bytes.size())
      return error(Errc::kParseError, "malformed: " + std::to_string(bytes.size() - off) +
                                          " trailing bytes after the msgpack value");
    Value v;
    Status s = convert(oh.get(), v, 0, lim);
    if (!s) return s;
    return v;
  } catch (const msgpack::depth_size_overflow&) {
    return error(Errc::kParseError,
                 "malformed: nesting deeper than " + std::to_string(lim.max_depth));
  } catch (const msgpack::size_overflow& e) {
    return error(Errc::kOutOfRange, std::string("too_long: ") + e.what());
  } catch (const std::exception& e) {
    return error(Errc::kParseError, std::string("malformed: not valid msgpack (") + e.what() + ")");
  }
}

std::string encode(const Value& v) {
  msgpack::sbuffer sb;
  msgpack::packer<msgpack::sbuffer> pk(sb);
  pack(sb, pk, v);
  return std::string(sb.data(), sb.size());
}

namespace {
void json_string(std::string& o, const std::string& s) {
  o += '"';
  for (unsigned char c : s) {
    switch (c) {
      case '"':
        o += "\\\"";
        break;
      case '\\':
        o += "\\\\";
        break;
      case '\n':
        o += "\\n";
        break;
      case '\r':
        o += "\\r";
        break;
      case '\t':
        o += "\\t";
        break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += static_cast<char>(c);
        }
    }
  }
  o += '"';
}
void json(std::string& o, const Value& v) {
  switch (v.v.index()) {
    case 0:
      o += "null";
      break;
    case 1:
      o += std::get<bool>(v.v) ? "true" : "false";
      break;
    case 2:
      o += std::to_string(std::get<int64_t>(v.v));
      break;
    case 3:
      o += std::to_string(std::get<uint64_t>(v.v));
      break;
    case 4: {
      const double d = std::get<double>(v.v);
      if (!std::isfinite(d)) {
        o += "null";
      } else {
        char b[32];
        std::snprintf(b, sizeof b, "%.6g", d);
        o += b;
      }
      break;
    }
    case 5:
      json_string(o, std::get<std::string>(v.v));
      break;
    case 6: {
      o += '[';
      bool first = true;
      for (const auto& x : std::get<Array>(v.v)) {
        if (!first) o += ", ";
        first = false;
        json(o, x);
      }
      o += ']';
      break;
    }
    default: {
      o += '{';
      bool first = true;
      for (const auto& [k, x] : std::get<Map>(v.v)) {
        if (!first) o += ", ";
        first = false;
        json_string(o, k);
        o += ": ";
        json(o, x);
      }
      o += '}';
    }
  }
}
}  // namespace

std::string to_json(const Value& v) {
  std::string o;
  json(o, v);
  return o;
}

}  // namespace anim::mpk
