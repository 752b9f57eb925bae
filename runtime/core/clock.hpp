#pragma once
// Nanoseconds on a POSIX clock: one definition for the tick loop, the runtime, the publisher and
// the viewer (clock_gettime is allocation-free and safe on the real-time thread).
#include <time.h>

#include <cstdint>

namespace anim {

inline int64_t clock_ns(clockid_t c) noexcept {
  timespec ts{};
  clock_gettime(c, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
inline int64_t mono_now_ns() noexcept { return clock_ns(CLOCK_MONOTONIC); }
inline int64_t wall_now_ns() noexcept { return clock_ns(CLOCK_REALTIME); }

}  // namespace anim
