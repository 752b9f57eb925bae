#pragma once
// A minimal append-only JSON writer for the viewer's hot encoders: numbers through
// std::to_chars (shortest form that reads back to the same float/double), strings escaped.
// No DOM, so a 50 Hz skeleton costs one string and its growth.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

namespace anim::foxglove {

class JsonWriter {
 public:
  explicit JsonWriter(size_t reserve = 1024) { s_.reserve(reserve); }
  JsonWriter& raw(std::string_view v) {
    s_.append(v);
    return *this;
  }
  // "key":
  JsonWriter& key(std::string_view k) {
    comma();
    str_body(k);
    s_.push_back(':');
    fresh_ = true;
    return *this;
  }
  JsonWriter& begin_object() {
    comma();
    s_.push_back('{');
    fresh_ = true;
    return *this;
  }
  JsonWriter& end_object() {
    s_.push_back('}');
    fresh_ = false;
    return *this;
  }
  JsonWriter& begin_array() {
    comma();
    s_.push_back('[');
    fresh_ = true;
    return *this;
  }
  JsonWriter& end_array() {
    s_.push_back(']');
    fresh_ = false;
    return *this;
  }
  JsonWriter& value(std::string_view v) {
    comma();
    str_body(v);
    return *this;
  }
  JsonWriter& value(const char* v) { return value(std::string_view(v)); }
  JsonWriter& null_value() {
    comma();
    s_.append("null");
    return *this;
  }
  JsonWriter& value(bool v) {
    comma();
    s_.append(v ? "true" : "false");
    return *this;
  }
  template <typename T>
  requires std::is_arithmetic_v<T> JsonWriter& value(T v) {
    comma();
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v)) {  // JSON has no NaN/inf
        s_.append("null");
        return *this;
      }
    }
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    s_.append(buf, r.ptr);
    return *this;
  }
  template <typename T>
  JsonWriter& field(std::string_view k, T v) {
    key(k);
    return value(v);
  }
  const std::string& str() const { return s_; }
  std::string take() { return std::move(s_); }

 private:
  void comma() {
    if (!fresh_) s_.push_back(',');
    fresh_ = false;
  }
  void str_body(std::string_view v) {
    s_.push_back('"');
    for (unsigned char c : v) {
      if (c == '"' || c == '\\') {
        s_.push_back('\\');
        s_.push_back(static_cast<char>(c));
      } else if (c < 0x20) {
        static const char* hex = "0123456789abcdef";
        s_.append("\\u00");
        s_.push_back(hex[c >> 4]);
        s_.push_back(hex[c & 15]);
      } else {
        s_.push_back(static_cast<char>(c));
      }
    }
    s_.push_back('"');
  }
  std::string s_;
  bool fresh_ = true;
};

}  // namespace anim::foxglove
