// Streaming benchmark: runs the Runtime in-process (default model, or --fake), sends random
// say commands every [min_gap, max_gap] s and measures: real-time factor of generation,
// command latency (request received -> publish time of the first pose of the new segment),
// publish interval jitter, underruns and resident memory over the run.
#include <sys/utsname.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <random>
#include <thread>
#include <zmq_addon.hpp>

#include "runtime/engine/runtime.hpp"
#include "runtime/engine/tick_loop.hpp"
#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"

using namespace anim;
using Clock = std::chrono::steady_clock;

namespace {
int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}
double pct(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(std::ceil(q * v.size())) - 1)];
}
std::string cpu_model() {
  std::ifstream f("/proc/cpuinfo");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "?";
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_stream: real-time figures of the streaming runtime"};
  bool fake = false;
  double fake_delay = 0.0;
  std::string bundle = std::string(ANIM_SOURCE_DIR) + "/models/default";
  int commands = 100;
  double min_gap = 1.0, max_gap = 5.0, rate = 50.0, tail_s = 3.0;
  int threads = 1, steps = 0;
  app.add_flag("--fake", fake, "synthetic generator instead of the model");
  app.add_option("--bundle", bundle)->capture_default_str();
  app.add_option("--commands", commands)->capture_default_str();
  app.add_option("--min-gap", min_gap)->capture_default_str();
  app.add_option("--max-gap", max_gap)->capture_default_str();
  app.add_option("--rate", rate)->capture_default_str();
  app.add_option("--torch-threads", threads)->capture_default_str();
  app.add_option("--steps", steps, "sampler steps (0: config default)");
  auto d = engine::default_params();
  int horizon = d.stream.horizon_frames, context = d.stream.context_frames;
  int safety = d.stream.safety_frames, ih = d.stream.interrupt_horizon_frames;
  int isteps = d.stream.interrupt_steps;
  int ictx = d.stream.interrupt_context_frames;
  int blend = d.stream.blend_frames;
  double guidance = d.model.guidance, iguidance = d.stream.interrupt_guidance;
  double soft = d.publish.soft_frames;
  app.add_option("--horizon", horizon, "upcoming frames per normal cycle")->capture_default_str();
  app.add_option("--context", context, "context frames")->capture_default_str();
  app.add_option("--safety", safety, "safety_frames")->capture_default_str();
  app.add_option("--soft", soft, "[publish] soft_frames")->capture_default_str();
  app.add_option("--guidance", guidance, "CFG of normal cycles")->capture_default_str();
  app.add_option("--interrupt-horizon", ih, "0 disables interrupt cycles")->capture_default_str();
  app.add_option("--interrupt-steps", isteps)->capture_default_str();
  app.add_option("--interrupt-context", ictx,
                 "context frames of interrupt windows (-1 = --context)")
      ->capture_default_str();
  app.add_option("--blend", blend, "blend_frames of normal cycles (0 = off)")
      ->capture_default_str();
  app.add_option("--interrupt-guidance", iguidance)->capture_default_str();
  app.add_option("--fake-delay", fake_delay, "fake: ms per window frame at 10 steps")
      ->capture_default_str();
  // The daemon's [host] settings, applied the same way (A/B: --blas-threads 0, ...).
  engine::HostParams host = d.host;
  app.add_option("--blas-threads", host.blas_threads, "[host] blas_threads (0 = leave)")
      ->capture_default_str();
  app.add_option("--cpu-latency-us", host.cpu_latency_us, "[host] cpu_latency_us (-1 = none)")
      ->capture_default_str();
  app.add_option("--lock-memory", host.lock_memory, "[host] lock_memory")->capture_default_str();
  double guard = -1;
  std::string decode;
  app.add_option("--jump-guard", guard, "[model] jump_guard_speed m/s (0 = off, -1 = the bundle's)")
      ->capture_default_str();
  app.add_option("--decode", decode, "[model] decode: ric | fk | fused (default: the bundle's)");
  bool no_jerk = false;
  app.add_flag("--no-jerk", no_jerk,
               "do not keep the model frames for the boundary-jerk figure (they grow the RSS)");
  CLI11_PARSE(app, argc, argv);

  auto p = engine::default_params();
  p.model.fake = fake;
  p.model.bundle = bundle;
  p.model.torch_threads = threads;
  p.publish.rate_hz = rate;
  if (steps > 0) p.stream.steps = steps;
  p.stream.min_steps = std::min(p.stream.min_steps, p.stream.steps);
  p.stream.horizon_frames = horizon;
  p.stream.context_frames = context;
  p.stream.safety_frames = safety;
  p.publish.soft_frames = soft;
  p.stream.interrupt_horizon_frames = ih;
  p.stream.interrupt_steps = isteps;
  p.stream.interrupt_context_frames = ictx;
  p.stream.blend_frames = blend;
  p.stream.interrupt_guidance = iguidance;
  p.model.guidance = guidance;
  p.model.fake_delay_ms_per_frame = fake_delay;
  p.model.jump_guard_speed = guard;
  p.model.decode = decode;
  p.pub.endpoint = "ipc:///tmp/anim-bench-stream-" + std::to_string(getpid());
  auto rt = engine::Runtime::create(p);
  if (!rt) {
    std::cerr << "bench_stream: " << rt.message() << "\n";
    return 1;
  }
  auto& R = **rt;
  const auto host_report = engine::apply_host_tuning(host);
  if (!host_report.warnings.empty()) std::cerr << host_report.warnings;
  // Model frames as published (topic "frame"), and every cycle's boundary: jerk where a new plan
  // begins is compared with jerk elsewhere ("no discontinuity at cycle boundaries").
  std::mutex fmu;
  std::map<int64_t, std::pair<uint64_t, std::vector<float>>> model_frames;  // index -> seg, joints
  std::vector<std::pair<int64_t, bool>> boundaries;                         // frame, interrupt
  // Largest one-frame joint step of the model frames as published (after the jump guard),
  // kept without storing the frames.
  double largest_step = 0;
  int64_t steps_over_04 = 0, last_index = -2;
  std::vector<float> last_joints;
  auto on_model_frame = [&](const mpk::DecodedFrame& f) {
    std::lock_guard<std::mutex> lk(fmu);
    if (f.index == last_index + 1 && last_joints.size() == f.joints.size()) {
      double m = 0;
      for (size_t j = 0; j + 2 < f.joints.size(); j += 3)
        m = std::max(m, static_cast<double>(std::hypot(f.joints[j] - last_joints[j],
                                                       f.joints[j + 1] - last_joints[j + 1],
                                                       f.joints[j + 2] - last_joints[j + 2])));
      largest_step = std::max(largest_step, m);
      steps_over_04 += m > 0.4 ? 1 : 0;
    }
    last_index = f.index;
    last_joints = f.joints;
    if (!no_jerk) model_frames[f.index] = {f.segment_id, f.joints};
  };
  // Subscriber in-process: records the publish time of the first pose of each segment and the
  // publish timestamps (interval jitter as a subscriber sees it), and takes the model frames.
  std::mutex mu;
  std::map<uint64_t, int64_t> first_pose_ns;
  std::vector<int64_t> pose_ns;
  std::atomic<bool> stop{false};
  const std::string frame_topic = p.topics.frame;
  std::thread sub_th([&] {
    zmq::socket_t sub(R.zmq_context(), zmq::socket_type::sub);
    sub.set(zmq::sockopt::subscribe, p.topics.pose);
    sub.set(zmq::sockopt::subscribe, frame_topic);
    sub.set(zmq::sockopt::rcvtimeo, 100);
    sub.set(zmq::sockopt::rcvhwm, 100000);
    sub.connect(R.stream_endpoint());
    while (!stop) {
      std::vector<zmq::message_t> parts;
      if (!zmq::recv_multipart(sub, std::back_inserter(parts)) || parts.size() != 2) continue;
      auto f = mpk::decode_frame(
          std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size()));
      if (!f) continue;
      if (parts[0].to_string() == frame_topic) {
        on_model_frame(*f);
        continue;
      }
      std::lock_guard<std::mutex> lk(mu);
      first_pose_ns.try_emplace(f->segment_id, f->t_mono_ns);
      pose_ns.push_back(f->t_mono_ns);
    }
  });
  R.core().set_cycle_observer([&](const stream::CycleRecord& r) {
    std::lock_guard<std::mutex> lk(fmu);
    boundaries.emplace_back(r.commit_start, r.interrupt);
  });
  R.activate();
  engine::TickLoop loop(R);  // motiond's real-time loop
  loop.start();
  std::this_thread::sleep_for(std::chrono::seconds(2));  // warm-up
  const auto actions = R.generator().known_actions();
  std::mt19937 rng(42);
  std::vector<std::pair<uint64_t, int64_t>> sent;  // segment id, receive time
  std::vector<uint64_t> rss;
  const auto t_start = Clock::now();
  int64_t gen_frames0 = 0;
  for (int i = 0; i < commands; ++i) {
    mpk::Map m;
    m.emplace_back("v", mpk::Value(1));
    m.emplace_back("op", mpk::Value("say"));
    m.emplace_back("text", mpk::Value(actions[rng() % actions.size()]));
    const int64_t t0 = mono_ns();
    auto rep = mpk::decode(R.handle_request(mpk::encode(mpk::Value(std::move(m)))));
    if (rep && rep->find("segment_id"))
      sent.emplace_back(static_cast<uint64_t>(rep->find("segment_id")->as_double()), t0);
    std::uniform_real_distribution<double> gap(min_gap, max_gap);
    std::this_thread::sleep_for(std::chrono::duration<double>(gap(rng)));
    rss.push_back(engine::resident_bytes());
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(tail_s));
  const double run_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  const auto cs = R.core().stats();
  const auto ps = R.publisher_stats();
  R.deactivate();
  loop.stop();
  stop = true;
  sub_th.join();
  (void)gen_frames0;

  std::vector<double> lat;
  size_t missing = 0;
  {
    std::lock_guard<std::mutex> lk(mu);
    for (auto [id, t0] : sent) {
      auto it = first_pose_ns.find(id);
      if (it == first_pose_ns.end())
        ++missing;
      else
        lat.push_back((it->second - t0) / 1e6);
    }
  }
  std::vector<double> intervals;
  for (size_t i = 1; i < pose_ns.size(); ++i)
    intervals.push_back(std::fabs((pose_ns[i] - pose_ns[i - 1]) / 1e6 - 1000.0 / rate));
  utsname u{};
  uname(&u);
  std::printf("machine: %s, nproc %ld, %s %s\n", cpu_model().c_str(), sysconf(_SC_NPROCESSORS_ONLN),
              u.sysname, u.release);
  std::printf("model: %s\n", R.generator().describe().c_str());
  std::printf("%s\n", host_report.summary().c_str());
  std::printf(
      "run: %.1f s, %d commands (gap %.1f-%.1f s), publish %.0f Hz, torch threads %d, steps %d "
      "(now %d)\n",
      run_s, commands, min_gap, max_gap, rate, threads, p.stream.steps, cs.steps);
  std::printf(
      "generation: %llu cycles, cycle mean(ema) %.1f ms, max %.1f ms, window RTF %.2fx (%.0f "
      "frames of %d-frame horizon per cycle)\n",
      static_cast<unsigned long long>(cs.cycles), cs.ema_cycle_ms, cs.max_cycle_ms,
      cs.generation_s > 0 ? cs.generated_frames / R.generator().fps() / cs.generation_s : 0.0,
      static_cast<double>(p.stream.horizon_frames), p.stream.horizon_frames);
  std::printf(
      "window: context %d + horizon %d, guidance %.2f, safety %d, blend %d; interrupt cycles %llu "
      "(horizon %d, steps %d, guidance %.2f): mean(ema) %.1f ms, max %.1f ms; lead target %d "
      "frames\n",
      context, horizon, guidance, safety, blend,
      static_cast<unsigned long long>(cs.interrupt_cycles), ih, isteps, iguidance,
      cs.ema_interrupt_ms, cs.max_interrupt_ms, cs.lead_target_frames);
  std::printf("degraded: %s %s\n", cs.degraded ? "yes" : "no", cs.degradation.c_str());
  std::printf(
      "command latency (receive -> first pose published): n=%zu, missing %zu, p50 %.1f ms, p95 "
      "%.1f ms, max %.1f ms\n",
      lat.size(), missing, pct(lat, 0.5), pct(lat, 0.95), pct(lat, 1.0));
  std::printf(
      "publish jitter |interval-period| (publisher clock): p50 %.3f ms, p99 %.3f ms, max %.3f ms, "
      "late ticks %llu\n",
      ps.jitter_p50_us / 1000, ps.jitter_p99_us / 1000, ps.jitter_max_us / 1000,
      static_cast<unsigned long long>(ps.late_ticks));
  std::printf(
      "publish timing parts: wake-up after deadline p99 %.3f ms, max %.3f ms; tick work p99 %.3f "
      "ms, max %.3f ms\n",
      ps.wake_p99_us / 1000, ps.wake_max_us / 1000, ps.work_p99_us / 1000, ps.work_max_us / 1000);
  std::printf("publish jitter from message timestamps: n=%zu, p99 %.3f ms\n", intervals.size(),
              pct(intervals, 0.99));
  std::printf("underruns: %llu events, %llu ticks; holding at end: %s\n",
              static_cast<unsigned long long>(ps.underrun_events),
              static_cast<unsigned long long>(ps.underrun_ticks), ps.holding ? "yes" : "no");
  {
    const auto& g = cs.jump_guard;
    std::lock_guard<std::mutex> lk(fmu);
    std::printf(
        "jump guard: ran on %llu windows, jumps in %llu, spread %llu, left %llu; largest "
        "one-frame joint step before it %.3f m; as published %.3f m (%lld frames above 0.4 m)\n",
        static_cast<unsigned long long>(g.windows), static_cast<unsigned long long>(g.jump_windows),
        static_cast<unsigned long long>(g.jumps_spread),
        static_cast<unsigned long long>(g.jumps_left), g.max_step_m, largest_step,
        static_cast<long long>(steps_over_04));
  }
  if (!rss.empty())
    std::printf("RSS: first %.1f MB, last %.1f MB, max %.1f MB\n", rss.front() / 1e6,
                rss.back() / 1e6, *std::max_element(rss.begin(), rss.end()) / 1e6);

  // Jerk (paper's definition: third forward difference in m/frame^3, L1 over xyz, max over
  // joints) of the model-rate stream. "At a boundary" = the three differences that mix frames
  // of the old and the new plan of a normal cycle; frames within 15 of a segment change are
  // left out of both sets, since transitions between actions are expected to differ.
  if (!no_jerk) {
    std::lock_guard<std::mutex> lk(fmu);
    std::map<int64_t, bool> seg_change;
    int64_t prev_idx = -2;
    uint64_t prev_seg = 0;
    for (const auto& [i, v] : model_frames) {
      if (i == prev_idx + 1 && v.first != prev_seg)
        for (int64_t k = i - 15; k <= i + 15; ++k) seg_change[k] = true;
      prev_idx = i;
      prev_seg = v.first;
    }
    std::map<int64_t, bool> at_boundary;
    for (const auto& [b, intr] : boundaries)
      if (!intr)
        for (int64_t k = b - 3; k < b; ++k) at_boundary[k] = true;
    std::vector<double> jb, je;
    for (auto it = model_frames.begin(); it != model_frames.end(); ++it) {
      const int64_t k = it->first;
      auto f1 = model_frames.find(k + 1), f2 = model_frames.find(k + 2),
           f3 = model_frames.find(k + 3);
      if (f1 == model_frames.end() || f2 == model_frames.end() || f3 == model_frames.end())
        continue;
      if (seg_change.count(k)) continue;
      const auto &x0 = it->second.second, &x1 = f1->second.second, &x2 = f2->second.second,
                 &x3 = f3->second.second;
      double m = 0;
      for (size_t j = 0; j + 2 < x0.size(); j += 3) {
        double l1 = 0;
        for (size_t c = 0; c < 3; ++c)
          l1 += std::fabs(x3[j + c] - 3 * x2[j + c] + 3 * x1[j + c] - x0[j + c]);
        m = std::max(m, l1);
      }
      (at_boundary.count(k) ? jb : je).push_back(m);
    }
    auto mean = [](const std::vector<double>& v) {
      double s = 0;
      for (double x : v) s += x;
      return v.empty() ? NAN : s / static_cast<double>(v.size());
    };
    std::printf(
        "jerk at normal-cycle boundaries vs elsewhere (m/frame^3, away from segment changes): "
        "boundary n=%zu mean %.5f p95 %.5f max %.5f | elsewhere n=%zu mean %.5f p95 %.5f max "
        "%.5f | ratio of means %.2f\n",
        jb.size(), mean(jb), pct(jb, 0.95), pct(jb, 1.0), je.size(), mean(je), pct(je, 0.95),
        pct(je, 1.0), mean(jb) / mean(je));
  }
  return 0;
}
