#include "transports/foxglove/protocol.hpp"

#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

namespace anim::foxglove {
namespace {

using json = nlohmann::json;

// Deepest nesting a valid op has is 3 ({"subscriptions":[{...}]}); anything much deeper is
// refused before nlohmann builds it (its DOM is recursive to destroy).
constexpr int kMaxDepth = 8;

// A protocol id: an integer in [0, 2^32).
std::optional<uint32_t> as_id(const json& v) {
  if (v.is_number_unsigned()) {
    const auto u = v.get<uint64_t>();
    if (u <= std::numeric_limits<uint32_t>::max()) return static_cast<uint32_t>(u);
  } else if (v.is_number_integer()) {
    const auto i = v.get<int64_t>();
    if (i >= 0 && i <= std::numeric_limits<uint32_t>::max()) return static_cast<uint32_t>(i);
  }
  return std::nullopt;
}

ParseResult fail(std::string msg) { return {std::nullopt, std::move(msg)}; }

ParseResult parse_subscribe(const json& j, const ParseLimits& lim, ClientOp op) {
  const auto it = j.find("subscriptions");
  if (it == j.end() || !it->is_array())
    return fail("subscribe: \"subscriptions\" must be an array");
  if (it->size() > lim.max_items)
    return fail("subscribe: more than " + std::to_string(lim.max_items) + " subscriptions");
  for (const json& s : *it) {
    if (!s.is_object()) return fail("subscribe: each subscription must be an object");
    const auto id = s.find("id");
    const auto ch = s.find("channelId");
    if (id == s.end() || ch == s.end())
      return fail("subscribe: each subscription needs \"id\" and \"channelId\"");
    const auto idv = as_id(*id);
    const auto chv = as_id(*ch);
    if (!idv || !chv)
      return fail("subscribe: \"id\" and \"channelId\" must be integers in [0, 4294967295]");
    op.subscriptions.push_back({*idv, *chv});
  }
  op.kind = ClientOp::Kind::kSubscribe;
  return {std::move(op), {}};
}

ParseResult parse_unsubscribe(const json& j, const ParseLimits& lim, ClientOp op) {
  const auto it = j.find("subscriptionIds");
  if (it == j.end() || !it->is_array())
    return fail("unsubscribe: \"subscriptionIds\" must be an array");
  if (it->size() > lim.max_items)
    return fail("unsubscribe: more than " + std::to_string(lim.max_items) + " ids");
  for (const json& s : *it) {
    const auto v = as_id(s);
    if (!v) return fail("unsubscribe: ids must be integers in [0, 4294967295]");
    op.subscription_ids.push_back(*v);
  }
  op.kind = ClientOp::Kind::kUnsubscribe;
  return {std::move(op), {}};
}

}  // namespace

bool json_nested_deeper_than(std::string_view s, int max_depth) {
  int depth = 0;
  bool in_string = false, escaped = false;
  for (char c : s) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '{' || c == '[') {
      if (++depth > max_depth) return true;
    } else if (c == '}' || c == ']') {
      --depth;
    }
  }
  return false;
}

ParseResult parse_client_op(std::string_view text, const ParseLimits& lim) {
  try {
    if (text.size() > lim.max_bytes)
      return fail("message of " + std::to_string(text.size()) + " bytes is over the limit of " +
                  std::to_string(lim.max_bytes));
    if (json_nested_deeper_than(text, kMaxDepth))
      return fail("malformed JSON: nested deeper than 8 levels");
    const json j = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return fail("malformed JSON");
    if (!j.is_object()) return fail("an op must be a JSON object");
    const auto it = j.find("op");
    if (it == j.end() || !it->is_string()) return fail("missing string field \"op\"");
    ClientOp op;
    op.name = it->get<std::string>();
    if (op.name == "subscribe") return parse_subscribe(j, lim, std::move(op));
    if (op.name == "unsubscribe") return parse_unsubscribe(j, lim, std::move(op));
    if (op.name.size() > 64) op.name = op.name.substr(0, 64) + "...";
    op.kind = ClientOp::Kind::kUnsupported;
    return {std::move(op), {}};
  } catch (const std::exception& e) {
    // Only allocation failures get here (parsing does not throw with allow_exceptions=false).
    return fail(std::string("internal error: ") + e.what());
  }
}

std::string server_info_json(std::string_view name, std::string_view session_id,
                             const std::vector<std::pair<std::string, std::string>>& metadata) {
  json meta = json::object();
  for (const auto& [k, v] : metadata) meta[k] = v;
  const json j = {{"op", "serverInfo"},
                  {"name", name},
                  {"capabilities", json::array()},
                  {"supportedEncodings", json::array()},
                  {"metadata", std::move(meta)},
                  {"sessionId", session_id}};
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string advertise_json(const std::vector<Channel>& channels) {
  json arr = json::array();
  for (const Channel& c : channels)
    arr.push_back({{"id", c.id},
                   {"topic", c.topic},
                   {"encoding", c.encoding},
                   {"schemaName", c.schema_name},
                   {"schema", c.schema},
                   {"schemaEncoding", c.schema_encoding}});
  const json j = {{"op", "advertise"}, {"channels", std::move(arr)}};
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string unadvertise_json(const std::vector<uint32_t>& channel_ids) {
  const json j = {{"op", "unadvertise"}, {"channelIds", channel_ids}};
  return j.dump();
}

std::string status_json(Level level, std::string_view message) {
  const json j = {{"op", "status"}, {"level", static_cast<int>(level)}, {"message", message}};
  // Messages may quote client input: invalid UTF-8 is replaced, not thrown on.
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

void encode_message_header(uint32_t subscription_id, uint64_t timestamp_ns,
                           unsigned char (&out)[kMessageHeaderBytes]) noexcept {
  out[0] = 0x01;
  for (int i = 0; i < 4; ++i) out[1 + i] = static_cast<unsigned char>(subscription_id >> (8 * i));
  for (int i = 0; i < 8; ++i) out[5 + i] = static_cast<unsigned char>(timestamp_ns >> (8 * i));
}

std::string encode_message_data(uint32_t subscription_id, uint64_t timestamp_ns,
                                std::string_view payload) {
  unsigned char h[kMessageHeaderBytes];
  encode_message_header(subscription_id, timestamp_ns, h);
  std::string out(reinterpret_cast<const char*>(h), kMessageHeaderBytes);
  out.append(payload);
  return out;
}

}  // namespace anim::foxglove
