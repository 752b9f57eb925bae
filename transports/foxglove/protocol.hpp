#pragma once
// foxglove.websocket.v1 wire format, without any socket: parsing the JSON ops a client sends
// and encoding what the server sends (serverInfo, advertise, status, binary message data).
// Spec: https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md. Pure functions, so the
// parser can be unit-tested and fuzzed on its own.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace anim::foxglove {

inline constexpr std::string_view kSubprotocol = "foxglove.websocket.v1";

// Status levels of the "status" op.
enum class Level : int { kInfo = 0, kWarning = 1, kError = 2 };

struct Channel {
  uint32_t id = 0;
  std::string topic;
  std::string encoding = "json";
  std::string schema_name;
  std::string schema;  // JSON Schema text
  std::string schema_encoding = "jsonschema";
};

struct Subscription {
  uint32_t id = 0;
  uint32_t channel_id = 0;
};

// One parsed client op. Ops the server does not offer (advertise, getParameters, ... for
// capabilities it does not announce) come back as kUnsupported with their name, so the server
// can say which one it refused.
struct ClientOp {
  enum class Kind { kSubscribe, kUnsubscribe, kUnsupported };
  Kind kind = Kind::kUnsupported;
  std::string name;                         // the "op" string
  std::vector<Subscription> subscriptions;  // kSubscribe
  std::vector<uint32_t> subscription_ids;   // kUnsubscribe
};

struct ParseLimits {
  size_t max_bytes = 64 * 1024;  // larger texts are refused before parsing
  size_t max_items = 1024;       // subscriptions / ids in one op
};

struct ParseResult {
  std::optional<ClientOp> op;
  std::string error;  // set iff !op: what was wrong, for a status message to the client
};

// True when a JSON text opens more than max_depth nested arrays/objects (a scan, no parse):
// deeper texts are refused before nlohmann builds them (its DOM is recursive to destroy).
bool json_nested_deeper_than(std::string_view text, int max_depth);

// Never throws; every input gives an op or an error.
ParseResult parse_client_op(std::string_view text, const ParseLimits& lim = {});

// JSON texts the server sends.
std::string server_info_json(std::string_view name, std::string_view session_id,
                             const std::vector<std::pair<std::string, std::string>>& metadata);
std::string advertise_json(const std::vector<Channel>& channels);
std::string unadvertise_json(const std::vector<uint32_t>& channel_ids);
std::string status_json(Level level, std::string_view message);

// Binary "message data" header: opcode 0x01, uint32 subscription id, uint64 timestamp [ns],
// little-endian; the payload follows it in the same WebSocket message.
inline constexpr size_t kMessageHeaderBytes = 13;
void encode_message_header(uint32_t subscription_id, uint64_t timestamp_ns,
                           unsigned char (&out)[kMessageHeaderBytes]) noexcept;
// Header + payload in one buffer (tests, and the decoder's counterpart).
std::string encode_message_data(uint32_t subscription_id, uint64_t timestamp_ns,
                                std::string_view payload);

}  // namespace anim::foxglove
