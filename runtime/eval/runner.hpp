#pragma once
// `motion eval --model M --protocol P`: generates every protocol composition with a model bundle
// under each inference variant and scores it like FlowMDM's Table 1 (subsequence accuracy / FID /
// diversity; transition FID / diversity / PJ / AUJ), R replications with 95% CIs, GT row first.
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/eval/json_io.hpp"

namespace anim::eval {

struct RunOptions {
  std::string model_dir;
  std::string protocol_path;
  std::string dataset_dir;
  std::string evaluator_dir;
  std::vector<std::string> variants{"bpe", "ape", "rpe", "naive"};
  std::vector<int> steps{10};
  int reps = 10;
  int max_compositions = -1;        // per scenario; -1 = all
  int max_segments = -1;            // per composition; -1 = all
  double guidance = -1;             // <0: bundle default
  double eta = -1;                  // fast-sampler stochasticity; <0: bundle default
  int attention_window = -1;        // narrowed attention window; <0: bundle default
  int attention_window_min_t = -1;  // its lowest t; <0: bundle default
  int attention_full_zone = -1;     // full horizon near boundaries; <0: bundle default
  double jump_guard = -1;           // jump guard speed (m/s, 0 = off); <0: bundle default
  uint64_t seed = 1000;
  double j_avg = -1;  // <0: config/eval/constants.toml, else the reference
  std::string json_out;
  std::string plot_out;  // transition jerk curve PNG
  bool quick = false;
  // Resume directory: every finished replication of a (scenario, row) is stored there, and a
  // rerun with the same settings loads it instead of generating again, so a run of many hours
  // survives interruption and can be spread over several sittings. Empty = off.
  std::string resume_dir;
  // Report only what the resume directory holds: generated rows use their stored
  // replications (a row shows how many of R it has) and nothing is generated, so a run spread
  // over several sittings can be tabulated part-way. GT rows are real data and always computed.
  bool stored_only = false;
  std::vector<std::string> scenarios;  // only these scenarios; empty = all
  // Explicit (variant, steps) rows instead of every variant x every steps value, e.g. the
  // sampler-steps rows for BPE only and the ablations at one step count. Empty = the product.
  std::vector<std::pair<std::string, int>> rows;
  // Where the bundle's model and text encoder generate ("cpu", "cuda", "cuda:N";
  // model::parse_device). The evaluator's small network stays on the CPU.
  std::string device = "cpu";
};

// Applies --quick defaults (2 compositions x 8 segments per scenario, R=2, steps 10).
void apply_quick(RunOptions& o);

// Runs everything, prints the table to `out`, progress to `log`; returns the report JSON.
Result<Json> run_evaluation(const RunOptions& o, std::ostream& out, std::ostream& log);

}  // namespace anim::eval
