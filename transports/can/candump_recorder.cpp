#include "transports/can/candump_recorder.hpp"

#include <chrono>

#include "runtime/core/clock.hpp"

namespace anim::transports::can {
namespace {
// The writer's nap between passes: bounds the ring's fill (~8 frames of a 29-joint robot at
// 50 Hz) without a wake-up call on the real-time side.
constexpr auto kWriterNap = std::chrono::milliseconds(5);
}  // namespace

CandumpRecorder::~CandumpRecorder() { close(); }

Status CandumpRecorder::open(const std::string& path, bool append, std::uint64_t max_bytes,
                             std::vector<std::string> ifaces) {
  if (is_open()) return Status::ok();
  if (Status st = writer_.open(path, append, max_bytes); !st) return st;
  ifaces_ = std::move(ifaces);
  stop_.store(false);
  last_flush_ns_ = mono_now_ns();
  publish();
  th_ = std::thread([this] { run(); });
  return Status::ok();
}

bool CandumpRecorder::push(std::int64_t t_ns, std::size_t bus, const CanFrame& f) noexcept {
  if (ring_.try_push(Record{t_ns, static_cast<std::uint32_t>(bus), f})) return true;
  drops_.store(drops_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return false;
}

void CandumpRecorder::drain() noexcept {
  if (reopen_req_.exchange(false, std::memory_order_acq_rel)) writer_.reopen();
  Record r;
  while (ring_.try_pop(r)) {
    const std::string_view iface = r.bus < ifaces_.size() ? ifaces_[r.bus] : std::string_view("?");
    writer_.write(r.t_ns, iface, r.frame);
  }
  // The frames just before a crash or a watchdog kill are the ones worth having: flush about
  // once a second instead of only at close.
  if (const std::int64_t now = mono_now_ns(); now - last_flush_ns_ >= 1'000'000'000) {
    last_flush_ns_ = now;
    writer_.flush();
  }
  publish();
}

void CandumpRecorder::run() noexcept {
  while (!stop_.load(std::memory_order_acquire)) {
    drain();
    passes_.fetch_add(1, std::memory_order_release);
    std::this_thread::sleep_for(kWriterNap);
  }
  drain();  // what the producer pushed before close()
  passes_.fetch_add(1, std::memory_order_release);
}

void CandumpRecorder::publish() noexcept {
  op_.store(writer_.error_op(), std::memory_order_relaxed);
  rotations_.store(writer_.rotations(), std::memory_order_relaxed);
  lost_.store(writer_.lines_lost(), std::memory_order_relaxed);
  err_.store(writer_.error_errno(), std::memory_order_release);
}

bool CandumpRecorder::sync(int timeout_ms) const {
  if (!is_open()) return true;
  const std::size_t target = ring_.pushed();
  const std::uint64_t p0 = passes_.load(std::memory_order_acquire);
  const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  // Two completed passes: the second began after this call, so it saw every earlier request.
  while (passes_.load(std::memory_order_acquire) < p0 + 2 || ring_.popped() < target) {
    if (std::chrono::steady_clock::now() > until) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

Status CandumpRecorder::close() noexcept {
  if (!is_open()) return Status::ok();
  stop_.store(true, std::memory_order_release);
  th_.join();
  Status st = writer_.close();
  publish();
  return st;
}

CandumpRecorder::State CandumpRecorder::state() const noexcept {
  State s;
  s.err = err_.load(std::memory_order_acquire);
  s.op = op_.load(std::memory_order_relaxed);
  s.rotations = rotations_.load(std::memory_order_relaxed);
  s.lines_lost = lost_.load(std::memory_order_relaxed);
  s.ring_drops = drops_.load(std::memory_order_relaxed);
  return s;
}

}  // namespace anim::transports::can
