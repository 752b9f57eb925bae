// motiond: the streaming daemon. Argument parsing, signals, the command loop and the real-time
// loop (engine::TickLoop: the SCHED_FIFO thread calling Runtime::update every period); the work
// is in anim::engine::Runtime.
#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>

#include "runtime/app/motiond/sd_notify.hpp"
#include "runtime/core/clock.hpp"
#include "runtime/engine/config.hpp"
#include "runtime/engine/runtime.hpp"
#include "runtime/engine/tick_loop.hpp"
#include "transports/zmq/command_server.hpp"
#include "transports/zmq/security.hpp"

namespace fs = std::filesystem;
using anim::engine::RuntimeParams;

namespace {

// sd-daemon priority prefixes: journald files these lines at the right level.
void log(int prio, const std::string& msg) {
  std::fprintf(stderr, "<%d>motiond: %s\n", prio, msg.c_str());
}
constexpr int kErr = 3, kWarn = 4, kInfo = 6;

int g_sig_pipe[2] = {-1, -1};
void on_signal(int sig) {
  const unsigned char b = static_cast<unsigned char>(sig);
  const int saved = errno;
  [[maybe_unused]] ssize_t n = write(g_sig_pipe[1], &b, 1);
  errno = saved;
}

struct Overrides {
  std::string bundle, command, stream, idle;
  bool fake = false;
  bool viewer = false;  // --viewer: [viewer] enabled = true (the config's host/port kept)
  double rate_hz = 0;
  double fake_delay = -1;
};

std::string resolve_bundle(const std::string& b, const std::string& config_path) {
  if (b.empty() || fs::path(b).is_absolute() || fs::exists(b)) return b;
  if (!config_path.empty()) {
    const fs::path c = fs::absolute(config_path).parent_path().parent_path() / b;
    if (fs::exists(c)) return c.string();
  }
  const fs::path s = fs::path(ANIM_SOURCE_DIR) / b;
  if (fs::exists(s)) return s.string();
  return b;
}

anim::Result<RuntimeParams> load(const std::string& config, const Overrides& o) {
  RuntimeParams p = anim::engine::default_params();
  if (!config.empty()) {
    auto r = anim::engine::load_config(config, p);
    if (!r) return r.status();
    p = *r;
  }
  if (!o.bundle.empty()) p.model.bundle = o.bundle;
  if (o.fake) p.model.fake = true;
  if (o.fake_delay >= 0) p.model.fake_delay_ms_per_frame = o.fake_delay;
  if (!o.command.empty()) p.command.endpoint = o.command;
  if (!o.stream.empty()) p.pub.endpoint = o.stream;
  if (!o.idle.empty()) p.stream.idle_text = o.idle;
  if (o.rate_hz > 0) p.publish.rate_hz = o.rate_hz;
  if (o.viewer) p.viewer.enabled = true;
  p.model.bundle = resolve_bundle(p.model.bundle, config);
  // Robot-path files resolve like the bundle (so the shipped config works from any cwd).
  for (std::string* f : {&p.robot.retarget, &p.robot.urdf, &p.robot.safety, &p.robot.can_robot,
                         &p.security.secret_key_file, &p.security.clients_file})
    *f = resolve_bundle(*f, config);
  // After the --command/--stream overrides: the endpoints actually bound are the ones checked.
  for (const auto& [ep, key] : {std::pair{&p.command.endpoint, "[zmq] command"},
                                std::pair{&p.pub.endpoint, "[zmq] stream"}}) {
    if (auto st = anim::zmqt::check_bind(*ep, p.security.curve(), p.security.allow_insecure_remote,
                                         key, nullptr);
        !st)
      return st;
  }
  return p;
}

// The loud lines for endpoints open to the network without CURVE ([zmq] allow_insecure_remote).
void log_insecure_binds(const RuntimeParams& p) {
  for (const auto& [ep, key] : {std::pair{p.command.endpoint, "[zmq] command"},
                                std::pair{p.pub.endpoint, "[zmq] stream"}}) {
    std::string warning;
    if (anim::zmqt::check_bind(ep, p.security.curve(), p.security.allow_insecure_remote, key,
                               &warning) &&
        !warning.empty())
      log(kWarn, warning);
  }
}

// systemd's MONOTONIC_USEC: CLOCK_MONOTONIC in microseconds.
uint64_t mono_usec() { return static_cast<uint64_t>(anim::mono_now_ns()) / 1000; }

// --check-config: loads the model and every robot-path file like a start would, so "OK" means
// it starts (hardware aside: no GPIO, bus or socket is opened). 0, or 2 on any error.
int check_config(const RuntimeParams& params) {
  auto what = anim::engine::Runtime::check(params);
  if (!what) {
    log(kErr, "config: " + what.message());
    return 2;
  }
  // The key files too: a start would refuse a readable secret or a broken allowlist.
  auto keys = anim::zmqt::load_server_keys(params.security);
  if (!keys) {
    log(kErr, "config: " + keys.message());
    return 2;
  }
  log_insecure_binds(params);
  std::cout << "config OK: model " << (params.model.fake ? "fake" : params.model.bundle) << " ("
            << *what << "), command " << params.command.endpoint << ", stream "
            << params.pub.endpoint << ", rate " << params.publish.rate_hz << " Hz, "
            << (params.security.curve()
                    ? "CURVE (server public key " + keys->public_key + ", " +
                          std::to_string(keys->clients.size()) + " allowed clients)"
                    : std::string("no CURVE"))
            << "\n";
  return 0;
}

// Signals go through a self-pipe polled by the command loop. Handlers (not only a blocked
// mask + signalfd) because libraries may start threads before main() that would otherwise
// take SIGTERM with its default action. The pipe's read end, or -1.
int install_signal_pipe() {
  if (pipe2(g_sig_pipe, O_CLOEXEC | O_NONBLOCK) != 0) return -1;
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  for (int sig : {SIGTERM, SIGINT, SIGHUP}) sigaction(sig, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);
  return g_sig_pipe[0];
}

// What runs, once the daemon is up (the lines an operator reads first).
void log_started(anim::engine::Runtime& runtime, const std::string& command_endpoint,
                 const RuntimeParams& params) {
  if (runtime.generator().is_fake())
    log(kWarn, "running the FAKE generator (synthetic motion, not the model)");
  log(kInfo, "model: " + runtime.generator().describe());
  if (runtime.params().robot.enabled())
    log(kInfo, "robot path: " + runtime.status_line());  // says MOTORS BLOCKED when it must
  log(kInfo, "commands on " + command_endpoint + ", pose stream on " + runtime.stream_endpoint());
  if (runtime.zap())
    log(kInfo, "CURVE on both sockets: server public key " + runtime.curve_public_key() + ", " +
                   std::to_string(runtime.zap()->clients()) + " allowed client keys (" +
                   params.security.clients_file + ")");
  if (!runtime.viewer_address().empty()) {
    log(kInfo, "Foxglove viewer on " + runtime.viewer_address() +
                   " (Foxglove/Lichtblick: Open connection > Foxglove WebSocket)");
    if (runtime.viewer_page_built())
      log(kInfo, "viewer page on " + runtime.viewer_page_address() + " (open it in a browser)");
    else
      log(kWarn, "viewer page on " + runtime.viewer_page_address() +
                     " is not built (node/npm missing at build time, or target viewer_web not "
                     "built); GET / says so, Foxglove still connects");
  }
}

// Drains the signal pipe: SIGHUP reloads the config (a failed reload keeps the running one),
// SIGTERM / SIGINT end the loop (false).
bool handle_signals(int sfd, anim::engine::Runtime& runtime, const std::string& config,
                    const Overrides& o) {
  bool keep_running = true;
  unsigned char signo = 0;
  while (read(sfd, &signo, 1) == 1) {
    if (signo == SIGHUP) {
      anim::motiond::notify("RELOADING=1\nMONOTONIC_USEC=" + std::to_string(mono_usec()));
      runtime.reopen_logs();  // first: logrotate's move must not depend on the new config
      // The allowlist next, also whether or not the config parses: revoking a key must not
      // wait for an unrelated config fix.
      if (auto a = runtime.reload_allowlist(); !a)
        log(kErr, a.message());
      else if (!a->empty())
        log(kInfo, *a);
      auto np = load(config, o);
      if (!np) {
        log(kErr, "reload failed, keeping the running config: " + np.message());
      } else if (auto r = runtime.reload(*np); !r) {
        log(kErr, r.message());
      } else {
        log(kInfo, "config reloaded: " + *r);
      }
      anim::motiond::notify("READY=1");
    } else {
      log(kInfo, std::string("received ") + (signo == SIGTERM ? "SIGTERM" : "SIGINT") +
                     ": settling to a hold and exiting");
      keep_running = false;
    }
  }
  return keep_running;
}

// The main loop's timers: a status line to systemd every 2 s (and the warnings that wait for
// it), and the systemd watchdog fed only while the real-time tick is alive.
class Housekeeping {
 public:
  explicit Housekeeping(anim::engine::Runtime& runtime)
      : runtime_(runtime), wd_(anim::motiond::watchdog_usec()) {}
  void run(std::chrono::steady_clock::time_point now) {
    if (now - last_status_ > std::chrono::seconds(2)) {
      last_status_ = now;
      runtime_.sample_host();
      anim::motiond::notify("STATUS=" + runtime_.status_line());
      if (const std::string w = runtime_.jump_guard_warning(); !w.empty()) log(kWarn, w);
      if (runtime_.zap())
        if (const std::string w = runtime_.zap()->take_refusal_report(); !w.empty()) log(kWarn, w);
    }
    if (wd_ > 0 && now - last_wd_ > std::chrono::microseconds(wd_ / 2)) {
      last_wd_ = now;
      // The tick reads the e-stop and commands the motors; if its loop has stalled, a live
      // main thread must not tell systemd that all is well.
      const bool ticking = runtime_.publisher_ticking(static_cast<int64_t>(wd_) * 1000 / 2);
      if (ticking)
        anim::motiond::notify("WATCHDOG=1");
      else if (!publisher_stalled_)
        log(kErr, "publisher thread stalled: no longer feeding the systemd watchdog");
      publisher_stalled_ = !ticking;
    }
  }

 private:
  anim::engine::Runtime& runtime_;
  const uint64_t wd_;
  std::chrono::steady_clock::time_point last_status_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_wd_ = last_status_;
  bool publisher_stalled_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motiond: text-driven motion streaming daemon (FlowMDM, ZeroMQ)"};
  std::string config;
  Overrides o;
  bool check_only = false;
  app.add_option("-c,--config", config, "TOML config (see config/motiond.toml)");
  app.add_option("--bundle", o.bundle, "model bundle directory (overrides [model] bundle)");
  app.add_flag("--fake", o.fake, "use the synthetic generator instead of the model (testing)");
  app.add_option("--fake-delay-ms", o.fake_delay, "simulated cost per window frame of --fake");
  app.add_option("--command", o.command, "command endpoint (overrides [zmq] command)");
  app.add_option("--stream", o.stream, "pose stream endpoint (overrides [zmq] stream)");
  app.add_option("--idle", o.idle, "idle action text (overrides [stream] idle_text)");
  app.add_option("--rate", o.rate_hz, "publish rate [Hz] (overrides [publish] rate_hz)");
  app.add_flag("--viewer", o.viewer,
               "serve the viewer page and the Foxglove WebSocket (sets [viewer] enabled; host "
               "and port from the config, default 127.0.0.1:8765)");
  app.add_flag("--check-config", check_only,
               "load the config, the model and the robot-path files, print what would run and "
               "exit (2 on any error); opens no socket, bus or GPIO");
  CLI11_PARSE(app, argc, argv);

  auto params = load(config, o);
  if (!params) {
    log(kErr, "config: " + params.message());
    return 2;
  }
  if (check_only) return check_config(*params);

  const int sfd = install_signal_pipe();
  if (sfd < 0) {
    log(kErr, "pipe2 failed");
    return 1;
  }

  if (params->viewer.enabled) {
    std::string warning;
    if (auto st = anim::foxglove::check_viewer_bind(params->viewer, &warning); !st) {
      log(kErr, "config: " + st.message());
      return 2;
    }
    if (!warning.empty()) log(kWarn, warning);  // loud: an unauthenticated open port
  }
  log_insecure_binds(*params);
  log(kInfo, std::string("loading ") +
                 (params->model.fake ? "fake generator" : "model " + params->model.bundle));
  auto rt = anim::engine::Runtime::create(*params);
  if (!rt) {
    log(kErr, rt.message());
    return 1;
  }
  auto& runtime = **rt;
  const auto host = anim::engine::apply_host_tuning(params->host);
  log(kInfo, host.summary());
  if (!host.warnings.empty()) log(kWarn, host.warnings.substr(0, host.warnings.size() - 1));
  anim::zmqt::CommandServerParams command = params->command;
  command.security = runtime.bind_security();
  auto server = anim::zmqt::CommandServer::bind(runtime.zmq_context(), command);
  if (!server) {
    log(kErr, server.message());
    return 1;
  }
  if (auto s = runtime.activate(); !s) {
    log(kErr, s.message());
    return 1;
  }
  // The real-time tick from here on: one Runtime::update per [publish] rate_hz period.
  anim::engine::TickLoop tick_loop(runtime);
  tick_loop.start();
  log_started(runtime, (*server)->endpoint(), *params);
  anim::motiond::notify("READY=1\nSTATUS=streaming: " + runtime.status_line());

  Housekeeping housekeeping(runtime);
  bool stop = false;
  int exit_code = 0;
  const auto handler = [&](std::string_view req) { return runtime.handle_request(req); };
  const auto framing = [&](const std::string& what) { return runtime.framing_error_reply(what); };
  while (!stop) {
    bool sig_ready = false;
    (*server)->poll_once(100, handler, framing, sfd, &sig_ready);
    if (sig_ready && !handle_signals(sfd, runtime, config, o)) stop = true;
    if (runtime.shutdown_requested()) {
      log(kInfo, "shutdown requested by a client");
      // Let the reply leave before the socket closes.
      (*server)->poll_once(10, handler, framing);
      stop = true;
    }
    housekeeping.run(std::chrono::steady_clock::now());
  }
  anim::motiond::notify("STOPPING=1");
  runtime.request_shutdown();
  runtime.deactivate();  // settles and stops the motors: the loop still ticks meanwhile
  tick_loop.stop();
  log(kInfo, "stopped: " + runtime.status_line());
  return exit_code;
}
