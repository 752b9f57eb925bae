#include "runtime/train/collective.hpp"

#include <charconv>

namespace anim::train {

Status parse_store_address(const std::string& s, DistOptions* opts) {
  // The last colon separates the port, so a bare IPv6 address needs brackets: [::1]:29500.
  const auto colon = s.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == s.size())
    return error(Errc::kInvalidArgument, "--store '" + s + "': expected HOST:PORT");
  std::string host = s.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  const std::string port = s.substr(colon + 1);
  int p = 0;
  const auto [end, ec] = std::from_chars(port.data(), port.data() + port.size(), p);
  if (ec != std::errc() || end != port.data() + port.size() || p < 1 || p > 65535)
    return error(Errc::kInvalidArgument,
                 "--store '" + s + "': port must be a number from 1 to 65535");
  opts->store_host = host;
  opts->store_port = p;
  return Status::ok();
}

}  // namespace anim::train
