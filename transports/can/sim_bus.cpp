#include "transports/can/sim_bus.hpp"

#include <arpa/inet.h>
#include <dirent.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <cstring>

#include "runtime/core/clock.hpp"

namespace anim::transports::can {

namespace {

constexpr std::uint32_t kMagic = 0x324E4341;  // "ACN2"
constexpr std::size_t kHeader = 32;           // magic, sender, seq, t_mono, t_wall
constexpr std::size_t kMaxFramesPerDatagram = 64;
constexpr std::size_t kRingCapacity = 8192;

void put32(std::uint8_t* p, std::uint32_t v) { std::memcpy(p, &v, 4); }
void put64(std::uint8_t* p, std::uint64_t v) { std::memcpy(p, &v, 8); }
std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}
std::uint64_t get64(const std::uint8_t* p) {
  std::uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

bool valid_name(std::string_view n) {
  if (n.empty() || n.size() > 32) return false;
  return std::all_of(n.begin(), n.end(),
                     [](char c) {
                       return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                              (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
                     }) &&
         n != "." && n != "..";
}

std::string base_dir(const SimBusOptions& o) {
  if (!o.dir.empty()) return o.dir;
  if (const char* e = std::getenv("ANIM_SIMCAN_DIR"); e != nullptr && *e != '\0') return e;
  return "/tmp/anim-simcan-" + std::to_string(::getuid());
}

Status make_dir(const std::string& d) {
  if (::mkdir(d.c_str(), 0700) == 0 || errno == EEXIST) return Status::ok();
  return error(Errc::kIoError,
               "simulated CAN bus: cannot create directory '" + d + "': " + std::strerror(errno));
}

std::atomic<std::uint32_t> g_counter{0};

}  // namespace

std::int64_t now_mono_ns() noexcept { return mono_now_ns(); }
std::int64_t now_wall_ns() noexcept { return wall_now_ns(); }

Result<SimBusOptions> parse_sim_spec(std::string_view spec) {
  SimBusOptions o;
  const auto q = spec.find('?');
  o.name = std::string(spec.substr(0, q));
  if (!valid_name(o.name))
    return error(Errc::kInvalidArgument,
                 "simulated CAN bus name '" + o.name + "' must be 1-32 chars of [A-Za-z0-9_.-]");
  if (q == std::string_view::npos) return o;
  std::string_view rest = spec.substr(q + 1);
  while (!rest.empty()) {
    const auto amp = rest.find('&');
    const std::string_view kv = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    const auto eq = kv.find('=');
    if (eq == std::string_view::npos)
      return error(Errc::kInvalidArgument,
                   "sim bus option '" + std::string(kv) + "' needs key=value");
    const std::string key(kv.substr(0, eq));
    const std::string val(kv.substr(eq + 1));
    char* end = nullptr;
    if (key == "loss") {
      o.loss = std::strtod(val.c_str(), &end);
      if (*end != '\0' || !(o.loss >= 0.0 && o.loss <= 1.0))
        return error(Errc::kInvalidArgument, "sim bus loss must be in [0,1], got '" + val + "'");
    } else if (key == "latency_us") {
      const long long us = std::strtoll(val.c_str(), &end, 10);
      if (*end != '\0' || us < 0 || us > 10'000'000)
        return error(Errc::kInvalidArgument,
                     "sim bus latency_us must be 0..1e7, got '" + val + "'");
      o.latency_ns = us * 1000;
    } else if (key == "seed") {
      o.seed = std::strtoull(val.c_str(), &end, 10);
      if (*end != '\0') return error(Errc::kInvalidArgument, "sim bus seed must be an integer");
    } else if (key == "dir") {
      o.dir = val;
    } else {
      return error(Errc::kInvalidArgument,
                   "unknown sim bus option '" + key + "' (known: loss, latency_us, seed, dir)");
    }
  }
  return o;
}

Result<std::unique_ptr<SimBus>> SimBus::open(const SimBusOptions& opts) {
  if (!valid_name(opts.name))
    return error(Errc::kInvalidArgument,
                 "simulated CAN bus name '" + opts.name + "' must be 1-32 chars of [A-Za-z0-9_.-]");
  std::unique_ptr<SimBus> b(new SimBus(opts));
  const std::string base = base_dir(opts);
  if (auto s = make_dir(base); !s) return s;
  b->dir_ = base + "/" + opts.name;
  if (auto s = make_dir(b->dir_); !s) return s;
  const std::uint32_t n = g_counter.fetch_add(1);
  b->sender_id_ = (static_cast<std::uint32_t>(::getpid()) << 8) ^ n;
  b->sock_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (b->sock_ < 0)
    return error(Errc::kIoError, std::string("simulated CAN bus: socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t alen = sizeof addr;
  if (::bind(b->sock_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
      ::getsockname(b->sock_, reinterpret_cast<sockaddr*>(&addr), &alen) != 0)
    return error(Errc::kIoError,
                 std::string("simulated CAN bus: bind 127.0.0.1: ") + std::strerror(errno));
  b->self_file_ = std::to_string(::getpid()) + "-" + std::to_string(n) + "-" +
                  std::to_string(ntohs(addr.sin_port)) + ".member";
  b->self_path_ = b->dir_ + "/" + b->self_file_;
  {
    const int fd = ::open(b->self_path_.c_str(), O_CREAT | O_WRONLY | O_CLOEXEC, 0600);
    if (fd < 0)
      return error(Errc::kIoError, "simulated CAN bus: cannot register '" + b->self_path_ +
                                       "': " + std::strerror(errno));
    ::close(fd);
  }
  int rcv = 4 << 20;  // large queue: a receiver that is briefly descheduled must not lose frames
  ::setsockopt(b->sock_, SOL_SOCKET, SO_RCVBUF, &rcv, sizeof rcv);
  b->rng_ = opts.seed * 0x9E3779B97F4A7C15ULL + 1;
  b->txbuf_.resize(kHeader + kMaxFramesPerDatagram * 72);
  b->rxbuf_.resize(kHeader + kMaxFramesPerDatagram * 72 + 64);
  b->ring_.resize(kRingCapacity);
  b->stats_.state = "ok";
  b->rescan();
  return b;
}

SimBus::~SimBus() {
  if (sock_ >= 0) {
    ::close(sock_);
    ::unlink(self_path_.c_str());
  }
}

void SimBus::rescan() noexcept {
  struct stat st {};
  if (::stat(dir_.c_str(), &st) == 0)
    dir_mtime_ns_ =
        static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  peers_.clear();
  DIR* d = ::opendir(dir_.c_str());
  if (d == nullptr) return;
  while (dirent* e = ::readdir(d)) {
    const std::string_view n(e->d_name);
    if (n.size() < 8 || n.substr(n.size() - 7) != ".member" || n == self_file_) continue;
    // "<pid>-<n>-<port>.member"
    const std::string name(n);
    unsigned long pid = 0, idx = 0, port = 0;
    if (std::sscanf(name.c_str(), "%lu-%lu-%lu.member", &pid, &idx, &port) != 3 || port == 0 ||
        port > 65535)
      continue;
    if (::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      ::unlink((dir_ + "/" + name).c_str());  // left behind by a crashed member
      continue;
    }
    Peer p;
    p.file = name;
    p.addr.sin_family = AF_INET;
    p.addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    p.addr.sin_port = htons(static_cast<std::uint16_t>(port));
    peers_.push_back(std::move(p));
  }
  ::closedir(d);
  // Deterministic order keeps tests reproducible.
  std::sort(peers_.begin(), peers_.end(),
            [](const Peer& a, const Peer& b) { return a.file < b.file; });
}

void SimBus::rescan_if_changed() noexcept {
  struct stat st {};
  if (::stat(dir_.c_str(), &st) != 0) return;
  const std::int64_t m =
      static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1'000'000'000 + st.st_mtim.tv_nsec;
  if (m != dir_mtime_ns_) rescan();
}

std::size_t SimBus::peer_count() noexcept {
  rescan();
  return peers_.size();
}

bool SimBus::next_loss() noexcept {
  if (opts_.loss <= 0.0) return false;
  // splitmix64: cheap, seeded, identical on every platform.
  std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * (1.0 / 9007199254740992.0) < opts_.loss;
}

std::size_t SimBus::send(std::span<const CanFrame> frames) noexcept {
  if (sock_ < 0) return 0;
  if (stats_.link_errno != 0) {
    stats_.tx_dropped += frames.size();
    return 0;
  }
  rescan_if_changed();
  std::size_t offset = 0;
  bool any_peer_ok = peers_.empty();
  while (offset < frames.size()) {
    const std::size_t n = std::min(kMaxFramesPerDatagram, frames.size() - offset);
    const std::uint64_t first_seq = tx_seq_;
    tx_seq_ += n;
    const std::int64_t t = now_mono_ns();
    const std::int64_t t_wall = now_wall_ns();
    for (std::size_t pi = 0; pi < peers_.size();) {
      Peer& peer = peers_[pi];
      std::uint8_t* p = txbuf_.data();
      put32(p, kMagic);
      put32(p + 4, sender_id_);
      put64(p + 8, first_seq);
      put64(p + 16, static_cast<std::uint64_t>(t));
      put64(p + 24, static_cast<std::uint64_t>(t_wall));
      std::size_t len = kHeader;
      std::uint16_t count = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const CanFrame& f = frames[offset + i];
        // Lost frames leave a hole in the sequence the receiver can count.
        if (next_loss()) {
          ++stats_.tx_dropped;
          continue;
        }
        const std::uint8_t flen = f.len > 64 ? 64 : f.len;
        put32(p + len, f.id);
        p[len + 4] = flen;
        p[len + 5] = f.fd ? 1 : 0;
        p[len + 6] = f.fd_flags;
        p[len + 7] = static_cast<std::uint8_t>(i);  // index in batch -> seq = first_seq + i
        std::memcpy(p + len + 8, f.data.data(), flen);
        len += 8 + flen;
        ++count;
      }
      if (count == 0) {
        ++pi;
        continue;
      }
      const ssize_t r = ::sendto(sock_, p, len, MSG_DONTWAIT | MSG_NOSIGNAL,
                                 reinterpret_cast<const sockaddr*>(&peer.addr), sizeof peer.addr);
      if (r >= 0) {
        any_peer_ok = true;
        ++pi;
        continue;
      }
      const int err = errno;
      stats_.last_errno = err;
      if (err == ECONNREFUSED) {  // ICMP from an earlier datagram: the member is gone
        peers_.erase(peers_.begin() + static_cast<std::ptrdiff_t>(pi));
        continue;
      }
      stats_.tx_dropped += count;  // EAGAIN: our send buffer is full; never wait
      ++pi;
    }
    offset += n;
  }
  stats_.tx_frames += frames.size();
  return any_peer_ok ? frames.size() : 0;
}

void SimBus::drain_socket() noexcept {
  while (ring_size_ + kMaxFramesPerDatagram <= ring_.size()) {
    const ssize_t r = ::recv(sock_, rxbuf_.data(), rxbuf_.size(), MSG_DONTWAIT);
    if (r < 0) return;
    const auto n = static_cast<std::size_t>(r);
    if (n < kHeader || get32(rxbuf_.data()) != kMagic) continue;
    const std::uint8_t* p = rxbuf_.data();
    const std::uint32_t sender = get32(p + 4);
    const std::uint64_t first_seq = get64(p + 8);
    const auto t_sent = static_cast<std::int64_t>(get64(p + 16));
    const auto t_sent_wall = static_cast<std::int64_t>(get64(p + 24));
    const std::int64_t t_mono = now_mono_ns();
    const std::int64_t t_wall = now_wall_ns();
    auto it = std::find_if(next_seq_.begin(), next_seq_.end(),
                           [&](const auto& e) { return e.first == sender; });
    if (it == next_seq_.end()) {
      next_seq_.emplace_back(sender, first_seq);
      it = next_seq_.end() - 1;
    }
    std::size_t off = kHeader;
    while (off + 8 <= n) {
      const std::uint8_t flen = p[off + 4];
      if (flen > 64 || off + 8 + flen > n) break;
      Pending& slot = ring_[(ring_head_ + ring_size_) % ring_.size()];
      slot.frame = CanFrame{};
      slot.frame.id = get32(p + off);
      slot.frame.len = flen;
      slot.frame.fd = p[off + 5] != 0;
      slot.frame.fd_flags = p[off + 6];
      std::memcpy(slot.frame.data.data(), p + off + 8, flen);
      const std::uint64_t seq = first_seq + p[off + 7];
      if (seq > it->second) stats_.rx_gaps += seq - it->second;
      it->second = seq + 1;
      slot.meta.t_wall_ns = t_wall + opts_.latency_ns;
      slot.meta.t_mono_ns = std::max(t_mono, t_sent + opts_.latency_ns);
      slot.meta.t_sent_mono_ns = t_sent;
      slot.meta.t_sent_wall_ns = t_sent_wall;
      ++ring_size_;
      off += 8 + flen;
    }
  }
}

bool SimBus::receive(CanFrame& out, RxMeta* meta) noexcept {
  if (sock_ < 0) return false;
  if (ring_size_ == 0 || opts_.latency_ns > 0) drain_socket();
  if (ring_size_ == 0) return false;
  const Pending& head = ring_[ring_head_];
  if (opts_.latency_ns > 0 && now_mono_ns() < head.meta.t_mono_ns) return false;
  out = head.frame;
  if (meta != nullptr) *meta = head.meta;
  ring_head_ = (ring_head_ + 1) % ring_.size();
  --ring_size_;
  ++stats_.rx_frames;
  return true;
}

bool SimBus::wait(std::chrono::microseconds timeout) noexcept {
  std::int64_t wait_ns = timeout.count() * 1000;
  if (ring_size_ > 0) {
    const std::int64_t due = ring_[ring_head_].meta.t_mono_ns - now_mono_ns();
    if (opts_.latency_ns == 0 || due <= 0) return true;
    wait_ns = std::min(wait_ns, due);
  }
  pollfd pfd{sock_, POLLIN, 0};
  timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000),
              static_cast<long>(wait_ns % 1'000'000'000)};
  const int r = ::ppoll(&pfd, 1, &ts, nullptr);
  if (r > 0) return true;
  return ring_size_ > 0 && now_mono_ns() >= ring_[ring_head_].meta.t_mono_ns;
}

BusStats SimBus::stats() const { return stats_; }

}  // namespace anim::transports::can
