#pragma once
// Process-wide settings that decide whether a 50 Hz publisher keeps its period on a small
// machine whose cores it shares with LibTorch. The daemon (and bench_stream, which must
// measure what the daemon does) apply them once at start; library code and tests do not.
#include <string>

namespace anim::engine {

struct HostParams {
  // Threads of OpenBLAS's own pool (LibTorch's set_num_threads does not reach it). Its idle
  // workers spin in sched_yield and take the publisher's core; 0 leaves the library alone.
  int blas_threads = 1;
  // Linux PM QoS request (/dev/cpu_dma_latency) held while the daemon runs: the CPU idles
  // in states that wake within this many microseconds. On a VM with haltpoll the deep state
  // is a halt to the hypervisor, whose wake-up made publish ticks late by up to tens of ms.
  // Costs power on battery robots; -1 = no request.
  int cpu_latency_us = 0;
  // mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT): pages stay resident once touched, so
  // the publisher never waits for a page to come back from swap or a dropped file page.
  // MCL_ONFAULT keeps the resident size what it was (LibTorch's text is not pre-faulted).
  bool lock_memory = true;
};

struct HostReport {
  int blas_threads_before = -1;  // -1: no OpenBLAS in the process
  int blas_threads = -1;
  bool cpu_latency_held = false;
  bool memory_locked = false;
  std::string warnings;  // one line per setting that could not be applied, with the reason
  std::string summary() const;
};

// Applies `p`; what cannot be applied (no permission, no device) is reported, never fatal.
// The PM QoS request lasts until release_host_tuning() or process exit.
HostReport apply_host_tuning(const HostParams& p);
void release_host_tuning();

}  // namespace anim::engine
