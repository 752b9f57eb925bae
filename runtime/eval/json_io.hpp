#pragma once
// File I/O around nlohmann::ordered_json (Debian nlohmann-json3-dev). ordered_json keeps insertion
// order so written files stay stable and diff-able. nlohmann throws; these convert its exceptions
// to Status naming the file, line and column.
#include <nlohmann/json.hpp>
#include <string>

#include "runtime/core/status.hpp"

namespace anim::eval {

using Json = nlohmann::ordered_json;

// `source` names the text in error messages ("<source>:<line>:<col>: ...").
Result<Json> parse_json(const std::string& text, const std::string& source);
Result<Json> read_json_file(const std::string& path);
// Indent 2, one trailing newline; non-finite numbers are written as null.
Status write_json_file(const std::string& path, const Json& v);

// Lookup helpers: nullptr when `v` is not an object or lacks `key`.
const Json* find(const Json& v, const std::string& key);

}  // namespace anim::eval
