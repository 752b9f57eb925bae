#include "runtime/engine/host_tuning.hpp"

#include <dlfcn.h>
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <mutex>
#include <sstream>

namespace anim::engine {
namespace {
std::mutex g_mu;
int g_latency_fd = -1;

// OpenBLAS is reached through the BLAS alternative LibTorch links; looking the symbols up at
// run time keeps the build independent of which BLAS Debian has selected.
using SetThreads = void (*)(int);
using GetThreads = int (*)();

bool sanitized_build() {
#if defined(__SANITIZE_ADDRESS__)
  return true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
  return true;
#else
  return false;
#endif
#else
  return false;
#endif
}
}  // namespace

std::string HostReport::summary() const {
  std::ostringstream s;
  s << "host: ";
  if (blas_threads < 0)
    s << "no OpenBLAS";
  else
    s << "OpenBLAS threads " << blas_threads_before << " -> " << blas_threads;
  s << ", cpu latency request " << (cpu_latency_held ? "held" : "off") << ", memory "
    << (memory_locked ? "locked" : "not locked");
  return s.str();
}

HostReport apply_host_tuning(const HostParams& p) {
  std::lock_guard<std::mutex> lk(g_mu);
  HostReport r;
  std::ostringstream warn;
  auto get = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (get && set) {
    r.blas_threads_before = get();
    if (p.blas_threads > 0) set(p.blas_threads);
    r.blas_threads = get();
  }
  if (p.cpu_latency_us >= 0 && g_latency_fd < 0) {
    const int fd = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
    if (fd < 0) {
      warn << "cpu_latency_us: cannot open /dev/cpu_dma_latency: " << std::strerror(errno)
           << " (root-only by default; publish ticks may wake late)\n";
    } else {
      const int32_t v = p.cpu_latency_us;
      if (::write(fd, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) {
        warn << "cpu_latency_us: write to /dev/cpu_dma_latency failed: " << std::strerror(errno)
             << "\n";
        ::close(fd);
      } else {
        g_latency_fd = fd;  // the request holds while the descriptor is open
      }
    }
  }
  r.cpu_latency_held = g_latency_fd >= 0;
  if (p.lock_memory) {
    if (sanitized_build()) {
      warn << "lock_memory: skipped in a sanitizer build (its shadow memory is terabytes)\n";
    } else {
#ifdef MCL_ONFAULT
      if (::mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) == 0) {
        r.memory_locked = true;
      } else {
        rlimit rl{};
        getrlimit(RLIMIT_MEMLOCK, &rl);
        warn << "lock_memory: mlockall failed: " << std::strerror(errno) << " (RLIMIT_MEMLOCK "
             << (rl.rlim_cur == RLIM_INFINITY ? std::string("unlimited")
                                              : std::to_string(rl.rlim_cur) + " bytes")
             << "; the systemd unit sets LimitMEMLOCK=infinity)\n";
      }
#else
      warn << "lock_memory: MCL_ONFAULT is not available on this system\n";
#endif
    }
  }
  r.warnings = warn.str();
  return r;
}

void release_host_tuning() {
  std::lock_guard<std::mutex> lk(g_mu);
  if (g_latency_fd >= 0) ::close(g_latency_fd);
  g_latency_fd = -1;
  munlockall();
}

}  // namespace anim::engine
