// libFuzzer target for the candump log reader (`motion replay` input): every line must parse to
// a frame or an error, never crash; a parsed line written back by our formatter must read back
// as the same frame, and the whole-file reader must agree with the line parser.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "transports/can/candump.hpp"

using namespace anim::transports::can;

namespace {

void check_round_trip(const LogEntry& e) {
  const std::string line = format_candump_line(e.t_ns, e.iface, e.frame);
  if (line.empty()) {
    if (e.iface.size() <= 32) std::abort();  // only over-long interface names may not fit
    return;
  }
  auto back = parse_candump_line(line);
  if (!back) std::abort();
  // The formatter prints microseconds, so compare at that resolution.
  if (!(back->frame == e.frame) || back->iface != e.iface || back->t_ns / 1000 != e.t_ns / 1000)
    std::abort();
  if (format_frame(back->frame) != format_frame(e.frame)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  std::size_t frames = 0;
  bool failed = false;
  bool comparable = true;
  for (std::size_t pos = 0; pos <= in.size();) {
    std::size_t nl = in.find('\n', pos);
    if (nl == std::string_view::npos) nl = in.size();
    const std::string_view line = in.substr(pos, nl - pos);
    pos = nl + 1;
    // fgets cannot carry NULs and the stream reader caps lines at 64 KiB: no comparison then.
    if (line.find('\0') != std::string_view::npos || line.size() > 60000) comparable = false;
    auto e = parse_candump_line(line);
    if (e) {
      ++frames;
      check_round_trip(*e);
    } else if (e.status().code() != anim::Errc::kNotFound) {
      failed = true;
      if (e.status().message().empty()) std::abort();
    }
  }
  (void)parse_frame(in);
  // The stream reader sees the same bytes through stdio and must accept exactly what the line
  // parser accepts.
  if (size > 0 && comparable) {
    std::FILE* f = fmemopen(const_cast<uint8_t*>(data), size, "r");
    if (f != nullptr) {
      auto all = read_candump_stream(f, "fuzz.log");
      std::fclose(f);
      if (!failed && (!all || all->size() != frames)) std::abort();
      if (all && failed) std::abort();
    }
  }
  return 0;
}
