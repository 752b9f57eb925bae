// libFuzzer target for the Foxglove viewer's client op parser (text frames from any WebSocket
// client): every input gives exactly one of an op or an error, within the limits, and the
// status message the server would send back is valid JSON.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string_view>

#include "transports/foxglove/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  anim::foxglove::ParseLimits lim;
  lim.max_bytes = 4096;
  lim.max_items = 16;
  const auto r = anim::foxglove::parse_client_op(in, lim);
  if (r.op.has_value() == !r.error.empty()) std::abort();
  if (r.op) {
    if (r.op->subscriptions.size() > lim.max_items) std::abort();
    if (r.op->subscription_ids.size() > lim.max_items) std::abort();
    if (r.op->name.size() > 70) std::abort();
    const std::string st =
        anim::foxglove::status_json(anim::foxglove::Level::kError, "op \"" + r.op->name + "\"");
    if (!nlohmann::json::accept(st)) std::abort();
  } else {
    if (!nlohmann::json::accept(
            anim::foxglove::status_json(anim::foxglove::Level::kError, r.error)))
      std::abort();
  }
  return 0;
}
