#include "runtime/app/motiond/sd_notify.hpp"

#include <cstdlib>
#include <cstring>

#ifdef ANIM_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#else
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>
#endif

namespace anim::motiond {

#ifdef ANIM_HAVE_SYSTEMD
void notify(const std::string& state) { sd_notify(0, state.c_str()); }
uint64_t watchdog_usec() {
  uint64_t us = 0;
  return sd_watchdog_enabled(0, &us) > 0 ? us : 0;
}
#else
void notify(const std::string& state) {
  const char* path = std::getenv("NOTIFY_SOCKET");
  if (!path || !*path) return;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const size_t n = std::strlen(path);
  if (n >= sizeof(addr.sun_path)) return;
  std::memcpy(addr.sun_path, path, n);
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';  // abstract namespace
  const int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return;
  sendto(fd, state.data(), state.size(), MSG_NOSIGNAL, reinterpret_cast<sockaddr*>(&addr),
         static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + n));
  close(fd);
}
uint64_t watchdog_usec() {
  const char* w = std::getenv("WATCHDOG_USEC");
  return w ? std::strtoull(w, nullptr, 10) : 0;
}
#endif

}  // namespace anim::motiond
