#include "transports/msgpack/command_codec.hpp"

#include <cmath>

namespace anim::mpk {

std::string op_name(Op op) {
  switch (op) {
    case Op::kSay:
      return "say";
    case Op::kQueue:
      return "queue";
    case Op::kStop:
      return "stop";
    case Op::kStatus:
      return "status";
    case Op::kShutdown:
      return "shutdown";
  }
  return "?";
}

ParseResult parse_request(std::string_view bytes, const DecodeLimits& lim) {
  ParseResult r;
  auto fail = [&](std::string code, std::string msg, Value id = {}, std::string op = {}) {
    r.error = RequestError{std::move(code), std::move(msg), std::move(id), std::move(op)};
    return r;
  };
  auto v = decode(bytes, lim);
  if (!v) {
    const std::string& m = v.message();
    const auto colon = m.find(':');
    return fail(colon == std::string::npos ? "malformed" : m.substr(0, colon),
                colon == std::string::npos ? m : m.substr(colon + 2));
  }
  if (!v->is_map())
    return fail("malformed", std::string("request must be a msgpack map, got ") + v->type_name());
  Value id;
  if (const Value* i = v->find("id")) id = *i;
  const Value* ver = v->find("v");
  if (!ver) return fail("missing_field", "key \"v\" (protocol version, integer 1) is required", id);
  if (!ver->is_integer() || ver->as_double() != kProtocolVersion)
    return fail("bad_version", "unsupported protocol version; this daemon speaks \"v\": 1", id);
  const Value* opv = v->find("op");
  if (!opv)
    return fail("missing_field", "key \"op\" is required (say, queue, stop, status, shutdown)", id);
  const std::string* ops = opv->as_string();
  if (!ops)
    return fail("wrong_type", std::string("\"op\" must be a string, got ") + opv->type_name(), id);
  Request q;
  q.id = id;
  if (*ops == "say")
    q.op = Op::kSay;
  else if (*ops == "queue")
    q.op = Op::kQueue, q.queue = true;
  else if (*ops == "stop")
    q.op = Op::kStop;
  else if (*ops == "status")
    q.op = Op::kStatus;
  else if (*ops == "shutdown")
    q.op = Op::kShutdown;
  else
    return fail(
        "unknown_op",
        "unknown op \"" + ops->substr(0, 64) + "\"; known: say, queue, stop, status, shutdown", id);
  // From here on the op is known: errors echo it (docs/protocol.md, "Validation order").
  const bool says = q.op == Op::kSay || q.op == Op::kQueue;
  if (says) {
    const Value* t = v->find("text");
    if (!t) return fail("missing_field", "\"" + *ops + "\" needs key \"text\" (string)", id, *ops);
    if (!t->is_string())
      return fail("wrong_type", std::string("\"text\" must be a string, got ") + t->type_name(), id,
                  *ops);
    q.text = *t->as_string();
    // A bool is not a number here, although some msgpack writers treat it as 0/1.
    if (const Value* s = v->find("seconds"); s && !s->is_nil()) {
      if (!s->is_number())
        return fail("wrong_type",
                    std::string("\"seconds\" must be a number, got ") + s->type_name(), id, *ops);
      q.seconds = s->as_double();
    }
    // Checked on `queue` too, but there the op decides: "now" does not turn it into a say.
    if (const Value* m = v->find("mode"); m && !m->is_nil()) {
      if (!m->is_string())
        return fail("wrong_type", std::string("\"mode\" must be a string, got ") + m->type_name(),
                    id, *ops);
      if (*m->as_string() == "queue")
        q.queue = true;
      else if (*m->as_string() == "now")
        q.queue = q.op == Op::kQueue;
      else
        return fail("bad_mode", "\"mode\" must be \"now\" or \"queue\"", id, *ops);
    }
  }
  static const char* kCommon[] = {"v", "op", "id"};
  static const char* kSayKeys[] = {"text", "seconds", "mode"};
  for (const auto& [k, val] : *v->as_map()) {
    bool used = false;
    for (const char* kk : kCommon) used = used || k == kk;
    if (says)
      for (const char* kk : kSayKeys) used = used || k == kk;
    if (!used && q.ignored_keys.size() < 16) q.ignored_keys.push_back(k.substr(0, 64));
  }
  r.request = std::move(q);
  return r;
}

Map reply_ok(const std::string& op, const Value& id) {
  Map m;
  m.emplace_back("v", Value(kProtocolVersion));
  m.emplace_back("ok", Value(true));
  m.emplace_back("op", Value(op));
  if (!id.is_nil()) m.emplace_back("id", id);
  return m;
}

Value error_value(const std::string& code, const std::string& message) {
  Map e;
  e.emplace_back("code", Value(code));
  e.emplace_back("message", Value(message));
  return Value(std::move(e));
}

std::string encode_error_reply(const RequestError& e, const std::string& op) {
  Map m;
  m.emplace_back("v", Value(kProtocolVersion));
  m.emplace_back("ok", Value(false));
  if (const std::string& o = op.empty() ? e.op : op; !o.empty()) m.emplace_back("op", Value(o));
  if (!e.id.is_nil()) m.emplace_back("id", e.id);
  m.emplace_back("error", error_value(e.code, e.message));
  return encode(Value(std::move(m)));
}

}  // namespace anim::mpk
