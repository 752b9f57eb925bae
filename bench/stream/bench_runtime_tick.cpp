// The daemon's whole real-time tick, timed: a Runtime with the robot path and CAN on
// (tests/support/robot_runtime.hpp: fake generator, retargeting onto the default humanoid,
// safety layer, CAN sink on a simulated bus with recording on and simulated motors answering,
// VMC, the viewer's ring) ticked on a SCHED_FIFO thread (when permitted) that sleeps to an
// absolute grid, as motiond's loop does. A second thread runs the stream core's cycles (the
// generator worker's job); the status builder is not running, so no status message is taken.
// A subscriber in the process measures the delivery delay of each pose: its receive time minus
// the pose's t_mono_ns (the tick's wake-up), i.e. the tick, the socket's path and the wake-up of
// the threads in between.
//
//   build/bench/stream/bench_runtime_tick --seconds 20 --rate 200
//
// Counted from the first tick with the motors enabled (the bring-up before it is skipped).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>
#include <zmq_addon.hpp>

#include "bench/support/timing.hpp"
#include "runtime/engine/runtime.hpp"
#include "tests/support/robot_runtime.hpp"
#include "transports/msgpack/frame_codec.hpp"

using namespace anim;

namespace {
using bench::quantile;

// The one call timed per period: the daemon's real-time tick.
engine::TickOutput g_out;
void tick(engine::Runtime& rt, int64_t mono) { rt.update(mono, g_out); }
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_runtime_tick: the daemon's whole tick with the robot path and CAN on"};
  double seconds = 20, rate = 200;
  bool viewer = true;
  app.add_option("--seconds", seconds, "counted time")->capture_default_str();
  app.add_option("--rate", rate, "tick rate [Hz]")->capture_default_str();
  app.add_option("--viewer", viewer, "feed the viewer's ring")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  test::RobotRuntimeRig rig;
  test::RobotRuntimeRig::Options o;
  o.rate_hz = rate;
  o.viewer = viewer;
  o.realtime = true;  // as motiond's default: the PUB sender thread asks for SCHED_FIFO too
  o.tag = "bench-rt-tick";
  if (Status st = rig.setup(ANIM_SOURCE_DIR, o); !st) {
    std::fprintf(stderr, "bench_runtime_tick: %s\n", st.message().c_str());
    return 1;
  }
  engine::Runtime& rt = rig.runtime();
  rig.start_generating();
  std::atomic<bool> counting{false}, stop_sub{false};
  std::vector<double> delivery_us;
  delivery_us.reserve(static_cast<size_t>(seconds * rate) + 16);
  std::thread sub_th([&] {
    zmq::socket_t sub(rt.zmq_context(), zmq::socket_type::sub);
    sub.set(zmq::sockopt::subscribe, rt.params().topics.pose);
    sub.set(zmq::sockopt::rcvtimeo, 100);
    sub.set(zmq::sockopt::rcvhwm, 100000);
    sub.connect(rt.stream_endpoint());
    while (!stop_sub.load()) {
      std::vector<zmq::message_t> parts;
      if (!zmq::recv_multipart(sub, std::back_inserter(parts)) || parts.size() != 2) continue;
      const int64_t now = mono_now_ns();
      auto f = mpk::decode_frame(
          std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size()));
      if (f && counting.load())
        delivery_us.push_back(static_cast<double>(now - f->t_mono_ns) / 1e3);
    }
  });

  const auto ticks = static_cast<int64_t>(seconds * rate);
  std::vector<double> work_us;
  work_us.reserve(static_cast<size_t>(ticks));
  bool realtime = false, enabled = false;
  int64_t warmup = 0;
  std::thread ticker([&] {
    realtime = bench::try_sched_fifo(40);
    bench::PeriodicGrid grid(rate);
    const int64_t warmup_limit = static_cast<int64_t>(20 * rate);  // 20 s
    while (static_cast<int64_t>(work_us.size()) < ticks) {
      grid.wait();
      const int64_t t0 = mono_now_ns();
      tick(rt, t0);
      const int64_t t1 = mono_now_ns();
      if (enabled) {
        counting = true;
        work_us.push_back(static_cast<double>(t1 - t0) / 1000.0);
      } else if (++warmup % static_cast<int64_t>(rate / 10 + 1) == 0) {
        // A status line (allocates) ten times a second, only before counting starts.
        enabled = rt.status_line().find("motors on") != std::string::npos;
        if (warmup > warmup_limit) break;
      }
      grid.resync_if_late();
    }
  });
  ticker.join();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last poses arrive
  stop_sub = true;
  sub_th.join();
  const std::string line = rt.status_line();
  const auto ps = rt.publisher_stats();
  rig.shutdown();
  if (!enabled) {
    std::fprintf(stderr, "bench_runtime_tick: motors not enabled after %lld ticks: %s\n",
                 static_cast<long long>(warmup), line.c_str());
    return 1;
  }
  const double mean = bench::mean(work_us);
  std::printf(
      "bench_runtime_tick: %zu ticks at %.0f Hz (%s) after %lld bring-up ticks; robot "
      "path + CAN (recording) + VMC%s on\n",
      work_us.size(), rate, realtime ? "SCHED_FIFO" : "normal scheduling",
      static_cast<long long>(warmup), viewer ? " + viewer ring" : "");
  std::printf("tick: mean %.1f us, p50 %.1f us, p99 %.1f us, p99.9 %.1f us, max %.1f us\n", mean,
              quantile(work_us, 0.5), quantile(work_us, 0.99), quantile(work_us, 0.999),
              quantile(work_us, 1.0));
  const double dmean = bench::mean(delivery_us);
  std::printf(
      "pose delivery (receive - t_mono_ns): n=%zu, mean %.1f us, p50 %.1f us, p99 %.1f "
      "us, max %.1f us\n",
      delivery_us.size(), dmean, quantile(delivery_us, 0.5), quantile(delivery_us, 0.99),
      quantile(delivery_us, 1.0));
  std::printf("published %llu, underrun ticks %llu; %s\n",
              static_cast<unsigned long long>(ps.published),
              static_cast<unsigned long long>(ps.underrun_ticks), line.c_str());
  return 0;
}
