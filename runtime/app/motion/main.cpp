// `motion`: offline tools (dataset, training, generation, evaluation, replay, ...).
#include <algorithm>
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"

int main(int argc, char** argv) {
  CLI::App app{"motion: offline tools of the FlowMDM streaming animation runtime"};
  app.require_subcommand(1);
  auto& regs = anim::cli::registry();
  std::sort(regs.begin(), regs.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  for (auto& r : regs) r.fn(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const anim::cli::ExitCode& e) {
    return e.code;
  } catch (const std::exception& e) {
    std::cerr << "motion: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
