// Tick benchmark: the publisher tick's own time (mean, p99, worst case) with the CAN path on,
// while a second thread asks for the publisher's statistics the way the command thread does
// for `status`. Torch-free: the committed buffer is prefilled with synthetic motion and the
// pose consumer maps it onto robot joint targets and sends them through a CanSink (simulated
// bus, candump recording on), so the figure is the tick plus its CAN work, not the model.
//
//   build/bench/stream/bench_tick --seconds 20 --rate 200 --joints 29
//
// Each tick is timed around the publisher's advance() and the CAN sink on a thread that sleeps to
// an absolute grid (SCHED_FIFO when permitted, like the daemon's publisher).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "bench/support/timing.hpp"
#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/publisher.hpp"
#include "transports/can/can_sink.hpp"

using namespace anim;

namespace {
using bench::quantile;

std::string can_config(int joints) {
  std::string t = "protocol = \"cubemars\"\ndamping_kd = 0.7\n[buses]\nmain = \"sim:unused\"\n";
  for (int j = 0; j < joints; ++j)
    t += "[[joints]]\nname = \"j" + std::to_string(j) + "\"\nid = " + std::to_string(j + 1) +
         "\nkp = 30\nkd = 1\n";
  return t;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_tick: publisher tick time with the CAN path on"};
  double seconds = 20, rate = 200;
  int joints = 29, human_joints = 22;
  bool no_can = false, no_stats_reader = false;
  std::string dir = "/tmp/anim-bench-tick-" + std::to_string(::getpid());
  app.add_option("--seconds", seconds)->capture_default_str();
  app.add_option("--rate", rate, "tick rate [Hz]")->capture_default_str();
  app.add_option("--joints", joints, "robot joints on the CAN bus")->capture_default_str();
  app.add_option("--human-joints", human_joints)->capture_default_str();
  app.add_flag("--no-can", no_can, "pose consumer does nothing");
  app.add_flag("--no-stats-reader", no_stats_reader, "no concurrent stats() calls");
  app.add_option("--dir", dir, "scratch directory (sim bus, candump log)");
  CLI11_PARSE(app, argc, argv);

  std::filesystem::create_directories(dir);
  const double fps = 30.0;
  const auto ticks = static_cast<int64_t>(seconds * rate);
  stream::CommittedBuffer buf(human_joints, 8192);
  {
    // Enough frames for the whole run (the playhead advances fps/rate frames per tick).
    const auto n = static_cast<int>(static_cast<double>(ticks) * fps / rate) + 16;
    if (n > 8000) {
      std::fprintf(stderr, "bench_tick: run too long for the buffer (%d frames)\n", n);
      return 2;
    }
    std::vector<stream::ModelFrame> frames(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) {
      auto& f = frames[static_cast<size_t>(i)];
      f.index = i;
      f.joints.resize(static_cast<size_t>(human_joints) * 3);
      for (size_t k = 0; k < f.joints.size(); ++k)
        f.joints[k] = 0.3f * std::sin(0.05f * static_cast<float>(i) + static_cast<float>(k));
    }
    buf.append(frames);
  }

  std::unique_ptr<transports::can::CanSink> sink;
  std::vector<std::string> names;
  std::vector<float> pos(static_cast<size_t>(joints), 0.f);
  if (!no_can) {
    auto cfg = transports::can::parse_robot_can_config(can_config(joints), "bench.toml");
    if (!cfg) {
      std::fprintf(stderr, "%s\n", cfg.message().c_str());
      return 1;
    }
    transports::can::CanSinkOptions o{*cfg, {{"", "sim:tick?dir=" + dir}}, dir + "/tick.log"};
    o.record_max_bytes = 64ull << 20;
    auto s = transports::can::make_can_sink(std::move(o));
    if (!s || !(*s)->open()) {
      std::fprintf(stderr, "bench_tick: cannot open the CAN sink\n");
      return 1;
    }
    sink = std::move(*s);
    for (int j = 0; j < joints; ++j) names.push_back("j" + std::to_string(j));
  }

  stream::PublisherParams pp;
  pp.rate_hz = rate;
  pp.fps = fps;
  stream::Publisher pub(pp, buf);
  // One tick as the daemon's (Runtime::update) minus retargeting: sinks poll, the playhead
  // advances, the pose goes to the CAN sink, the passed model frames are taken.
  auto tick = [&](int64_t t) {
    if (sink) sink->poll();
    const stream::PoseFrame* f = pub.advance(t, t);
    if (f && sink) {
      // Stand-in for retarget + safety: one target per robot joint from the human pose.
      for (size_t j = 0; j < pos.size(); ++j) pos[j] = f->joints[j % f->joints.size()];
      transports::OutputFrame o;
      o.seq = f->seq;
      o.t_mono_ns = f->t_mono_ns;
      o.robot_joint_names = names;
      o.robot_position = pos;
      sink->send(o);
    }
    while (pub.next_passed_frame() != nullptr) {
    }
  };

  std::atomic<bool> done{false};
  std::atomic<uint64_t> reads{0};
  std::thread reader;
  if (!no_stats_reader)
    reader = std::thread([&] {
      // The command thread's `status` requests, far more often than a client would send them.
      while (!done.load(std::memory_order_relaxed)) {
        const auto s = pub.stats();
        if (s.ticks > 0) reads.fetch_add(1, std::memory_order_relaxed);
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    });

  std::vector<double> work_us;
  work_us.reserve(static_cast<size_t>(ticks));
  bool rt = false;
  std::thread ticker([&] {
    rt = bench::try_sched_fifo(pp.rt_priority);
    bench::PeriodicGrid grid(rate);
    for (int64_t k = 0; k < ticks; ++k) {
      grid.wait();
      const int64_t t0 = mono_now_ns();
      tick(t0);
      work_us.push_back(static_cast<double>(mono_now_ns() - t0) / 1000.0);
      grid.resync_if_late();
    }
  });
  ticker.join();
  done = true;
  if (reader.joinable()) reader.join();
  if (sink) sink->close();
  std::filesystem::remove_all(dir);

  const double mean = bench::mean(work_us);
  const auto st = pub.stats();
  std::printf(
      "bench_tick: %zu ticks at %.0f Hz (%s), CAN %s (%d joints, recording on), "
      "stats() readers %llu calls\n",
      work_us.size(), rate, rt ? "SCHED_FIFO" : "normal scheduling", no_can ? "off" : "on", joints,
      static_cast<unsigned long long>(reads.load()));
  std::printf("tick work: mean %.1f us, p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n",
              mean, quantile(work_us, 0.5), quantile(work_us, 0.99), quantile(work_us, 0.999),
              quantile(work_us, 1.0));
  std::printf("published %llu, lock misses %llu, underrun ticks %llu\n",
              static_cast<unsigned long long>(st.published),
              static_cast<unsigned long long>(st.lock_misses),
              static_cast<unsigned long long>(st.underrun_ticks));
  return 0;
}
