// libFuzzer target for what the viewer page's HTTP side reads from any browser or client: the
// request target (must map inside the web root or nowhere), the Host/Origin check, and the JSON
// command body (must give a msgpack request or a protocol error code, never both, within the
// size limit; the error reply is valid JSON). The first byte picks the function.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string_view>

#include "transports/foxglove/http_api.hpp"
#include "transports/msgpack/command_codec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const std::string_view in(reinterpret_cast<const char*>(data + 1), size - 1);
  namespace fx = anim::foxglove;
  switch (data[0] % 3) {
    case 0: {
      const auto a = fx::resolve_asset(in);
      if (a && a->path != "index.html") {
        // Only a plain file name directly inside assets/: no separator, no leading dot.
        const std::string_view p = a->path;
        if (!p.starts_with("assets/")) std::abort();
        const std::string_view name = p.substr(7);
        if (name.empty() || name.front() == '.' || name.find('/') != std::string_view::npos ||
            name.find('\\') != std::string_view::npos)
          std::abort();
      }
      break;
    }
    case 1: {
      const size_t cut = in.find('\n');
      const std::string_view host = in.substr(0, cut);
      const std::string_view origin = cut == std::string_view::npos ? "" : in.substr(cut + 1);
      (void)fx::check_command_headers(host, origin);
      break;
    }
    default: {
      const auto c = fx::json_command_to_msgpack(in, 2048);
      if (c.ok() == c.msgpack.empty()) std::abort();
      if (c.ok()) {
        if (in.size() > 2048) std::abort();
        (void)anim::mpk::parse_request(c.msgpack, {});
      } else if (!nlohmann::json::accept(fx::error_reply_json(c.code, c.message))) {
        std::abort();
      }
    }
  }
  return 0;
}
