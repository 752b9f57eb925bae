#include <cerrno>
#include <cstring>

#include "transports/can/sim_bus.hpp"
#include "transports/can/socketcan_bus.hpp"

namespace anim::transports::can {

bool link_gone(int err) noexcept { return err == ENODEV || err == ENETDOWN || err == ENXIO; }

std::string describe_link_error(int err) {
  const char* name = err == ENODEV     ? "ENODEV"
                     : err == ENETDOWN ? "ENETDOWN"
                     : err == ENXIO    ? "ENXIO"
                                       : nullptr;
  const std::string text = std::strerror(err);
  return name != nullptr ? std::string(name) + " (" + text + ")" : text;
}

Result<std::unique_ptr<CanBus>> open_bus(std::string_view spec, const BusOptions& opts) {
  if (spec.substr(0, 4) == "sim:") {
    auto o = parse_sim_spec(spec.substr(4));
    if (!o) return o.status();
    auto b = SimBus::open(*o);
    if (!b) return b.status();
    return std::unique_ptr<CanBus>(std::move(*b));
  }
  std::string_view iface = spec;
  BusOptions bo = opts;
  if (spec.substr(0, 10) == "socketcan:") iface = spec.substr(10);
  if (const auto q = iface.find('?'); q != std::string_view::npos) {
    const std::string_view query = iface.substr(q + 1);
    iface = iface.substr(0, q);
    if (query == "fd=1")
      bo.fd_frames = true;
    else if (query != "fd=0")
      return error(Errc::kInvalidArgument,
                   "unknown SocketCAN option '" + std::string(query) + "' (known: fd=0, fd=1)");
  }
  if (iface.empty() || iface.find(':') != std::string_view::npos)
    return error(Errc::kInvalidArgument,
                 "bad CAN bus spec '" + std::string(spec) + "' (use sim:NAME or socketcan:IFACE)");
  auto b = SocketCanBus::open(std::string(iface), bo);
  if (!b) return b.status();
  return std::unique_ptr<CanBus>(std::move(*b));
}

}  // namespace anim::transports::can
