#include "transports/foxglove/http_api.hpp"

#include <arpa/inet.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "transports/foxglove/protocol.hpp"
#include "transports/msgpack/value.hpp"

namespace anim::foxglove {
namespace {

using json = nlohmann::json;

// A command is a flat map (the deepest valid one is {"id": [..]}); 8 as everywhere else.
constexpr int kMaxDepth = 8;

std::string_view content_type_of(std::string_view name) {
  const size_t dot = name.rfind('.');
  const std::string_view ext = dot == std::string_view::npos ? "" : name.substr(dot + 1);
  if (ext == "html") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "map" || ext == "json") return "application/json";
  if (ext == "png") return "image/png";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "ico") return "image/x-icon";
  return "application/octet-stream";
}

bool safe_name(std::string_view n) {
  if (n.empty() || n.size() > 128 || n.front() == '.') return false;
  for (char c : n) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

bool numeric_address(const std::string& h) {
  in_addr a4{};
  in6_addr a6{};
  return inet_pton(AF_INET, h.c_str(), &a4) == 1 || inet_pton(AF_INET6, h.c_str(), &a6) == 1;
}

// JSON -> msgpack value; depth is bounded by the scan before parsing.
mpk::Value to_value(const json& j) {
  switch (j.type()) {
    case json::value_t::boolean:
      return mpk::Value(j.get<bool>());
    case json::value_t::number_integer:
      return mpk::Value(j.get<int64_t>());
    case json::value_t::number_unsigned:
      return mpk::Value(j.get<uint64_t>());
    case json::value_t::number_float:
      return mpk::Value(j.get<double>());
    case json::value_t::string:
      return mpk::Value(j.get<std::string>());
    case json::value_t::array: {
      mpk::Array a;
      a.reserve(j.size());
      for (const json& x : j) a.push_back(to_value(x));
      return mpk::Value(std::move(a));
    }
    case json::value_t::object: {
      mpk::Map m;
      m.reserve(j.size());
      for (const auto& [k, x] : j.items()) m.emplace_back(k, to_value(x));
      return mpk::Value(std::move(m));
    }
    default:
      return mpk::Value();  // null (and the binary/discarded kinds JSON text never yields)
  }
}

// Keys keep the reply's order (ordered_json), as a msgpack client would see them.
nlohmann::ordered_json to_json_value(const mpk::Value& v) {
  switch (v.v.index()) {
    case 1:
      return std::get<bool>(v.v);
    case 2:
      return std::get<int64_t>(v.v);
    case 3:
      return std::get<uint64_t>(v.v);
    case 4: {
      const double d = std::get<double>(v.v);
      return std::isfinite(d) ? nlohmann::ordered_json(d) : nlohmann::ordered_json(nullptr);
    }
    case 5:
      return std::get<std::string>(v.v);
    case 6: {
      nlohmann::ordered_json a = nlohmann::ordered_json::array();
      for (const auto& x : std::get<mpk::Array>(v.v)) a.push_back(to_json_value(x));
      return a;
    }
    case 7: {
      nlohmann::ordered_json o = nlohmann::ordered_json::object();
      for (const auto& [k, x] : std::get<mpk::Map>(v.v)) o[k] = to_json_value(x);
      return o;
    }
    default:
      return nullptr;
  }
}

JsonCommand refuse(std::string code, std::string message) {
  JsonCommand c;
  c.code = std::move(code);
  c.message = std::move(message);
  return c;
}

}  // namespace

std::optional<Asset> resolve_asset(std::string_view target) {
  const size_t q = target.find_first_of("?#");
  if (q != std::string_view::npos) target = target.substr(0, q);
  std::string path;
  if (target == "/" || target == "/index.html") {
    path = "index.html";
  } else if (target.starts_with("/assets/") && safe_name(target.substr(8))) {
    path = "assets/" + std::string(target.substr(8));
  } else {
    return std::nullopt;
  }
  return Asset{path, std::string(content_type_of(path))};
}

std::string check_command_headers(std::string_view host, std::string_view origin) {
  if (host.empty() || host.size() > 255) return "missing or oversized Host header";
  std::string name;
  if (host.front() == '[') {  // [v6]:port
    const size_t close = host.find(']');
    if (close == std::string_view::npos) return "malformed Host header";
    name = std::string(host.substr(1, close - 1));
    const std::string_view rest = host.substr(close + 1);
    if (!rest.empty() && rest.front() != ':') return "malformed Host header";
  } else {
    name = std::string(host.substr(0, host.find(':')));
  }
  if (name != "localhost" && !numeric_address(name))
    return "Host \"" + std::string(host) +
           "\" is not localhost or a numeric address (commands are refused for host names, "
           "which another web page could point at this port)";
  if (!origin.empty() && origin != "http://" + std::string(host))
    return "Origin \"" + std::string(origin.substr(0, 255)) +
           "\" is not this page's (only the page served here may send commands)";
  return {};
}

JsonCommand json_command_to_msgpack(std::string_view body, size_t max_bytes) {
  try {
    if (body.size() > max_bytes)
      return refuse("too_long", "request of " + std::to_string(body.size()) +
                                    " bytes is over the limit of " + std::to_string(max_bytes));
    if (json_nested_deeper_than(body, kMaxDepth))
      return refuse("malformed", "malformed JSON: nested deeper than 8 levels");
    const json j = json::parse(body.begin(), body.end(), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return refuse("malformed", "malformed JSON");
    if (!j.is_object())
      return refuse("malformed",
                    "a command must be a JSON object like {\"v\":1,\"op\":\"status\"}");
    JsonCommand c;
    c.msgpack = mpk::encode(to_value(j));
    return c;
  } catch (const std::exception& e) {
    return refuse("internal", std::string("internal error: ") + e.what());  // allocation
  }
}

std::string msgpack_reply_to_json(std::string_view reply) {
  mpk::DecodeLimits lim;
  lim.max_bytes = 16 << 20;  // our own handler's reply (status with a long timeline)
  lim.max_depth = 16;
  lim.max_items = 1 << 16;
  lim.max_string = 1 << 20;
  auto v = mpk::decode(reply, lim);
  if (!v) return error_reply_json("internal", "the command reply did not decode: " + v.message());
  return to_json_value(*v).dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

std::string error_reply_json(std::string_view code, std::string_view message) {
  const json j = {{"v", 1}, {"ok", false}, {"error", {{"code", code}, {"message", message}}}};
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace anim::foxglove
