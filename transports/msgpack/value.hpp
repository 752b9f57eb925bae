#pragma once
// A small dynamic value (the subset of msgpack the protocol uses) with a bounded decoder and an
// encoder. Commands and replies travel as maps of these; the decoder never throws and rejects
// oversized or too-deep input with a reason, so any byte string is safe to feed it.
#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::mpk {

struct Value;
using Array = std::vector<Value>;
using Map = std::vector<std::pair<std::string, Value>>;  // insertion order kept on the wire

struct Value {
  std::variant<std::monostate, bool, int64_t, uint64_t, double, std::string, Array, Map> v;

  Value() = default;
  Value(bool b) : v(b) {}                       // NOLINT
  Value(int i) : v(static_cast<int64_t>(i)) {}  // NOLINT
  Value(int64_t i) : v(i) {}                    // NOLINT
  Value(uint64_t u) : v(u) {}                   // NOLINT
  Value(double d) : v(d) {}                     // NOLINT
  Value(const char* s) : v(std::string(s)) {}   // NOLINT
  Value(std::string s) : v(std::move(s)) {}     // NOLINT
  Value(Array a) : v(std::move(a)) {}           // NOLINT
  Value(Map m) : v(std::move(m)) {}             // NOLINT

  bool is_nil() const { return v.index() == 0; }
  bool is_map() const { return std::holds_alternative<Map>(v); }
  bool is_string() const { return std::holds_alternative<std::string>(v); }
  bool is_number() const;
  bool is_integer() const;
  double as_double() const;              // 0 when not a number
  const std::string* as_string() const;  // nullptr when not a string
  const Map* as_map() const;
  const Array* as_array() const;
  const Value* find(std::string_view key) const;  // map lookup, nullptr when absent
  // Type name for error messages: "nil", "bool", "int", "float", "str", "array", "map".
  const char* type_name() const;
};

struct DecodeLimits {
  size_t max_bytes = 64 * 1024;
  size_t max_depth = 8;
  size_t max_items = 4096;  // per array/map
  size_t max_string = 16 * 1024;
};

// Error codes (in Status messages, prefix before ':'): too_long, malformed.
Result<Value> decode(std::string_view bytes, const DecodeLimits& lim = {});
std::string encode(const Value& v);
// msgpack-c's packer writes integral floats as integers; the protocol promises float types, so
// these always emit float32 (0xca) / float64 (0xcb), big-endian.
void write_f32(std::string& out, float f);
void write_f64(std::string& out, double d);

// JSON text of a value (strings escaped; non-finite floats become null). For CLIs and logs.
std::string to_json(const Value& v);

}  // namespace anim::mpk
