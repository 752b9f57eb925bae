#pragma once
// Subcommands of `motion` register themselves at static-initialisation time, so each module's
// commands live beside nothing else and main.cpp never needs editing.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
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

}  // namespace anim::cli

#define ANIM_CLI_CONCAT_(a, b) a##b
#define ANIM_CLI_CONCAT(a, b) ANIM_CLI_CONCAT_(a, b)
#define ANIM_REGISTER_COMMAND(name, fn) \
  static ::anim::cli::AutoRegister ANIM_CLI_CONCAT(anim_cli_reg_, __LINE__)(name, fn)
