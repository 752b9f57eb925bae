#include "transports/can/candump.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cinttypes>
#include <cstring>

namespace anim::transports::can {
namespace {

constexpr char kHex[] = "0123456789ABCDEF";

int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r' || s.back() == '\n'))
    s.remove_suffix(1);
  return s;
}

// Writes the frame text at p (no NUL); returns the number of chars written. p has >= 150 bytes.
std::size_t put_frame(char* p, const CanFrame& f) {
  char* start = p;
  if (f.extended() || f.error()) {
    // Error frames keep their flag in the printed id, like candump.
    const std::uint32_t id = f.error() ? (f.id & (kEffMask | kErrFlag)) : (f.id & kEffMask);
    for (int i = 7; i >= 0; --i) *p++ = kHex[(id >> (4 * i)) & 0xF];
  } else {
    const std::uint32_t id = f.id & kSffMask;
    for (int i = 2; i >= 0; --i) *p++ = kHex[(id >> (4 * i)) & 0xF];
  }
  *p++ = '#';
  if (f.fd) {
    *p++ = '#';
    *p++ = kHex[f.fd_flags & 0xF];
  } else if (f.rtr()) {
    *p++ = 'R';
    // The requested length, as candump prints it ("123#R8"); the reader takes it back.
    if (f.len > 0 && f.len <= 8) *p++ = kHex[f.len];
    return static_cast<std::size_t>(p - start);
  }
  const unsigned n = f.fd ? (f.len > 64 ? 64u : f.len) : (f.len > 8 ? 8u : f.len);
  for (unsigned i = 0; i < n; ++i) {
    *p++ = kHex[f.data[i] >> 4];
    *p++ = kHex[f.data[i] & 0xF];
  }
  return static_cast<std::size_t>(p - start);
}

// Not ".1": that is logrotate's name, and rotating onto it would replace its archive.
std::string rotated_candump_path(const std::string& path) { return path + ".prev"; }

}  // namespace

std::size_t format_candump_line(char* buf, std::size_t cap, std::int64_t t_ns,
                                std::string_view iface, const CanFrame& f) {
  if (cap < kMaxCandumpLine || iface.size() > 32) return 0;
  std::int64_t sec = t_ns / 1'000'000'000;
  std::int64_t usec = (t_ns % 1'000'000'000) / 1000;
  if (usec < 0) {  // pre-epoch stamps do not occur in logs; keep the text well-formed anyway
    usec += 1'000'000;
    sec -= 1;
  }
  int n = std::snprintf(buf, cap, "(%010" PRId64 ".%06" PRId64 ") %.*s ", sec, usec,
                        static_cast<int>(iface.size()), iface.data());
  if (n <= 0) return 0;
  std::size_t len = static_cast<std::size_t>(n);
  len += put_frame(buf + len, f);
  buf[len++] = '\n';
  buf[len] = '\0';
  return len;
}

std::string format_candump_line(std::int64_t t_ns, std::string_view iface, const CanFrame& f) {
  char buf[kMaxCandumpLine + 8];
  const std::size_t n = format_candump_line(buf, sizeof buf, t_ns, iface, f);
  return std::string(buf, n);
}

std::string format_frame(const CanFrame& f) {
  char buf[160];
  return std::string(buf, put_frame(buf, f));
}

Result<CanFrame> parse_frame(std::string_view s) {
  s = trim(s);
  const auto hash = s.find('#');
  if (hash == std::string_view::npos)
    return error(Errc::kParseError, "missing '#' in frame '" + std::string(s) + "'");
  const std::string_view id_text = s.substr(0, hash);
  if (id_text.size() != 3 && id_text.size() != 8)
    return error(Errc::kParseError,
                 "CAN id must have 3 (standard) or 8 (extended) hex digits, got '" +
                     std::string(id_text) + "'");
  std::uint32_t id = 0;
  for (char c : id_text) {
    const int v = hex_value(c);
    if (v < 0)
      return error(Errc::kParseError, "bad hex digit in CAN id '" + std::string(id_text) + "'");
    id = (id << 4) | static_cast<std::uint32_t>(v);
  }
  CanFrame f;
  if (id_text.size() == 3) {
    if (id > kSffMask)
      return error(Errc::kParseError, "standard id above 0x7FF: " + std::string(id_text));
    f.id = id;
  } else if (id & kErrFlag) {
    f.id = (id & (kEffMask | kErrFlag));
  } else {
    f.id = (id & kEffMask) | kEffFlag;
  }
  std::string_view rest = s.substr(hash + 1);
  if (!rest.empty() && rest.front() == '#') {
    f.fd = true;
    rest.remove_prefix(1);
    if (rest.empty() || hex_value(rest.front()) < 0)
      return error(Errc::kParseError, "CAN FD frame needs a flags nibble after '##'");
    f.fd_flags = static_cast<std::uint8_t>(hex_value(rest.front()) & (kFdBrs | kFdEsi));
    rest.remove_prefix(1);
  } else if (!rest.empty() && (rest.front() == 'R' || rest.front() == 'r')) {
    f.id |= kRtrFlag;
    rest.remove_prefix(1);
    // Optional RTR length digit ("123#R7").
    if (!rest.empty() && rest.front() >= '0' && rest.front() <= '8') {
      f.len = static_cast<std::uint8_t>(rest.front() - '0');
      rest.remove_prefix(1);
    }
    if (!rest.empty())
      return error(Errc::kParseError, "trailing text after RTR: '" + std::string(rest) + "'");
    return f;
  }
  unsigned n = 0;
  const unsigned max = f.fd ? 64u : 8u;
  for (std::size_t i = 0; i < rest.size();) {
    if (rest[i] == '.') {
      ++i;
      continue;
    }
    if (i + 1 >= rest.size()) return error(Errc::kParseError, "odd number of data hex digits");
    const int hi = hex_value(rest[i]);
    const int lo = hex_value(rest[i + 1]);
    if (hi < 0 || lo < 0)
      return error(Errc::kParseError, "bad hex digit in data '" + std::string(rest) + "'");
    if (n >= max)
      return error(Errc::kParseError, "more than " + std::to_string(max) + " data bytes");
    f.data[n++] = static_cast<std::uint8_t>((hi << 4) | lo);
    i += 2;
  }
  if (f.fd && !valid_fd_len(n))
    return error(Errc::kParseError, "invalid CAN FD length " + std::to_string(n));
  f.len = static_cast<std::uint8_t>(n);
  return f;
}

Result<LogEntry> parse_candump_line(std::string_view line) {
  line = trim(line);
  if (line.empty() || line.front() != '(') return error(Errc::kNotFound, "not a frame line");
  const auto close = line.find(')');
  if (close == std::string_view::npos)
    return error(Errc::kParseError, "missing ')' after timestamp");
  const std::string_view ts = line.substr(1, close - 1);
  const auto dot = ts.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= ts.size())
    return error(Errc::kParseError,
                 "timestamp must be seconds.fraction, got '" + std::string(ts) + "'");
  std::int64_t sec = 0;
  for (char c : ts.substr(0, dot)) {
    if (c < '0' || c > '9')
      return error(Errc::kParseError, "bad timestamp '" + std::string(ts) + "'");
    sec = sec * 10 + (c - '0');
    if (sec > 9'000'000'000LL) return error(Errc::kParseError, "timestamp out of range");
  }
  // 6 digits = microseconds (candump), 9 = nanoseconds (candump -N); accept 1..9.
  const std::string_view frac = ts.substr(dot + 1);
  if (frac.size() > 9) return error(Errc::kParseError, "timestamp fraction longer than 9 digits");
  std::int64_t ns = 0;
  for (char c : frac) {
    if (c < '0' || c > '9')
      return error(Errc::kParseError, "bad timestamp '" + std::string(ts) + "'");
    ns = ns * 10 + (c - '0');
  }
  for (std::size_t i = frac.size(); i < 9; ++i) ns *= 10;

  std::string_view rest = trim(line.substr(close + 1));
  const auto sp = rest.find_first_of(" \t");
  if (sp == std::string_view::npos)
    return error(Errc::kParseError, "expected '<iface> <frame>' after timestamp");
  LogEntry e;
  e.t_ns = sec * 1'000'000'000 + ns;
  e.iface = std::string(rest.substr(0, sp));
  // Control characters (NUL above all) cannot be part of an interface name and would not
  // survive being written back.
  for (char ch : e.iface)
    if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f)
      return error(Errc::kParseError, "control character in interface name");
  rest = trim(rest.substr(sp));
  // Drop a trailing direction field (candump -x: " R" / " T").
  const auto sp2 = rest.find_first_of(" \t");
  if (sp2 != std::string_view::npos) {
    const std::string_view extra = trim(rest.substr(sp2));
    if (extra != "R" && extra != "T")
      return error(Errc::kParseError, "unexpected text after frame: '" + std::string(extra) + "'");
    rest = rest.substr(0, sp2);
  }
  auto f = parse_frame(rest);
  if (!f) return f.status();
  e.frame = *f;
  return e;
}

Result<std::vector<LogEntry>> read_candump_stream(std::FILE* in, const std::string& label) {
  std::vector<LogEntry> out;
  std::string line;
  char buf[1024];
  std::size_t line_no = 0;
  bool continuing = false;
  while (std::fgets(buf, sizeof buf, in) != nullptr) {
    if (!continuing) line.clear();
    line += buf;
    const bool complete = !line.empty() && line.back() == '\n';
    continuing = !complete && !std::feof(in);
    if (continuing) {
      if (line.size() > 64 * 1024) return error(Errc::kParseError, label + ": line too long");
      continue;
    }
    ++line_no;
    auto e = parse_candump_line(line);
    if (e) {
      out.push_back(std::move(*e));
    } else if (e.status().code() != Errc::kNotFound) {
      return error(Errc::kParseError,
                   label + ":" + std::to_string(line_no) + ": " + e.status().message());
    }
  }
  if (std::ferror(in)) return error(Errc::kIoError, label + ": read error");
  return out;
}

Result<std::vector<LogEntry>> read_candump_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr)
    return error(Errc::kIoError, "cannot open candump log '" + path + "': " + std::strerror(errno));
  auto r = read_candump_stream(f, path);
  std::fclose(f);
  return r;
}

CandumpWriter::~CandumpWriter() { (void)close(); }

Status CandumpWriter::open(const std::string& path, bool append, std::uint64_t max_bytes) {
  (void)close();
  lines_ = lost_ = rotations_ = bytes_ = 0;
  err_ = 0;
  err_op_ = Op::kNone;
  path_ = path;
  rotated_path_ = rotated_candump_path(path);
  max_bytes_ = max_bytes;
  if (path == "-") {
    f_ = stdout;
    owns_ = false;
    max_bytes_ = 0;  // stdout cannot be renamed
    return Status::ok();
  }
  f_ = std::fopen(path.c_str(), append ? "a" : "w");
  if (f_ == nullptr)
    return error(Errc::kIoError,
                 "cannot write candump log '" + path + "': " + std::strerror(errno));
  owns_ = true;
  measure();
  return Status::ok();
}

void CandumpWriter::measure() noexcept {
  struct stat st {};
  const bool ok = f_ != nullptr && ::fstat(::fileno(f_), &st) == 0;
  bytes_ = ok ? static_cast<std::uint64_t>(st.st_size) : 0;
  // A FIFO or a device (a live consumer, /dev/stderr) is not a file to rename.
  if (ok && !S_ISREG(st.st_mode)) max_bytes_ = 0;
}

bool CandumpWriter::rotate() noexcept {
  // Renamed while still open: if the rename fails nothing is lost yet, and what stdio still
  // buffers lands in the renamed file, where it belongs, when fclose flushes it.
  if (std::rename(path_.c_str(), rotated_path_.c_str()) != 0) {
    fail(errno, Op::kRotate);
    return false;
  }
  ++rotations_;
  if (std::fclose(f_) != 0) fail(errno, Op::kRotate);  // the tail of PATH.prev is missing
  f_ = std::fopen(path_.c_str(), "a");
  bytes_ = 0;
  if (f_ == nullptr) fail(errno, Op::kRotate);
  return err_ == 0;
}

bool CandumpWriter::write(std::int64_t t_ns, std::string_view iface, const CanFrame& f) noexcept {
  if (err_ != 0) {
    ++lost_;
    return false;
  }
  if (f_ == nullptr) return false;
  char buf[kMaxCandumpLine + 8];
  const std::size_t n = format_candump_line(buf, sizeof buf, t_ns, iface, f);
  if (n == 0) return false;
  // bytes_ > 0: a cap below one line must not rotate before every line.
  if (max_bytes_ != 0 && bytes_ > 0 && bytes_ + n > max_bytes_ && !rotate()) {
    ++lost_;
    return false;
  }
  if (std::fwrite(buf, 1, n, f_) != n) {
    fail(errno, Op::kWrite);
    ++lost_;
    return false;
  }
  bytes_ += n;
  ++lines_;
  return true;
}

bool CandumpWriter::flush() noexcept {
  if (f_ == nullptr) return err_ == 0;
  if (std::fflush(f_) != 0) fail(errno, Op::kFlush);
  return err_ == 0;
}

bool CandumpWriter::reopen() noexcept {
  if (!owns_) return err_ == 0;
  err_ = 0;
  err_op_ = Op::kNone;
  if (f_ != nullptr && std::fclose(f_) != 0) fail(errno, Op::kReopen);
  f_ = std::fopen(path_.c_str(), "a");
  if (f_ == nullptr) fail(errno, Op::kReopen);
  measure();
  return err_ == 0;
}

namespace {

// The writer passes the path it renames to; the sink kept only PATH and derives it.
std::string describe_error(const std::string& path, const std::string& rotated_path,
                           CandumpWriter::Op op, int err) {
  const char* what = "write failed";
  switch (op) {
    case CandumpWriter::Op::kRotate:
      return "candump log '" + path + "': cannot rotate to '" + rotated_path +
             "' (logging stopped): " + std::strerror(err);
    case CandumpWriter::Op::kReopen:
      what = "cannot reopen";
      break;
    case CandumpWriter::Op::kFlush:
      what = "flush failed";
      break;
    case CandumpWriter::Op::kClose:
      what = "close failed";
      break;
    default:
      break;
  }
  return "candump log '" + path + "': " + what + ": " + std::strerror(err);
}

}  // namespace

std::string describe_candump_error(const std::string& path, CandumpWriter::Op op, int err) {
  return describe_error(path, rotated_candump_path(path), op, err);
}

std::string CandumpWriter::error_message() const {
  if (err_ == 0) return "";
  return describe_error(path_, rotated_path_, err_op_, err_) + " (" + std::to_string(lines_) +
         " lines written, " + std::to_string(lost_) + " lost)";
}

Status CandumpWriter::close() noexcept {
  if (f_ != nullptr) {
    if (std::fflush(f_) != 0 || std::ferror(f_)) fail(errno, Op::kClose);
    if (owns_ && std::fclose(f_) != 0) fail(errno, Op::kClose);
    f_ = nullptr;
  }
  owns_ = false;
  if (err_ == 0) return Status::ok();
  return error(Errc::kIoError, error_message());
}

}  // namespace anim::transports::can
