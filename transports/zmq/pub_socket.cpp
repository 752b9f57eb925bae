#include "transports/zmq/pub_socket.hpp"

#include <linux/futex.h>
#include <pthread.h>
#include <sched.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <cstring>

namespace anim::zmqt {
namespace {

// A record in the outbox: this header, the topic, the payload, padded to 8 bytes. A header
// with topic_len == kWrap means "continue at the start of the ring" (a record never wraps).
struct RecordHeader {
  uint32_t topic_len;
  uint32_t payload_len;
};
constexpr uint32_t kWrap = 0xffffffffu;
constexpr size_t pad8(size_t n) { return (n + 7) & ~size_t{7}; }

// The sender sleeps on wake_ with a plain futex: the kernel re-checks the value as it queues
// the waiter, so a bump between the sender's check and its sleep is never lost; the timeout is
// a backstop so a full outbox can never stay undrained.
void futex_wait(std::atomic<uint32_t>& word, uint32_t seen) noexcept {
  const timespec timeout{0, 10'000'000};
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word), FUTEX_WAIT_PRIVATE, seen, &timeout,
          nullptr, 0);
}
void futex_wake(std::atomic<uint32_t>& word) noexcept {
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(&word), FUTEX_WAKE_PRIVATE, 1, nullptr, nullptr,
          0);
}

}  // namespace

Result<std::unique_ptr<PubSocket>> PubSocket::bind(zmq::context_t& ctx, const PubParams& p) {
  if (Status st = check_bind(p.endpoint, p.security.curve(), p.security.allow_insecure_remote,
                             "[zmq] stream", nullptr);
      !st)
    return st;
  try {
    zmq::socket_t s(ctx, zmq::socket_type::pub);
    apply_server_security(s, p.security, "[zmq] stream");
    s.set(zmq::sockopt::linger, 0);
    s.set(zmq::sockopt::sndhwm, p.sndhwm);
    s.bind(p.endpoint);
    std::string ep = s.get(zmq::sockopt::last_endpoint);
    return std::unique_ptr<PubSocket>(
        new PubSocket(std::move(s), std::move(ep), p.outbox_bytes, p.sender_rt_priority));
  } catch (const zmq::error_t& e) {
    return error(Errc::kUnavailable, "stream socket: cannot bind " + p.endpoint + ": " + e.what() +
                                         " (change [zmq] stream in the config)");
  }
}

PubSocket::PubSocket(zmq::socket_t s, std::string ep, size_t outbox_bytes, int sender_rt_priority)
    : sock_(std::move(s)), endpoint_(std::move(ep)), sender_rt_priority_(sender_rt_priority) {
  size_t n = 4096;
  while (n < outbox_bytes) n *= 2;
  ring_ = std::make_unique<char[]>(n);
  mask_ = n - 1;
  th_ = std::thread([this] { run(); });
}

PubSocket::~PubSocket() {
  stop_.store(true);
  wake_.fetch_add(1);
  futex_wake(wake_);
  if (th_.joinable()) th_.join();
}

bool PubSocket::send(std::string_view topic, std::string_view payload) noexcept {
  const size_t cap = mask_ + 1;
  const size_t need = sizeof(RecordHeader) + pad8(topic.size() + payload.size());
  const uint64_t h = head_.load(std::memory_order_relaxed);
  const uint64_t t = tail_.load(std::memory_order_acquire);
  const size_t at = static_cast<size_t>(h & mask_);
  // A record that does not fit before the end starts at 0; the rest of the ring is skipped.
  const size_t skip = at + need > cap ? cap - at : 0;
  if (need > cap / 2 || (h - t) + skip + need > cap) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    if (sender_waiting_.load(std::memory_order_seq_cst)) futex_wake(wake_);  // drain it
    return false;
  }
  uint64_t w = h;
  if (skip > 0) {
    const RecordHeader wrap{kWrap, 0};
    std::memcpy(&ring_[at], &wrap, sizeof wrap);  // at is 8-aligned: a header always fits
    w += skip;
  }
  char* p = &ring_[static_cast<size_t>(w & mask_)];
  const RecordHeader rh{static_cast<uint32_t>(topic.size()), static_cast<uint32_t>(payload.size())};
  std::memcpy(p, &rh, sizeof rh);
  if (!topic.empty()) std::memcpy(p + sizeof rh, topic.data(), topic.size());
  if (!payload.empty()) std::memcpy(p + sizeof rh + topic.size(), payload.data(), payload.size());
  head_.store(w + need, std::memory_order_release);  // publishes the record to the sender
  sent_.fetch_add(1, std::memory_order_relaxed);
  // Dekker with the sender's sender_waiting_ store and re-check (both seq_cst): either it sees
  // this record before sleeping, or this sees it waiting and wakes it.
  wake_.fetch_add(1, std::memory_order_seq_cst);
  if (sender_waiting_.load(std::memory_order_seq_cst)) futex_wake(wake_);
  return true;
}

bool PubSocket::pop_and_send() noexcept {
  uint64_t t = tail_.load(std::memory_order_relaxed);
  if (t == head_.load(std::memory_order_acquire)) return false;
  RecordHeader rh{};
  std::memcpy(&rh, &ring_[static_cast<size_t>(t & mask_)], sizeof rh);
  if (rh.topic_len == kWrap) {
    t += (mask_ + 1) - static_cast<size_t>(t & mask_);
    std::memcpy(&rh, &ring_[static_cast<size_t>(t & mask_)], sizeof rh);
  }
  const char* p = &ring_[static_cast<size_t>(t & mask_)] + sizeof rh;
  try {
    if (sock_.send(zmq::buffer(p, rh.topic_len),
                   zmq::send_flags::sndmore | zmq::send_flags::dontwait))
      // Once the first part is queued the second always is (ZMQ multipart is atomic).
      sock_.send(zmq::buffer(p + rh.topic_len, rh.payload_len), zmq::send_flags::dontwait);
  } catch (const zmq::error_t&) {
    // Not EAGAIN (that returns empty): e.g. ETERM at shutdown. The message is gone either way.
  }
  tail_.store(t + sizeof rh + pad8(rh.topic_len + rh.payload_len), std::memory_order_release);
  return true;
}

void PubSocket::run() noexcept {
  if (sender_rt_priority_ > 0) {
    sched_param sp{};
    sp.sched_priority = sender_rt_priority_;
    (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);  // else normal scheduling
  }
  for (;;) {
    const uint32_t seen = wake_.load(std::memory_order_seq_cst);
    while (pop_and_send()) {
    }
    if (stop_.load()) break;
    sender_waiting_.store(true, std::memory_order_seq_cst);
    if (tail_.load(std::memory_order_relaxed) == head_.load(std::memory_order_seq_cst))
      futex_wait(wake_, seen);
    sender_waiting_.store(false, std::memory_order_relaxed);
  }
  while (pop_and_send()) {  // what was queued before stop
  }
}

}  // namespace anim::zmqt
