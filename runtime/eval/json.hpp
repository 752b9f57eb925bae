#pragma once
// Minimal JSON value, parser and writer for the protocol file and the report (Debian 12 has no
// C++ JSON package in our dependency set). Numbers are doubles; objects keep insertion order so
// written files are stable and diff-able.
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::eval::json {

class Value {
 public:
  enum class Kind { kNull, kBool, kNumber, kString, kArray, kObject };
  Value() = default;
  Value(std::nullptr_t) {}                                                // NOLINT
  Value(bool b) : kind_(Kind::kBool), b_(b) {}                            // NOLINT
  Value(double d) : kind_(Kind::kNumber), d_(d) {}                        // NOLINT
  Value(int d) : kind_(Kind::kNumber), d_(d) {}                           // NOLINT
  Value(int64_t d) : kind_(Kind::kNumber), d_(static_cast<double>(d)) {}  // NOLINT
  Value(const char* s) : kind_(Kind::kString), s_(s) {}                   // NOLINT
  Value(std::string s) : kind_(Kind::kString), s_(std::move(s)) {}        // NOLINT
  static Value array() {
    Value v;
    v.kind_ = Kind::kArray;
    return v;
  }
  static Value object() {
    Value v;
    v.kind_ = Kind::kObject;
    return v;
  }

  Kind kind() const { return kind_; }
  bool is_number() const { return kind_ == Kind::kNumber; }
  bool is_string() const { return kind_ == Kind::kString; }
  bool is_array() const { return kind_ == Kind::kArray; }
  bool is_object() const { return kind_ == Kind::kObject; }
  double number() const { return d_; }
  bool boolean() const { return b_; }
  const std::string& str() const { return s_; }
  const std::vector<Value>& items() const { return a_; }
  const std::vector<std::pair<std::string, Value>>& members() const { return o_; }

  void push(Value v) { a_.push_back(std::move(v)); }
  Value& set(const std::string& key, Value v);  // replaces an existing key
  const Value* find(const std::string& key) const;
  size_t size() const { return kind_ == Kind::kArray ? a_.size() : o_.size(); }

  std::string dump(int indent = 2) const;

 private:
  void dump_to(std::string& out, int indent, int depth) const;
  Kind kind_ = Kind::kNull;
  bool b_ = false;
  double d_ = 0.0;
  std::string s_;
  std::vector<Value> a_;
  std::vector<std::pair<std::string, Value>> o_;
};

// Errors name `source` and the line/column.
Result<Value> parse(const std::string& text, const std::string& source);
Result<Value> parse_file(const std::string& path);
Status write_file(const std::string& path, const Value& v);

}  // namespace anim::eval::json
