#pragma once
// Subcommands of `motion` register themselves at static-initialisation time, so each module's
// commands live beside nothing else and main.cpp never needs editing.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <functional>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

namespace anim::cli {

// Called with the top-level app; adds one subcommand (and its callback).
using Registrar = std::function<void(CLI::App&)>;

struct Registration {
  std::string name;
  Registrar fn;
};

inline std::vector<Registration>& registry() {
  static std::vector<Registration> r;
  return r;
}

struct AutoRegister {
  AutoRegister(std::string name, Registrar fn) {
    registry().push_back({std::move(name), std::move(fn)});
  }
};

// Thrown from a subcommand callback to end the program with a code after printing a message.
struct ExitCode {
  int code;
};

// A command's error exit: prints "<prefix> <sub>: <msg>" (or "<prefix>: <msg>") to stderr and
// ends the program with `code` (by throwing ExitCode). Each cmd_*.cpp holds one, e.g.
// `constexpr anim::cli::Fail fail{"motion bvh"};` then `fail("info", st.message());`.
struct Fail {
  std::string_view prefix;
  [[noreturn]] void operator()(std::string_view sub, std::string_view msg) const {
    std::cerr << prefix << ' ' << sub << ": " << msg << "\n";
    throw ExitCode{1};
  }
  [[noreturn]] void operator()(std::string_view msg, int code = 1) const {
    std::cerr << prefix << ": " << msg << "\n";
    throw ExitCode{code};
  }
};

// Ctrl-C / SIGTERM for a command that runs until stopped (`motion replay`, `motion can record`):
// the handler only sets this flag, which the command's loop polls.
inline std::atomic<bool>& stop_requested() noexcept {
  static std::atomic<bool> flag{false};
  return flag;
}
inline void install_stop_signals() {
  (void)stop_requested();  // initialised before a handler can run
  struct sigaction sa {};
  sa.sa_handler = [](int) { stop_requested().store(true); };
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

}  // namespace anim::cli

#define ANIM_CLI_CONCAT_(a, b) a##b
#define ANIM_CLI_CONCAT(a, b) ANIM_CLI_CONCAT_(a, b)
#define ANIM_REGISTER_COMMAND(name, fn) \
  static ::anim::cli::AutoRegister ANIM_CLI_CONCAT(anim_cli_reg_, __LINE__)(name, fn)
