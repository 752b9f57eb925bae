#pragma once
// The CAN sink's record log, written off the real-time thread: push() (the publisher thread)
// copies a frame into a bounded SPSC ring and returns; a writer thread formats the lines, writes,
// flushes about once a second, rotates at the cap (CandumpWriter) and reopens on request
// (SIGHUP after logrotate). A full ring drops the frame and counts it: the tick never waits on
// the disk. The writer's state is mirrored in atomics for status readers on any thread.
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "runtime/core/spsc_ring.hpp"
#include "runtime/core/status.hpp"
#include "transports/can/candump.hpp"

namespace anim::transports::can {

// Frames the ring holds: about 2.8 s of a 29-joint robot at 50 Hz, far more than a disk stall
// the writer thread should ever see.
inline constexpr std::size_t kDefaultRecordRingFrames = 4096;

class CandumpRecorder {
 public:
  struct State {
    int err = 0;  // errno of the log's first failure (0 = none)
    CandumpWriter::Op op = CandumpWriter::Op::kNone;
    std::uint64_t rotations = 0, lines_lost = 0;
    std::uint64_t ring_drops = 0;  // frames the full ring refused (writer behind)
  };

  explicit CandumpRecorder(std::size_t ring_frames = kDefaultRecordRingFrames)
      : ring_(ring_frames) {}
  ~CandumpRecorder();
  CandumpRecorder(const CandumpRecorder&) = delete;
  CandumpRecorder& operator=(const CandumpRecorder&) = delete;

  // Opens the log (errors reported here, on the caller's thread) and starts the writer. `ifaces`
  // names the buses by the index push() is given.
  Status open(const std::string& path, bool append, std::uint64_t max_bytes,
              std::vector<std::string> ifaces);
  bool is_open() const noexcept { return th_.joinable(); }
  // Producer (one thread, real-time): wait-free, allocation-free. False when the ring was full.
  bool push(std::int64_t t_ns, std::size_t bus, const CanFrame& f) noexcept;
  // Any thread: the writer closes the log and opens its path again before its next lines.
  void request_reopen() noexcept { reopen_req_.store(true, std::memory_order_release); }
  // Blocks until the writer has handled every frame pushed and every reopen requested before
  // the call, or `timeout_ms` passed (false). Tests and offline tools; never the RT thread.
  bool sync(int timeout_ms = 2000) const;
  // Writes what is queued, stops the writer and closes the log; the log's first error.
  Status close() noexcept;
  State state() const noexcept;

 private:
  struct Record {
    std::int64_t t_ns;
    std::uint32_t bus;
    CanFrame frame;
  };
  void run() noexcept;
  void drain() noexcept;
  void publish() noexcept;

  SpscRing<Record> ring_;
  CandumpWriter writer_;  // writer thread only once open() returned
  std::vector<std::string> ifaces_;
  std::thread th_;
  std::atomic<bool> stop_{false}, reopen_req_{false};
  std::atomic<std::uint64_t> drops_{0};   // producer
  std::atomic<std::uint64_t> passes_{0};  // writer loop iterations completed
  std::int64_t last_flush_ns_ = 0;        // writer thread
  // Mirror of writer_'s state (written by the writer thread).
  std::atomic<int> err_{0};
  std::atomic<CandumpWriter::Op> op_{CandumpWriter::Op::kNone};
  std::atomic<std::uint64_t> rotations_{0}, lost_{0};
};

}  // namespace anim::transports::can
