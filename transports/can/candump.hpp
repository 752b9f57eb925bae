#pragma once
// candump log format (can-utils `candump -l` / `-L`), ecosystem-conventions.md §1.6:
//   (1436509052.249713) vcan0 44B#2F7E4A8F5CE76A31
// 3 hex id digits = standard id, 8 = extended (error frames carry 0x20000000), `#R` = RTR,
// `##<flags nibble><data>` = CAN FD. Readers skip lines that do not start with '(' (like
// canplayer) and accept a trailing R/T direction field (candump -x).
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/can/can_frame.hpp"

namespace anim::transports::can {

struct LogEntry {
  std::int64_t t_ns = 0;  // timestamp from the log (seconds since epoch in ns for candump -l)
  std::string iface;
  CanFrame frame;
};

// Longest possible line: "(" 20 "." 6 ") " iface(<=32) " " 8 "##" 1 + 128 + '\n'.
inline constexpr std::size_t kMaxCandumpLine = 256;

// Formats one line (with trailing '\n') into buf; returns its length (0 if it does not fit).
// Allocation-free so the recorder can run on a hot path. Timestamps print with microseconds.
std::size_t format_candump_line(char* buf, std::size_t cap, std::int64_t t_ns,
                                std::string_view iface, const CanFrame& f);
std::string format_candump_line(std::int64_t t_ns, std::string_view iface, const CanFrame& f);
// Just the frame part ("123#11223344").
std::string format_frame(const CanFrame& f);

// Parses a whole line; kNotFound for lines to skip (empty, comments, not starting with '(').
Result<LogEntry> parse_candump_line(std::string_view line);
// Parses the compact frame syntax alone ("123#1122", "12345678##1AABB").
Result<CanFrame> parse_frame(std::string_view text);

// Reads a whole log; errors name the file and line.
Result<std::vector<LogEntry>> read_candump_file(const std::string& path);
Result<std::vector<LogEntry>> read_candump_stream(std::FILE* in, const std::string& label);

// Appends lines to a file. Writes through stdio buffering; flush() on demand and on close.
//
// Size cap (max_bytes > 0): a line that would take the file past the cap first renames it to
// PATH.prev (replacing an older PATH.prev) and starts a new PATH, so a long-running daemon keeps at
// most about twice the cap on disk. A failed rotation stops the log (later lines are dropped
// and counted, like after a failed write) rather than growing it past the cap. Rotation and
// reopen() run on the writing thread: a rename and an open once per cap, next to the write
// syscall the stdio buffer already costs every few KiB.
class CandumpWriter {
 public:
  // What the first failure was doing, for messages.
  enum class Op : std::uint8_t { kNone, kWrite, kFlush, kRotate, kReopen, kClose };

  CandumpWriter() = default;
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  // "-" = stdout (never rotated). append: keep what the file holds (a daemon restarted after a
  // crash must not truncate the log of the run that crashed); its size counts toward the cap.
  Status open(const std::string& path, bool append = false, std::uint64_t max_bytes = 0);
  // False once any write failed (e.g. disk full); later writes are dropped and counted.
  bool write(std::int64_t t_ns, std::string_view iface, const CanFrame& f) noexcept;
  bool flush() noexcept;
  // Closes the file and opens PATH again for appending: after logrotate moved it away, lines go
  // to a new PATH instead of the moved file. Clears an earlier failure when the open works (an
  // operator who freed disk space gets the log back). No-op for stdout.
  bool reopen() noexcept;
  // Flushes and closes; the first error of the whole log (a failed write, flush or close).
  Status close() noexcept;
  std::uint64_t lines() const { return lines_; }
  std::uint64_t lines_lost() const { return lost_; }
  std::uint64_t rotations() const { return rotations_; }
  std::uint64_t bytes() const { return bytes_; }  // in the current file
  bool failed() const { return err_ != 0; }
  int error_errno() const { return err_; }
  Op error_op() const { return err_op_; }
  // "candump log 'PATH': cannot rotate to 'PATH.prev' (logging stopped): Is a directory (3 lines
  // written, 1 lost)"; "" without an error.
  std::string error_message() const;

 private:
  void fail(int e, Op op) noexcept {
    if (err_ == 0) {
      err_ = e != 0 ? e : EIO;
      err_op_ = op;
    }
  }
  bool rotate() noexcept;
  void measure() noexcept;
  std::FILE* f_ = nullptr;
  bool owns_ = false;
  std::string path_, rotated_path_;  // rotated_path_ built at open, not on the writing thread
  std::uint64_t max_bytes_ = 0, bytes_ = 0, rotations_ = 0;
  std::uint64_t lines_ = 0, lost_ = 0;
  int err_ = 0;  // errno of the first failure
  Op err_op_ = Op::kNone;
};

// CandumpWriter::error_message() without the counts, for callers that only kept the failed
// operation and errno (the CAN sink reports it from another thread).
std::string describe_candump_error(const std::string& path, CandumpWriter::Op op, int err);

}  // namespace anim::transports::can
