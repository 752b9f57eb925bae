// bench_can: (1) MIT encode of 29 joints, (2) CanSink send (encode + simulated bus) with a
// draining receiver, (3) encode + SocketCAN write path into a socketpair, (4) latency from
// OutputFrame to the simulated motor side receiving the frames, (5) replay timing accuracy.
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <vector>

#include "runtime/robot/can_replay.hpp"
#include "transports/can/can_sink.hpp"
#include "transports/can/sim_bus.hpp"
#include "transports/can/socketcan_bus.hpp"

using namespace anim::transports;
using namespace anim::transports::can;
using namespace anim::robot;
using namespace std::chrono_literals;

namespace {
double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size())))];
}
}  // namespace

int main() {
  auto cfg = load_robot_can_config(std::string(ANIM_SOURCE_DIR) + "/config/robots/g1_can.toml");
  if (!cfg) {
    std::fprintf(stderr, "%s\n", cfg.message().c_str());
    return 1;
  }
  const std::size_t n = cfg->joints.size();
  std::vector<std::string> names;
  for (const auto& j : cfg->joints) names.push_back(j.name);
  std::vector<float> pos(n), vel(n, 0.1f);
  const std::string dir = "/tmp/anim_bench_can_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);

  // (1) encode only
  {
    const int iters = 200000;
    volatile std::uint8_t sink = 0;
    const std::int64_t t0 = now_mono_ns();
    for (int k = 0; k < iters; ++k)
      for (std::size_t j = 0; j < n; ++j) {
        const auto e = encode_command(cfg->joints[j].can_id,
                                      {0.001f * static_cast<float>(k % 1000), 0.1f, 40.f, 1.f, 0.f},
                                      cfg->joints[j].ranges);
        sink = sink + e.frame.data[1];
      }
    const double s = static_cast<double>(now_mono_ns() - t0) * 1e-9;
    std::printf(
        "encode: %d x %zu joints in %.3f s: %.0f robot frames/s, %.2f M CAN frames/s, %.1f ns/CAN "
        "frame\n",
        iters, n, s, iters / s, iters * static_cast<double>(n) / s / 1e6,
        s * 1e9 / (iters * static_cast<double>(n)));
  }

  // (2) CanSink on the simulated bus with a draining receiver thread
  {
    const std::string spec = "sim:bench?dir=" + dir;
    auto rx = open_bus(spec);
    std::atomic<bool> stop{false};
    std::atomic<std::uint64_t> received{0};
    std::thread t([&] {
      CanFrame f;
      while (!stop.load()) {
        (*rx)->wait(1ms);
        while ((*rx)->receive(f, nullptr)) received.fetch_add(1, std::memory_order_relaxed);
      }
    });
    auto cfg2 = *cfg;
    cfg2.enable_on_open = cfg2.disable_on_close = false;
    auto sink = make_can_sink({cfg2, {{"main", spec}}, ""});
    (*sink)->open();
    OutputFrame f;
    f.robot_joint_names = names;
    f.robot_position = pos;
    f.robot_velocity = vel;
    const int iters = 20000;
    const std::int64_t t0 = now_mono_ns();
    for (int k = 0; k < iters; ++k) {
      pos[k % n] = 0.001f * static_cast<float>(k % 500);
      (*sink)->send(f);
      if ((k & 63) == 0) std::this_thread::yield();  // let the receiver drain on 2 cores
    }
    const double s = static_cast<double>(now_mono_ns() - t0) * 1e-9;
    std::this_thread::sleep_for(200ms);
    stop.store(true);
    t.join();
    const auto st = (*sink)->stats();
    std::printf(
        "sink->simbus: %d robot frames (%zu joints) in %.3f s: %.0f robot frames/s, %.0f CAN "
        "frames/s; "
        "receiver got %llu of %llu CAN frames\n",
        iters, n, s, iters / s, iters * static_cast<double>(n) / s,
        static_cast<unsigned long long>(received.load()),
        static_cast<unsigned long long>(st.messages_sent));
  }

  // (3) encode + SocketCAN write path (kernel-layout frames into a socketpair)
  {
    int sv[2];
    ::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv);
    auto bus = SocketCanBus::adopt(sv[0], "fake0", {});
    std::atomic<bool> stop{false};
    std::uint64_t got = 0;
    std::thread t([&] {
      unsigned char b[72];
      while (!stop.load()) {
        if (::recv(sv[1], b, sizeof b, MSG_DONTWAIT) > 0)
          ++got;
        else
          std::this_thread::yield();
      }
      while (::recv(sv[1], b, sizeof b, MSG_DONTWAIT) > 0) ++got;
    });
    const int iters = 20000;
    std::vector<CanFrame> frames(n);
    const std::int64_t t0 = now_mono_ns();
    for (int k = 0; k < iters; ++k) {
      for (std::size_t j = 0; j < n; ++j)
        frames[j] = encode_command(cfg->joints[j].can_id, {0.01f, 0.f, 40.f, 1.f, 0.f},
                                   cfg->joints[j].ranges)
                        .frame;
      bus->send(frames);
    }
    const double s = static_cast<double>(now_mono_ns() - t0) * 1e-9;
    std::this_thread::sleep_for(100ms);
    stop.store(true);
    t.join();
    const auto st = bus->stats();
    std::printf(
        "encode+socketcan-path (socketpair): %.0f robot frames/s, %.0f CAN frames/s written, "
        "%llu coalesced latest-wins, %llu read by peer\n",
        iters / s, static_cast<double>(st.tx_frames) / s,
        static_cast<unsigned long long>(st.tx_coalesced), static_cast<unsigned long long>(got));
    ::close(sv[1]);
  }

  // (4) latency: OutputFrame handed to the sink -> frames received by the motor-side member
  {
    const std::string spec = "sim:lat?dir=" + dir;
    auto rx = open_bus(spec);
    auto cfg2 = *cfg;
    cfg2.enable_on_open = cfg2.disable_on_close = false;
    auto sink = make_can_sink({cfg2, {{"main", spec}}, ""});
    (*sink)->open();
    const int cycles = 300;  // 3 s at 100 Hz
    std::vector<std::int64_t> sent(cycles, 0);
    std::vector<std::int64_t> first_rx(cycles, 0), last_rx(cycles, 0);
    std::atomic<bool> stop{false};
    std::thread t([&] {
      CanFrame f;
      RxMeta m;
      std::size_t count = 0;
      while (!stop.load()) {
        (*rx)->wait(2ms);
        while ((*rx)->receive(f, &m)) {
          const std::size_t c = count / n, j = count % n;
          if (c < static_cast<std::size_t>(cycles)) {
            if (j == 0) first_rx[c] = m.t_mono_ns;
            if (j == n - 1) last_rx[c] = m.t_mono_ns;
          }
          ++count;
        }
      }
    });
    OutputFrame f;
    f.robot_joint_names = names;
    f.robot_position = pos;
    for (int c = 0; c < cycles; ++c) {
      sent[c] = now_mono_ns();
      f.t_mono_ns = sent[c];
      (*sink)->send(f);
      std::this_thread::sleep_for(10ms);
    }
    std::this_thread::sleep_for(50ms);
    stop.store(true);
    t.join();
    std::vector<double> l_first, l_last;
    for (int c = 0; c < cycles; ++c) {
      if (first_rx[c]) l_first.push_back(static_cast<double>(first_rx[c] - sent[c]) / 1000.0);
      if (last_rx[c]) l_last.push_back(static_cast<double>(last_rx[c] - sent[c]) / 1000.0);
    }
    std::printf(
        "latency pose->sim motor receive (%d cycles @100 Hz, %zu joints): first joint p50 %.1f us "
        "p99 %.1f us max %.1f us; "
        "all %zu joints p50 %.1f us p99 %.1f us max %.1f us\n",
        cycles, n, pct(l_first, 0.5), pct(l_first, 0.99), pct(l_first, 1.0), n, pct(l_last, 0.5),
        pct(l_last, 0.99), pct(l_last, 1.0));
  }

  // (5) replay timing: 1000 frames at irregular 0.2..15 ms gaps, raw, onto the simulated bus.
  {
    const std::string spec = "sim:rep?dir=" + dir;
    auto rx = open_bus(spec);
    std::vector<LogEntry> log;
    std::int64_t t = 0;
    for (int i = 0; i < 1000; ++i) {
      LogEntry e;
      e.t_ns = t;
      e.iface = "can0";
      e.frame.id = 1;
      e.frame.len = 2;
      e.frame.data[0] = static_cast<std::uint8_t>(i);
      log.push_back(e);
      t += (200 + (i * 7919) % 14800) * 1000LL;
    }
    // spin 0 = the previous sleep-only replayer, for comparison.
    for (auto [rt, spin] :
         {std::pair{false, 0}, std::pair{false, 2000}, std::pair{true, 0}, std::pair{true, 2000}}) {
      ReplayOptions o;
      o.to = spec;
      o.raw = true;
      o.realtime = rt;
      o.spin_us = spin;
      std::atomic<bool> stop{false};
      std::vector<std::int64_t> hdr;
      hdr.reserve(1000);
      std::thread th([&] {
        CanFrame f;
        RxMeta m;
        while (!stop.load() || hdr.size() < 1000) {
          (*rx)->wait(2ms);
          while ((*rx)->receive(f, &m)) hdr.push_back(m.t_sent_mono_ns);
          if (stop.load() && hdr.size() < 1000) break;
        }
      });
      auto rep = replay_log(log, o);
      std::this_thread::sleep_for(50ms);
      stop.store(true);
      th.join();
      std::vector<double> err, clean;
      for (std::size_t i = 1; i < hdr.size() && i < log.size(); ++i) {
        err.push_back(
            std::abs(static_cast<double>((hdr[i] - hdr[i - 1]) - (log[i].t_ns - log[i - 1].t_ns))) /
            1000.0);
        if (rep && i < rep->stall_ns.size() && rep->stall_ns[i] <= kStallNs &&
            rep->stall_ns[i - 1] <= kStallNs)
          clean.push_back(err.back());
      }
      std::size_t within = 0;
      for (double e : err) within += e < 1000.0 ? 1 : 0;
      std::printf(
          "replay timing (SCHED_FIFO %s, spin %d us): %zu frames over %.1f s, inter-frame error "
          "p50 %.1f us p95 %.1f us p99 %.1f us max %.1f us, %.1f%% within 1 ms; stalled frames "
          "%llu (max %.0f us); %zu intervals without a stall: p99 %.1f us max %.1f us\n",
          rep && rep->realtime ? "on" : "off", rep ? rep->spin_us : -1, hdr.size(),
          static_cast<double>(log.back().t_ns) * 1e-9, pct(err, 0.5), pct(err, 0.95),
          pct(err, 0.99), pct(err, 1.0),
          err.empty() ? 0.0 : 100.0 * static_cast<double>(within) / static_cast<double>(err.size()),
          rep ? static_cast<unsigned long long>(rep->frames_stalled) : 0ULL,
          rep ? rep->max_stall_us : 0.0, clean.size(), pct(clean, 0.99), pct(clean, 1.0));
    }
    // Baseline: how late does the OS wake a sleeping thread here?
    std::vector<double> wake;
    for (int i = 0; i < 500; ++i) {
      const std::int64_t target = now_mono_ns() + 2'000'000;
      timespec ts{static_cast<time_t>(target / 1'000'000'000),
                  static_cast<long>(target % 1'000'000'000)};
      ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
      wake.push_back(static_cast<double>(now_mono_ns() - target) / 1000.0);
    }
    std::printf(
        "baseline clock_nanosleep wake-up lateness (500 x 2 ms, SCHED_OTHER): p50 %.1f us p99 %.1f "
        "us max %.1f us\n",
        pct(wake, 0.5), pct(wake, 0.99), pct(wake, 1.0));
  }
  std::filesystem::remove_all(dir);
  return 0;
}
