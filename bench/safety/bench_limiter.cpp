// Per-frame cost of the limiter and of the whole SafetyLayer::update for 29 joints (Unitree G1
// size). Plain loop with steady_clock around every frame so we can report the worst frame, not
// just the mean. Scenarios go from the common case (smooth motion inside the limits: deadbeat
// pass-through) to the expensive one (every joint gets a new far-away target every frame, so
// every joint runs the braking-plan solver and the safety filter).
//   bench_safety_limiter [frames] [rate_hz]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <random>
#include <vector>

#include "runtime/safety/limiter.hpp"
#include "runtime/safety/safety_layer.hpp"

using namespace anim::safety;

namespace {

std::vector<JointLimits> g1_like(std::size_t n) {
  std::vector<JointLimits> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    auto& l = out[i];
    l.name = "joint_" + std::to_string(i);
    l.has_position_limits = true;
    l.min_position = -2.5 + 0.05 * double(i % 7);
    l.max_position = 2.5 - 0.03 * double(i % 5);
    l.has_velocity_limits = l.has_acceleration_limits = l.has_jerk_limits = true;
    l.max_velocity = 20.0 + double(i % 3) * 5;  // G1 URDF: 20-37 rad/s
    l.max_acceleration = 60.0;
    l.max_jerk = 1500.0;
  }
  return out;
}

struct Stats {
  double mean_us, p50_us, p99_us, max_us;      // wall clock
  double cpu_mean_us, cpu_p99_us, cpu_max_us;  // this thread's CPU time (excludes preemption)
};

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e6 + double(ts.tv_nsec) * 1e-3;
}

template <typename F>
Stats time_frames(int frames, F&& frame) {
  std::vector<double> us(static_cast<std::size_t>(frames)), cpu(us.size());
  for (int f = 0; f < frames; ++f) {
    const double c0 = thread_cpu_us();
    const auto t0 = std::chrono::steady_clock::now();
    frame(f);
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = thread_cpu_us();
    us[static_cast<std::size_t>(f)] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    cpu[static_cast<std::size_t>(f)] = c1 - c0;
  }
  auto summarise = [frames](std::vector<double> s, double& mean, double& p50, double& p99,
                            double& mx) {
    double sum = 0;
    for (double u : s) sum += u;
    std::sort(s.begin(), s.end());
    mean = sum / frames;
    p50 = s[static_cast<std::size_t>(0.5 * (frames - 1))];
    p99 = s[static_cast<std::size_t>(0.99 * (frames - 1))];
    mx = s.back();
  };
  Stats st{};
  double cpu_p50 = 0;
  summarise(us, st.mean_us, st.p50_us, st.p99_us, st.max_us);
  summarise(cpu, st.cpu_mean_us, cpu_p50, st.cpu_p99_us, st.cpu_max_us);
  return st;
}

void report(const char* name, const Stats& s) {
  std::printf(
      "%-46s wall mean %7.2f p50 %6.2f p99 %7.2f max %9.1f | cpu mean %6.2f p99 %6.2f max %7.2f "
      "us\n",
      name, s.mean_us, s.p50_us, s.p99_us, s.max_us, s.cpu_mean_us, s.cpu_p99_us, s.cpu_max_us);
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 20000;
  const double rate = argc > 2 ? std::atof(argv[2]) : 50.0;
  const std::size_t n = 29;
  const auto limits = g1_like(n);
  std::printf("29 joints, %d frames per scenario, %.0f Hz\n", frames, rate);
  std::vector<double> tgt(n), zero(n, 0.0);
  volatile double sink = 0;

  {
    Limiter lim;
    if (!lim.configure(limits, 1.0 / rate)) return 1;
    lim.reset(zero.data());
    report("limiter: smooth motion (pass-through)", time_frames(frames, [&](int f) {
             const double t = f / rate;
             for (std::size_t i = 0; i < n; ++i) tgt[i] = 0.8 * std::sin(2.0 * t + 0.3 * double(i));
             lim.step(tgt.data());
             sink = sink + lim.positions()[0];
           }));
  }
  {
    Limiter lim;
    if (!lim.configure(limits, 1.0 / rate)) return 1;
    lim.reset(zero.data());
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    report("limiter: new random step every frame (worst)", time_frames(frames, [&](int) {
             for (std::size_t i = 0; i < n; ++i) tgt[i] = u(rng);
             lim.step(tgt.data());
             sink = sink + lim.positions()[0];
           }));
  }
  {
    Limiter lim;
    if (!lim.configure(limits, 1.0 / rate)) return 1;
    lim.reset(zero.data());
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    report("limiter: step every 25 frames + NaN bursts", time_frames(frames, [&](int f) {
             if (f % 25 == 0) {
               for (std::size_t i = 0; i < n; ++i) tgt[i] = u(rng);
             }
             if (f % 100 > 90) tgt[3] = NAN;
             lim.step(tgt.data());
             sink = sink + lim.positions()[0];
           }));
  }
  {
    SafetyParams p;
    p.joints = limits;
    p.rate_hz = rate;
    p.enable_settle_s = 0.0;
    p.monitor_output.reference_per_frame3 = 0.016;
    p.monitor_input.reference_per_frame3 = 0.016;
    SafetyLayer layer;
    if (!layer.configure(p)) return 1;
    layer.request_enable();
    std::vector<float> ft(n);
    std::mt19937 rng(3);
    std::uniform_real_distribution<float> u(-3.0f, 3.0f);
    report("SafetyLayer::update: smooth motion", time_frames(frames, [&](int f) {
             const double t = f / rate;
             for (std::size_t i = 0; i < n; ++i)
               ft[i] = float(0.8 * std::sin(2.0 * t + 0.3 * double(i)));
             auto out = layer.update(ft.data(), n, t);
             sink = sink + out.positions[0];
           }));
    report("SafetyLayer::update: random step every frame", time_frames(frames, [&](int f) {
             for (std::size_t i = 0; i < n; ++i) ft[i] = u(rng);
             auto out = layer.update(ft.data(), n, 1000.0 + f / rate);
             sink = sink + out.positions[0];
           }));
  }
  return sink == 12345.678 ? 1 : 0;
}
