// simmotors: attaches to a CAN bus and answers the MIT protocol like the robot's actuators
// (one simulated motor per joint of the robot CAN config on that bus): enter/exit/zero, PD
// control with torque limit on an inertia, a status reply for every frame. Logs tracking error.
#include <CLI/CLI.hpp>
#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>

#include "transports/can/bus.hpp"
#include "transports/can/sim_motor.hpp"

namespace can = anim::transports::can;

namespace {
std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop.store(true); }

void print_summary(std::FILE* out, const can::SimMotorGroup& g, double elapsed_s) {
  std::uint64_t cmds = 0, ignored = 0, sat = 0;
  double rms_sum = 0, worst = 0;
  std::size_t n = 0;
  std::fprintf(out, "%-28s %10s %12s %12s %10s\n", "joint", "commands", "rms_err_rad",
               "max_err_rad", "enabled");
  for (std::size_t i = 0; i < g.motors().size(); ++i) {
    const auto& m = g.motors()[i];
    const auto& s = m.stats();
    std::fprintf(out, "%-28s %10llu %12.5f %12.5f %10s\n", g.names()[i].c_str(),
                 static_cast<unsigned long long>(s.commands), s.rms_error(), s.err_max,
                 m.enabled() ? "yes" : "no");
    cmds += s.commands;
    ignored += s.ignored;
    sat += s.saturated_torque_steps;
    if (s.err_samples) {
      rms_sum += s.rms_error();
      ++n;
    }
    worst = std::max(worst, s.err_max);
  }
  std::fprintf(
      out,
      "simmotors: summary motors=%zu elapsed_s=%.2f commands=%llu ignored_while_disabled=%llu "
      "torque_saturated_steps=%llu mean_rms_error_rad=%.5f max_error_rad=%.5f\n",
      g.motors().size(), elapsed_s, static_cast<unsigned long long>(cmds),
      static_cast<unsigned long long>(ignored), static_cast<unsigned long long>(sat),
      n ? rms_sum / static_cast<double>(n) : 0.0, worst);
  std::fflush(out);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"simmotors: simulated MIT-protocol motors on a CAN bus"};
  std::string config, bus_spec, bus_name, log_path, summary_path;
  double duration = 0, log_period_ms = 10;
  app.add_option("--config", config, "robot CAN config (config/robots/*_can.toml)")->required();
  app.add_option("--bus", bus_spec, "bus spec to attach to (default: the config's)");
  app.add_option("--bus-name", bus_name, "which [buses] entry to simulate (default: first)");
  app.add_option("--duration", duration, "exit after S seconds (0 = until SIGINT/SIGTERM)");
  app.add_option("--log", log_path, "CSV of t_s,joint,p_des,p,v,tau every --log-period ms");
  app.add_option("--log-period", log_period_ms, "ms between CSV rows per joint");
  app.add_option("--summary", summary_path, "also write the exit summary to this file");
  CLI11_PARSE(app, argc, argv);

  auto cfg = can::load_robot_can_config(config);
  if (!cfg) {
    std::cerr << "simmotors: " << cfg.message() << "\n";
    return 1;
  }
  std::size_t bi = 0;
  if (!bus_name.empty()) {
    const int i = cfg->bus_index(bus_name);
    if (i < 0) {
      std::cerr << "simmotors: no bus '" << bus_name << "' in " << config << "\n";
      return 1;
    }
    bi = static_cast<std::size_t>(i);
  }
  if (bus_spec.empty()) bus_spec = cfg->buses[bi].second;
  auto bus = can::open_bus(bus_spec);
  if (!bus) {
    std::cerr << "simmotors: " << bus.message() << "\n";
    return 1;
  }
  can::SimMotorGroup group(*cfg, bi);
  std::FILE* log = nullptr;
  if (!log_path.empty()) {
    log = std::fopen(log_path.c_str(), "w");
    if (log == nullptr) {
      std::cerr << "simmotors: cannot write " << log_path << "\n";
      return 1;
    }
    std::fprintf(log, "t_s,joint,p_des,p,v,tau\n");
  }
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  std::fprintf(stderr, "simmotors: %zu motors (%s) on %s\n", group.motors().size(),
               can::to_string(cfg->protocol), bus_spec.c_str());

  const std::int64_t start = can::now_mono_ns();
  std::int64_t last = start, last_log = start;
  std::vector<can::CanFrame> replies;
  replies.reserve(256);
  while (!g_stop.load()) {
    const std::int64_t now0 = can::now_mono_ns();
    if (duration > 0 && now0 - start > static_cast<std::int64_t>(duration * 1e9)) break;
    (*bus)->wait(std::chrono::microseconds(1000));
    const std::int64_t now = can::now_mono_ns();
    // Physics up to now, then handle what arrived (replies carry the state at receipt).
    group.step(static_cast<double>(now - last) * 1e-9);
    last = now;
    can::CanFrame f, r;
    replies.clear();
    while ((*bus)->receive(f, nullptr)) {
      if (group.handle(f, &r)) replies.push_back(r);
      if (replies.size() >= 200) {
        (*bus)->send(replies);
        replies.clear();
      }
    }
    if (!replies.empty()) (*bus)->send(replies);
    if (log != nullptr && now - last_log >= static_cast<std::int64_t>(log_period_ms * 1e6)) {
      last_log = now;
      const double t = static_cast<double>(now - start) * 1e-9;
      for (std::size_t i = 0; i < group.motors().size(); ++i) {
        const auto& m = group.motors()[i];
        std::fprintf(log, "%.4f,%s,%.5f,%.5f,%.5f,%.4f\n", t, group.names()[i].c_str(),
                     m.command().p, m.position(), m.velocity(), m.torque());
      }
    }
  }
  if (log != nullptr) std::fclose(log);
  const double elapsed = static_cast<double>(can::now_mono_ns() - start) * 1e-9;
  print_summary(stdout, group, elapsed);
  if (!summary_path.empty()) {
    if (std::FILE* s = std::fopen(summary_path.c_str(), "w")) {
      print_summary(s, group, elapsed);
      std::fclose(s);
    }
  }
  return 0;
}
