#pragma once
// The plain-HTTP side of the viewer port (docs/protocol.md "Viewer page (HTTP)"): which file a
// GET asks for, the browser checks on POST /api/command, and the JSON <-> msgpack bridge that
// lets the page speak the ZeroMQ command protocol unchanged. Pure functions (no sockets, no
// files), so everything that reads untrusted bytes here is unit-tested and fuzzed on its own.
#include <optional>
#include <string>
#include <string_view>

namespace anim::foxglove {

// A page file: path relative to the web root and its Content-Type.
struct Asset {
  std::string path;  // "index.html" or "assets/<name>"
  std::string content_type;
};

// Maps a request target to a page file: "/" and "/index.html" to index.html, "/assets/NAME"
// (NAME of [A-Za-z0-9._-], no leading dot, at most 128 chars) to assets/NAME; a query string is
// ignored. Anything else (other paths, "..", percent escapes) is nullopt: the server answers
// 404, so no request can name a file outside the web root.
std::optional<Asset> resolve_asset(std::string_view target);

// Guards of POST /api/command against other web pages the user's browser has open: the Host
// header must be "localhost" or a numeric address (with an optional port), which defeats DNS
// rebinding, and an Origin header, when sent, must be http://<that Host>. Returns "" when
// allowed, else the reason.
std::string check_command_headers(std::string_view host, std::string_view origin);

// One command from the page: a JSON object with the keys of a ZeroMQ request (v, op, text,
// seconds, mode, id). On success `msgpack` holds the request as the command handler takes it;
// otherwise `code` (a protocol error code: "too_long", "malformed") and `message` say why.
struct JsonCommand {
  std::string msgpack;
  std::string code, message;
  bool ok() const { return code.empty(); }
};
JsonCommand json_command_to_msgpack(std::string_view body, size_t max_bytes);

// The handler's msgpack reply as JSON (same keys); a reply that does not decode becomes an
// "internal" error reply.
std::string msgpack_reply_to_json(std::string_view reply);

// {"v":1,"ok":false,"error":{"code":...,"message":...}}, the shape of a protocol error reply.
std::string error_reply_json(std::string_view code, std::string_view message);

}  // namespace anim::foxglove
