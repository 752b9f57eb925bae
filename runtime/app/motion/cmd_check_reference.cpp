// `motion check-reference DIR`: every case of a FlowMDM reference fixture folder, max abs
// error per tensor and per case, PASS/FAIL; non-zero exit on any failure.
#include <cstdio>
#include <iostream>
#include <map>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/reference/reference_check.hpp"

namespace {

void reg(CLI::App& app) {
  auto* sub = app.add_subcommand(
      "check-reference", "Run every case of a FlowMDM reference fixture folder against this build");
  static std::string dir;
  static bool quiet = false;
  sub->add_option("DIR", dir,
                  "fixture folder (manifest.json, params/, cases/, diffusion/, metrics/)")
      ->required();
  sub->add_flag("--quiet", quiet, "print only the per-case summary");
  sub->callback([] {
    auto r = anim::diffusion::run_reference_checks(dir);
    if (!r) {
      std::cerr << "motion check-reference: " << r.message() << "\n";
      throw anim::cli::ExitCode{2};
    }
    std::map<std::string, std::pair<double, bool>> per_case;
    std::vector<std::string> order;
    int failed = 0;
    for (const auto& it : *r) {
      if (!per_case.count(it.group)) {
        order.push_back(it.group);
        per_case[it.group] = {0.0, true};
      }
      auto& pc = per_case[it.group];
      pc.first = std::max(pc.first, it.max_abs);
      pc.second = pc.second && it.pass;
      if (!it.pass) ++failed;
      if (!quiet || !it.pass)
        std::printf("  %-20s %-32s max_abs %.3e  %s%s%s\n", it.group.c_str(), it.tensor.c_str(),
                    it.max_abs, it.pass ? "PASS" : "FAIL", it.note.empty() ? "" : "  ",
                    it.note.c_str());
    }
    std::printf("summary per case:\n");
    for (const auto& g : order)
      std::printf("  %-20s max_abs %.3e  %s\n", g.c_str(), per_case[g].first,
                  per_case[g].second ? "PASS" : "FAIL");
    std::printf("%zu checks, %d failed\n", r->size(), failed);
    if (failed > 0 || r->empty()) throw anim::cli::ExitCode{1};
  });
}

}  // namespace

ANIM_REGISTER_COMMAND("check-reference", reg);
