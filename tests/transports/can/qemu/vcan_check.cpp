// Checks SocketCanBus against a real kernel CAN stack. Our build machines have no AF_CAN, so
// run_vcan_qemu.sh boots a Debian kernel under qemu whose init loads can, can_raw and vcan,
// prepares the interfaces below and runs this program as root:
//   vcan0  CAN FD capable (vcan's default MTU 72)
//   vcan1  classic only (MTU 16)
//   vcan2  behind a slow tbf qdisc, so writes really fail with ENOBUFS
//   vcan3  taken down and up again here (ENETDOWN)
// Prints one "PASS|FAIL|SKIP <check>" line per check and finally "VCAN_CHECK: PASS" or
// "VCAN_CHECK: FAIL"; the exit code is 0 only when nothing failed.
//
// Usage: vcan_check [--canplayer PATH] [--candump PATH] [--tmp DIR] [--no-tbf]
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "transports/can/candump.hpp"
#include "transports/can/socketcan_bus.hpp"

using namespace anim::transports::can;
using namespace std::chrono_literals;

namespace {

int g_failed = 0;

void report(bool ok, const char* check, const std::string& why = {}) {
  if (ok) {
    std::printf("PASS %s%s%s\n", check, why.empty() ? "" : ": ", why.c_str());
  } else {
    ++g_failed;
    std::printf("FAIL %s: %s\n", check, why.c_str());
  }
  std::fflush(stdout);
}

void skip(const char* check, const std::string& why) {
  std::printf("SKIP %s: %s\n", check, why.c_str());
  std::fflush(stdout);
}

std::unique_ptr<SocketCanBus> open_or_report(const char* check, const std::string& iface,
                                             BusOptions o = {}) {
  auto b = SocketCanBus::open(iface, o);
  if (!b) {
    report(false, check, "open " + iface + ": " + b.message());
    return nullptr;
  }
  return std::move(*b);
}

// Frames until n arrived or `quiet` passed without one.
std::vector<CanFrame> collect(CanBus& b, std::size_t n, std::chrono::milliseconds quiet = 300ms) {
  std::vector<CanFrame> out;
  while (out.size() < n) {
    CanFrame f;
    if (b.receive(f, nullptr)) {
      out.push_back(f);
      continue;
    }
    if (!b.wait(quiet)) break;
  }
  return out;
}

CanFrame frame(std::uint32_t id, std::initializer_list<std::uint8_t> bytes) {
  CanFrame f;
  f.id = id;
  for (auto v : bytes) f.data[f.len++] = v;
  return f;
}

CanFrame fd_frame(std::uint32_t id, std::uint8_t len, std::uint8_t seed) {
  CanFrame f;
  f.id = id;
  f.fd = true;
  f.fd_flags = kFdBrs;
  f.len = len;
  for (std::uint8_t i = 0; i < len; ++i) f.data[i] = static_cast<std::uint8_t>(seed + i);
  return f;
}

std::string show(const std::vector<CanFrame>& v) {
  std::string s;
  for (const auto& f : v) s += format_frame(f) + " ";
  return s;
}

// A plain CAN_RAW socket, to inject frames (error frames included) like a driver would.
int raw_socket(const char* iface) {
  const int s = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (s < 0) return -1;
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, IFNAMSIZ, "%s", iface);
  sockaddr_can a{};
  a.can_family = AF_CAN;
  if (::ioctl(s, SIOCGIFINDEX, &ifr) != 0) {
    ::close(s);
    return -1;
  }
  a.can_ifindex = ifr.ifr_ifindex;
  if (::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(s);
    return -1;
  }
  return s;
}

// Writes an error frame; retries while the TX queue is full (vcan2's qdisc). Returns errno or 0.
int inject(int s, std::uint32_t err_class, std::uint8_t d1 = 0) {
  can_frame k{};
  k.can_id = CAN_ERR_FLAG | err_class;
  k.len = CAN_ERR_DLC;
  k.data[1] = d1;
  for (int i = 0; i < 3000; ++i) {
    if (::write(s, &k, sizeof k) == static_cast<ssize_t>(sizeof k)) return 0;
    if (errno != ENOBUFS && errno != EAGAIN) return errno;
    std::this_thread::sleep_for(1ms);
  }
  return ETIMEDOUT;
}

bool set_up(const char* iface, bool up) {
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  if (s < 0) return false;
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, IFNAMSIZ, "%s", iface);
  bool ok = ::ioctl(s, SIOCGIFFLAGS, &ifr) == 0;
  if (ok) {
    if (up)
      ifr.ifr_flags = static_cast<short>(ifr.ifr_flags | IFF_UP);
    else
      ifr.ifr_flags = static_cast<short>(ifr.ifr_flags & ~IFF_UP);
    ok = ::ioctl(s, SIOCSIFFLAGS, &ifr) == 0;
  }
  ::close(s);
  return ok;
}

// Runs argv with stdout to `out` (if given); returns the child's pid (0 on failure).
pid_t spawn(const std::vector<std::string>& args, const std::string& out = {}) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid < 0 ? 0 : pid;
  if (!out.empty()) {
    const int fd = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) ::dup2(fd, 1);
  }
  std::vector<char*> v;
  for (const auto& a : args) v.push_back(const_cast<char*>(a.c_str()));
  v.push_back(nullptr);
  ::execv(v[0], v.data());
  ::_exit(127);
}

int wait_child(pid_t pid, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  int st = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (::waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
    std::this_thread::sleep_for(10ms);
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &st, 0);
  return -1;
}

void check_open() {
  auto b = open_bus("socketcan:vcan0");
  report(static_cast<bool>(b), "open-spec", b ? "socketcan:vcan0" : b.message());
  auto m = SocketCanBus::open("nosuch0", {});
  report(!m && m.message().find("no such interface") != std::string::npos, "missing-interface",
         m ? "opened?" : m.message());
}

void check_classic() {
  auto a = open_or_report("classic", "vcan0");
  auto b = open_or_report("classic", "vcan0");
  if (!a || !b) return;
  const std::vector<CanFrame> sent = {
      frame(0x001, {0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}),  // MIT zero command
      frame(0x002, {0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC}),  // enter motor mode
      frame(kEffFlag | 0x1ABCDE12, {1, 2, 3}),
      frame(kRtrFlag | 0x7FF, {}),
      frame(0x100, {}),
  };
  const std::size_t n = a->send(sent);
  const auto got = collect(*b, sent.size());
  report(n == sent.size() && got == sent, "classic-roundtrip",
         "sent " + std::to_string(n) + ", got " + show(got));
  CanFrame f;
  report(!a->receive(f, nullptr), "no-own-echo", "sender does not read its own frames");
  BusOptions own;
  own.receive_own = true;
  auto c = open_or_report("receive-own", "vcan0", own);
  if (!c) return;
  c->send(sent[0]);
  const auto echo = collect(*c, 1);
  report(echo.size() == 1 && echo[0] == sent[0], "receive-own", show(echo));
  (void)collect(*b, 10, 50ms);
}

void check_fd() {
  BusOptions fdo;
  fdo.fd_frames = true;
  auto a = open_or_report("canfd", "vcan0", fdo);
  auto r = open_or_report("canfd", "vcan0", fdo);
  auto classic = open_or_report("canfd", "vcan0");
  if (!a || !r || !classic) return;
  const std::vector<CanFrame> sent = {fd_frame(0x123, 64, 1), fd_frame(kEffFlag | 0x42, 12, 9),
                                      frame(0x124, {5, 6})};
  const std::size_t n = a->send(sent);
  const auto got = collect(*r, sent.size());
  report(n == 3 && got == sent, "canfd-roundtrip", show(got));
  const auto cl = collect(*classic, 3);
  report(cl.size() == 1 && cl[0] == sent[2], "canfd-not-to-classic-socket",
         "classic socket got " + show(cl));
  auto refused = SocketCanBus::open("vcan1", fdo);
  report(!refused && refused.message().find("MTU 16") != std::string::npos,
         "canfd-refused-on-classic-mtu", refused ? "opened?" : refused.message());
  CanFrame f = fd_frame(0x1, 8, 0);
  const std::size_t n2 = classic->send(f);
  report(n2 == 0 && classic->stats().tx_dropped == 1, "fd-frame-on-classic-bus-dropped",
         "errno " + std::to_string(classic->stats().last_errno));
}

void check_errors() {
  auto b = open_or_report("error-frames", "vcan0");
  BusOptions quiet;
  quiet.receive_errors = false;
  auto q = open_or_report("error-frames", "vcan0", quiet);
  const int inj = raw_socket("vcan0");
  if (!b || !q || inj < 0) {
    if (inj < 0) report(false, "error-frames", "raw injector socket failed");
    return;
  }
  auto step = [&](std::uint32_t cls, std::uint8_t d1, BusState want, const char* what) {
    const int e = inject(inj, cls, d1);
    const auto got = collect(*b, 1);
    const bool ok = e == 0 && got.size() == 1 && got[0].error() && b->state() == want;
    report(ok, what,
           "state " + std::string(to_string(b->state())) + (e ? " inject errno " : "") +
               (e ? std::strerror(e) : ""));
  };
  step(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_WARNING, BusState::kWarning, "error-frame-warning");
  step(CAN_ERR_CRTL, CAN_ERR_CRTL_TX_PASSIVE, BusState::kPassive, "error-frame-passive");
  step(CAN_ERR_BUSOFF, 0, BusState::kBusOff, "error-frame-bus-off");
  report(b->stats().bus_off_events == 1 && b->stats().bus_off, "bus-off-reported",
         "bus_off_events " + std::to_string(b->stats().bus_off_events));
  step(CAN_ERR_RESTARTED, 0, BusState::kActive, "error-frame-restarted");
  // Classes outside our mask (protocol violations flood on a bad bus) are filtered by the kernel.
  (void)inject(inj, CAN_ERR_PROT, 0);
  report(collect(*b, 1, 100ms).empty(), "error-mask-filters-protocol-errors");
  report(collect(*q, 10, 100ms).empty(), "no-error-frames-unless-subscribed");
  ::close(inj);
}

void check_enobufs() {
  // vcan2 sits behind `tbf rate 20kbit`: the qdisc holds a few frames and the kernel answers
  // further writes with ENOBUFS, like a real controller whose TX queue is full.
  auto a = open_or_report("enobufs", "vcan2");
  auto r = open_or_report("enobufs", "vcan2");
  if (!a || !r) return;
  constexpr std::uint32_t kJoints = 29;
  constexpr int kRounds = 40;
  std::vector<CanFrame> batch(kJoints);
  std::size_t handed = 0;
  std::size_t max_pending = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < kRounds; ++k) {
    for (std::uint32_t j = 0; j < kJoints; ++j)
      batch[j] = frame(1 + j, {static_cast<std::uint8_t>(k), static_cast<std::uint8_t>(j)});
    handed += a->send(batch);
    max_pending = std::max(max_pending, a->pending());
  }
  const double send_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  const auto st = a->stats();
  report(st.tx_coalesced > 0 && st.last_errno == ENOBUFS && max_pending <= kJoints,
         "enobufs-coalesces",
         "handed " + std::to_string(handed) + " of " + std::to_string(kJoints * kRounds) +
             ", coalesced " + std::to_string(st.tx_coalesced) + ", max pending " +
             std::to_string(max_pending) + ", last errno " + std::strerror(st.last_errno) + ", " +
             std::to_string(send_ms) + " ms for all sends");
  report(send_ms < 1000.0, "enobufs-never-blocks", std::to_string(send_ms) + " ms");
  // Drain: retry the queue until empty (bounded), collecting what arrives.
  std::vector<CanFrame> got;
  for (int i = 0; i < 2000 && a->pending() > 0; ++i) {
    a->flush();
    CanFrame f;
    while (r->receive(f, nullptr)) got.push_back(f);
    r->wait(5ms);
  }
  const auto rest = collect(*r, 100000, 500ms);
  got.insert(got.end(), rest.begin(), rest.end());
  std::map<std::uint32_t, int> last;
  bool ordered = true;
  for (const auto& f : got) {
    const auto id = f.arbitration_id();
    const int v = f.data[0];
    if (last.count(id) && v <= last[id]) ordered = false;
    last[id] = v;
  }
  bool latest = last.size() == kJoints;
  for (const auto& [id, v] : last) latest = latest && v == kRounds - 1;
  report(a->pending() == 0 && latest && ordered, "enobufs-latest-wins",
         "received " + std::to_string(got.size()) + " frames; every joint's last frame is round " +
             std::to_string(kRounds - 1) + ": " + (latest ? "yes" : "no") +
             ", per-id order kept: " + (ordered ? "yes" : "no"));
  // Bus-off while commands are queued: they are stale and must not go out later.
  for (int k = 100; k < 110; ++k) {
    for (std::uint32_t j = 0; j < kJoints; ++j)
      batch[j] = frame(1 + j, {static_cast<std::uint8_t>(k), static_cast<std::uint8_t>(j)});
    a->send(batch);
  }
  const std::size_t queued = a->pending();
  const auto dropped0 = a->stats().tx_dropped;
  const int inj = raw_socket("vcan2");
  const int e = inj >= 0 ? inject(inj, CAN_ERR_BUSOFF) : EBADF;
  bool saw = false;
  for (int i = 0; i < 400 && !saw; ++i) {
    CanFrame f;
    while (a->receive(f, nullptr)) saw = saw || f.error();
    if (!saw) a->wait(10ms);
  }
  report(queued > 0 && e == 0 && saw && a->pending() == 0 &&
             a->stats().tx_dropped == dropped0 + queued,
         "bus-off-discards-queued-commands",
         std::to_string(queued) + " queued, dropped " +
             std::to_string(a->stats().tx_dropped - dropped0) + " at bus-off");
  if (inj >= 0) ::close(inj);
  (void)collect(*r, 100000, 300ms);
}

void check_netdown() {
  auto a = open_or_report("netdown", "vcan3");
  if (!a) return;
  if (!set_up("vcan3", false)) {
    report(false, "netdown", std::string("SIOCSIFFLAGS: ") + std::strerror(errno));
    return;
  }
  const std::size_t n = a->send(frame(0x10, {1}));
  const auto st = a->stats();
  report(n == 0 && st.tx_dropped == 1 && st.last_errno == ENETDOWN && a->pending() == 0,
         "netdown-counts-drop", std::string("errno ") + std::strerror(st.last_errno));
  set_up("vcan3", true);
  report(a->send(frame(0x10, {2})) == 1, "netdown-recovers");
}

void check_canplayer(const std::string& canplayer, const std::string& tmp) {
  if (canplayer.empty() || ::access(canplayer.c_str(), X_OK) != 0) {
    skip("canplayer", "no canplayer binary given");
    return;
  }
  BusOptions fdo;
  fdo.fd_frames = true;
  auto r = open_or_report("canplayer", "vcan0", fdo);
  if (!r) return;
  const std::string path = tmp + "/ours.log";
  std::vector<CanFrame> frames = {frame(0x001, {0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}),
                                  frame(kEffFlag | 0x12345678, {0xAA}), frame(kRtrFlag | 0x55, {}),
                                  fd_frame(0x321, 64, 3), frame(0x7FF, {})};
  CandumpWriter w;
  if (auto s = w.open(path); !s) {
    report(false, "canplayer", s.message());
    return;
  }
  std::int64_t t = 1'700'000'000'000'000'000LL;
  for (const auto& f : frames) {
    w.write(t, "can0", f);
    t += 2'000'000;
  }
  if (auto s = w.close(); !s) {
    report(false, "canplayer", s.message());
    return;
  }
  const pid_t pid = spawn({canplayer, "-I", path, "vcan0=can0"});
  const int rc = pid ? wait_child(pid, 10s) : -2;
  const auto got = collect(*r, frames.size());
  report(rc == 0 && got == frames, "canplayer-plays-our-log",
         "canplayer rc " + std::to_string(rc) + ", got " + show(got));
}

void check_candump(const std::string& candump, const std::string& tmp) {
  if (candump.empty() || ::access(candump.c_str(), X_OK) != 0) {
    skip("candump", "no candump binary given");
    return;
  }
  BusOptions fdo;
  fdo.fd_frames = true;
  auto a = open_or_report("candump", "vcan0", fdo);
  if (!a) return;
  const std::string path = tmp + "/candump.log";
  std::vector<CanFrame> frames = {frame(0x0AB, {1, 2, 3, 4}), frame(kEffFlag | 0x1FFFFFFF, {}),
                                  fd_frame(0x42, 20, 7)};
  // candump binds after it starts: send a probe frame until it shows up in the log (bounded),
  // then our frames, then stop candump with SIGINT once all of them were written.
  const pid_t pid = spawn({candump, "-L", "vcan0"}, path);
  const CanFrame probe = frame(0x7AA, {0xEE});
  auto lines = [&] {
    auto l = read_candump_file(path);
    return l ? l->size() : 0;
  };
  bool bound = false;
  for (int i = 0; i < 200 && pid && !bound; ++i) {
    a->send(probe);
    std::this_thread::sleep_for(50ms);
    bound = lines() > 0;
  }
  const std::size_t before = lines();
  for (const auto& f : frames) a->send(f);
  for (int i = 0; i < 200 && lines() < before + frames.size(); ++i)
    std::this_thread::sleep_for(50ms);
  if (pid) ::kill(pid, SIGINT);
  const int rc = pid ? wait_child(pid, 10s) : -2;
  auto log = read_candump_file(path);
  std::vector<CanFrame> got;
  bool iface_ok = true;
  if (log)
    for (const auto& e : *log) {
      if (e.frame == probe) continue;
      got.push_back(e.frame);
      iface_ok = iface_ok && e.iface == "vcan0";
    }
  report(bound && log && iface_ok && got == frames, "candump-log-reads-back",
         "candump rc " + std::to_string(rc) + ", " + (log ? show(got) : log.message()));
}

}  // namespace

int main(int argc, char** argv) {
  std::string canplayer, candump, tmp = "/tmp";
  bool tbf = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--canplayer" && i + 1 < argc)
      canplayer = argv[++i];
    else if (a == "--candump" && i + 1 < argc)
      candump = argv[++i];
    else if (a == "--tmp" && i + 1 < argc)
      tmp = argv[++i];
    else if (a == "--no-tbf")
      tbf = false;
    else {
      std::fprintf(stderr, "vcan_check: unknown argument '%s'\n", a.c_str());
      return 2;
    }
  }
  check_open();
  check_classic();
  check_fd();
  check_errors();
  if (tbf)
    check_enobufs();
  else
    skip("enobufs", "no tbf qdisc on vcan2 (tc missing)");
  check_netdown();
  check_canplayer(canplayer, tmp);
  check_candump(candump, tmp);
  std::printf("VCAN_CHECK: %s (%d failed)\n", g_failed ? "FAIL" : "PASS", g_failed);
  return g_failed ? 1 : 0;
}
