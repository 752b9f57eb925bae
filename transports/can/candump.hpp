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
class CandumpWriter {
 public:
  CandumpWriter() = default;
  ~CandumpWriter();
  CandumpWriter(const CandumpWriter&) = delete;
  CandumpWriter& operator=(const CandumpWriter&) = delete;

  // "-" = stdout. append: keep what the file holds (a daemon restarted after a crash must not
  // truncate the log of the run that crashed).
  Status open(const std::string& path, bool append = false);
  // False once any write failed (e.g. disk full); later writes are dropped and counted.
  bool write(std::int64_t t_ns, std::string_view iface, const CanFrame& f) noexcept;
  bool flush() noexcept;
  // Flushes and closes; the first error of the whole log (a failed write, flush or close).
  Status close() noexcept;
  std::uint64_t lines() const { return lines_; }
  std::uint64_t lines_lost() const { return lost_; }
  bool failed() const { return err_ != 0; }

 private:
  void fail(int e) noexcept {
    if (err_ == 0) err_ = e != 0 ? e : EIO;
  }
  std::FILE* f_ = nullptr;
  bool owns_ = false;
  std::string path_;
  std::uint64_t lines_ = 0, lost_ = 0;
  int err_ = 0;  // errno of the first failure
};

}  // namespace anim::transports::can
