#pragma once
// Counts heap allocations for "must not allocate after warm-up" tests of real-time paths.
//
// Include from exactly ONE translation unit of a test executable, and give that test its own
// executable: this header defines malloc/calloc/realloc/free and the aligned variants themselves
// (not inline), forwarding to glibc's __libc_* entry points. The dynamic linker then resolves
// every library's malloc to these definitions (glibc supports replacing malloc this way), so one
// counter sees operator new (libstdc++ calls malloc), Eigen's aligned allocator (std::malloc) and
// plain C allocations alike; replacing only operator new would miss Eigen and C code.
#include <pthread.h>

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>

// Sanitizer runtimes own malloc; a second definition here would break them.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ANIM_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define ANIM_COUNT_MALLOC 0
#endif
#endif
#if !defined(ANIM_COUNT_MALLOC) && defined(__GLIBC__)
#define ANIM_COUNT_MALLOC 1
#elif !defined(ANIM_COUNT_MALLOC)
#define ANIM_COUNT_MALLOC 0
#endif

namespace anim::test {

inline std::atomic<bool> g_malloc_counting{false};
inline std::atomic<long> g_malloc_count{0};
// When set, only allocations made on this thread count (see AllocationCounter::on_thread).
inline std::atomic<bool> g_malloc_one_thread{false};
inline std::atomic<pthread_t> g_malloc_thread{};

inline constexpr bool kMallocCounting = ANIM_COUNT_MALLOC;
inline constexpr const char* kNoMallocCounter =
    "malloc cannot be replaced in this build (sanitizer runtime or not glibc)";

// Counts allocations (from any thread) made between construction and stop().
class AllocationCounter {
 public:
  AllocationCounter() : AllocationCounter(false, pthread_t{}) {}
  // Counts only the allocations of thread `t` (pthread_self() of the real-time thread): for a
  // tick whose neighbours (generator, status builder, viewer I/O) allocate by design.
  static AllocationCounter on_thread(pthread_t t) { return AllocationCounter(true, t); }
  ~AllocationCounter() {
    g_malloc_counting.store(false);
    g_malloc_one_thread.store(false);
  }
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  long stop() {
    g_malloc_counting.store(false);
    return g_malloc_count.load();
  }

 private:
  AllocationCounter(bool one, pthread_t t) {
    g_malloc_count.store(0);
    g_malloc_thread.store(t);
    g_malloc_one_thread.store(one);
    g_malloc_counting.store(true);
  }
};

// Keeps the compiler from eliding an allocation whose result is otherwise unused.
inline void escape(const void* p) { asm volatile("" : : "r"(p) : "memory"); }

}  // namespace anim::test

#if ANIM_COUNT_MALLOC
namespace anim::test::detail {
inline void note_allocation() {
  if (!g_malloc_counting.load(std::memory_order_relaxed)) return;
  if (g_malloc_one_thread.load(std::memory_order_relaxed) &&
      !pthread_equal(pthread_self(), g_malloc_thread.load(std::memory_order_relaxed)))
    return;
  g_malloc_count.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace anim::test::detail

extern "C" {
void* __libc_malloc(size_t size);
void* __libc_calloc(size_t n, size_t size);
void* __libc_realloc(void* p, size_t size);
void* __libc_memalign(size_t alignment, size_t size);
void __libc_free(void* p);

void* malloc(size_t size) noexcept {
  anim::test::detail::note_allocation();
  return __libc_malloc(size);
}
void* calloc(size_t n, size_t size) noexcept {
  anim::test::detail::note_allocation();
  return __libc_calloc(n, size);
}
void* realloc(void* p, size_t size) noexcept {
  anim::test::detail::note_allocation();
  return __libc_realloc(p, size);
}
void free(void* p) noexcept { __libc_free(p); }
void* memalign(size_t alignment, size_t size) noexcept {
  anim::test::detail::note_allocation();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(size_t alignment, size_t size) noexcept {
  anim::test::detail::note_allocation();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, size_t alignment, size_t size) noexcept {
  anim::test::detail::note_allocation();
  if (alignment % sizeof(void*) != 0 || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = __libc_memalign(alignment, size);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
#endif
