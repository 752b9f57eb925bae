#pragma once
// Wire format of the command channel (docs/protocol.md, "Commands"): one msgpack map per
// request and per reply, protocol version "v": 1. Pure functions, no sockets: fuzzed by
// tests/fuzz/fuzz_command.cpp.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "transports/msgpack/value.hpp"

namespace anim::mpk {

inline constexpr int kProtocolVersion = 1;

enum class Op { kSay, kQueue, kStop, kStatus, kShutdown };

struct Request {
  Op op = Op::kStatus;
  std::string text;                       // say/queue
  std::optional<double> seconds;          // say/queue; empty = until replaced
  bool queue = false;                     // say with mode "queue", or op "queue"
  Value id;                               // optional client tag, echoed in the reply
  std::vector<std::string> ignored_keys;  // keys not read (unknown, or other ops'), echoed
};

struct RequestError {
  std::string
      code;  // malformed, too_long, bad_version, missing_field, wrong_type, unknown_op, bad_mode
  std::string message;
  Value id;        // echoed when the request was a map with a non-nil "id"
  std::string op;  // echoed once "op" was found to be one of the five ("" before that)
};

struct ParseResult {
  std::optional<Request> request;
  std::optional<RequestError> error;
};

ParseResult parse_request(std::string_view bytes, const DecodeLimits& lim = {});
std::string op_name(Op op);

// Reply skeletons: {"v":1, "ok":..., "op":..., "id":...} plus the caller's fields.
Map reply_ok(const std::string& op, const Value& id);
// `op` overrides e.op (the runtime's errors after parsing).
std::string encode_error_reply(const RequestError& e, const std::string& op = "");
Value error_value(const std::string& code, const std::string& message);

}  // namespace anim::mpk
