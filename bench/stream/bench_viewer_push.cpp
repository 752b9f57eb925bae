// The publisher thread's side of the viewer: the cost of handing one pose to the viewer's
// hand-over ring (begin_push, the copy the daemon's Runtime::feed_viewer does, commit), while
// a consumer thread drains the ring the way the viewer's I/O thread does (it reads every slot
// and pops it, at its own cadence). Torch-free, no sockets.
//
//   build/bench/stream/bench_viewer_push --seconds 10 --rate 50 --joints 22 --drain-ms 4
//
// Prints mean / p99 / max of the push in ns. --drain-ms 0: the consumer drains 1 ms after each
// push (the phase-locked drain of Viewer::drain).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "bench/support/timing.hpp"
#include "transports/foxglove/sample_queue.hpp"
#include "transports/foxglove/scene.hpp"

using namespace anim;

namespace {
// The ring as it was before the producer and consumer kept private copies of each other's
// index (commit 18b5fa6): every push read the consumer's index, and the drop counter shared
// its cache line. Kept here for the side-by-side figure.
template <typename T, size_t N>
class OldQueue {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");

 public:
  // Producer: fill the slot in place (no copy of a big sample through the stack), then commit.
  T* begin_push() noexcept {
    const size_t h = head_.load(std::memory_order_relaxed);
    if (h - tail_.load(std::memory_order_acquire) >= N) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return nullptr;
    }
    return &slots_[h & (N - 1)];
  }
  void commit_push() noexcept {
    head_.store(head_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  // Consumer: the oldest sample or nullptr; release it with pop() after use.
  const T* front() const noexcept {
    const size_t t = tail_.load(std::memory_order_relaxed);
    if (t == head_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[t & (N - 1)];
  }
  void pop() noexcept {
    tail_.store(tail_.load(std::memory_order_relaxed) + 1, std::memory_order_release);
  }

  uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  static constexpr size_t capacity() { return N; }

 private:
  std::array<T, N> slots_{};
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
  std::atomic<uint64_t> dropped_{0};
};

using bench::sleep_until_ns;

template <typename Q>
void run(Q& q, double seconds, double rate, double drain_ms, int joints, const char* what) {
  std::vector<float> src(static_cast<size_t>(joints) * 3, 0.5f);
  const std::string text = "wave right hand";
  std::atomic<bool> done{false};
  std::atomic<int64_t> last_push{-1};
  std::atomic<uint64_t> checksum{0};
  // Touch every slot first (the daemon's ring is zeroed when the Viewer is made, so its pages
  // are resident before the first pose; a static one here is not).
  for (size_t i = 0; i < 2 * Q::capacity(); ++i) {
    if (auto* s = q.begin_push()) {
      s->seq = 0;
      q.commit_push();
    }
    if (q.front()) q.pop();
  }
  std::thread consumer([&] {
    const auto period = static_cast<int64_t>(1e9 / rate);
    int64_t next = mono_now_ns();
    while (!done.load(std::memory_order_relaxed)) {
      uint64_t sum = 0;
      while (const foxglove::PoseSample* s = q.front()) {
        for (uint16_t j = 0; j < s->joint_count * 3; ++j)
          sum += static_cast<uint64_t>(s->joints[j]);
        sum += s->seq + s->text_len;
        q.pop();
      }
      checksum.fetch_add(sum, std::memory_order_relaxed);
      const int64_t lp = last_push.load(std::memory_order_relaxed);
      next = drain_ms > 0 ? next + static_cast<int64_t>(drain_ms * 1e6)
                          : (lp < 0 ? mono_now_ns() + 1000000 : lp + period + 1000000);
      if (next < mono_now_ns()) next = mono_now_ns() + 1000000;
      sleep_until_ns(next);
    }
  });
  const auto period = static_cast<int64_t>(1e9 / rate);
  const auto n = static_cast<size_t>(seconds * rate);
  std::vector<double> ns;
  ns.reserve(n);
  int64_t t = mono_now_ns() + period;
  for (size_t i = 0; i < n; ++i) {
    sleep_until_ns(t);
    const int64_t a = mono_now_ns();
    if (foxglove::PoseSample* s = q.begin_push()) {
      s->seq = i;
      s->t_mono_ns = a;
      s->joint_count = static_cast<uint16_t>(joints);
      std::copy_n(src.begin(), src.size(), s->joints.begin());
      std::copy_n(text.begin(), text.size(), s->text.begin());
      s->text_len = static_cast<uint16_t>(text.size());
      s->robot_dof = 0;
      q.commit_push();
    }
    ns.push_back(static_cast<double>(mono_now_ns() - a));
    last_push.store(a, std::memory_order_relaxed);
    t += period;
  }
  done = true;
  consumer.join();
  std::printf(
      "viewer push (%s): %zu pushes at %.0f Hz, %d joints, drain %s: mean %.0f ns, p99 %.0f ns, "
      "max %.0f ns; dropped %llu\n",
      what, ns.size(), rate, joints, drain_ms > 0 ? "polled" : "phase-locked", bench::mean(ns),
      bench::quantile(ns, 0.99), bench::quantile(ns, 1.0),
      static_cast<unsigned long long>(q.dropped()));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_viewer_push: the publisher's hand-over of one pose to the viewer"};
  double seconds = 10, rate = 50, drain_ms = 4;
  int joints = 22;
  bool old_queue = false;
  app.add_option("--seconds", seconds);
  app.add_option("--rate", rate, "pushes per second");
  app.add_option("--joints", joints);
  app.add_option("--drain-ms", drain_ms, "consumer poll period (0: 1 ms after each push)");
  app.add_flag("--old-queue", old_queue,
               "the ring of commit 18b5fa6 (before private index copies)");
  CLI11_PARSE(app, argc, argv);

  if (old_queue) {
    static OldQueue<foxglove::PoseSample, 64> q;
    run(q, seconds, rate, drain_ms, joints, "old ring");
  } else {
    static foxglove::SampleQueue<foxglove::PoseSample, 64> q;
    run(q, seconds, rate, drain_ms, joints, "ring");
  }
  return 0;
}
