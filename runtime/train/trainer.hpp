#pragma once
// `motion train`: the full run on the dataset cache — progress lines, periodic validation,
// checkpoints every few minutes and on a stop request (SIGINT/SIGTERM/SIGHUP), exact resume, and
// the model bundle at the end.
#include <atomic>
#include <iosfwd>
#include <string>

#include "runtime/core/status.hpp"
#include "runtime/train/collective.hpp"
#include "runtime/train/train_config.hpp"

namespace anim::train {

struct TrainOptions {
  std::string out_dir;  // checkpoints/ and bundle/ go here
  // Continue from out_dir/checkpoints/LATEST (or, if that one is damaged, the newest checkpoint
  // that loads). Refused when the checkpoint's dataset or architecture differs from this run's.
  bool resume = false;
  std::string init_from;     // new run starting from these weights (bundle or checkpoint)
  int64_t max_steps = -1;    // stop (with a checkpoint) after this many steps of this invocation
  std::string command_line;  // recorded in the bundle's provenance
  const std::atomic<bool>* stop = nullptr;  // set by a signal handler
  std::ostream* log = nullptr;              // default std::cout
  // Data-parallel group (nullptr = this process alone). Rank 0 loads (--resume / --init),
  // validates, logs progress and writes every checkpoint and the bundle; the other ranks take
  // its state at the start and write nothing. A stop request on any rank stops all of them at
  // the same step; a rank that fails or stops answering stops the others with an error (rank 0
  // first saving a checkpoint of the last completed step).
  Collective* group = nullptr;
  // Where the model, batches and optimiser state live (`--device`; refused up front when this
  // LibTorch cannot use it, model::check_device). Checkpoints hold CPU tensors either way.
  torch::Device device = torch::kCPU;
};

struct TrainSummary {
  int64_t step = 0;
  double last_loss = 0;
  double val_loss = 0;
  double frames_per_second = 0;
  std::string checkpoint_dir;
  std::string bundle_dir;  // empty unless the run reached config.optim.steps
};

Result<TrainSummary> run_training(const TrainConfig& cfg, const TrainOptions& opts);

// Writes a bundle from a checkpoint folder (as written by run_training) into out_dir.
Status export_bundle(const std::string& checkpoint_dir, const std::string& out_dir);

// Resolves "DIR" (a checkpoint) or "RUN_DIR" (uses RUN_DIR/checkpoints/LATEST).
Result<std::string> resolve_checkpoint(const std::string& path);

// Installs SIGINT/SIGTERM/SIGHUP handlers that set the returned flag (the training loop finishes
// its step, saves and exits 0); SIGHUP stays ignored if it was (nohup). Ignores SIGPIPE.
const std::atomic<bool>& install_stop_handlers();

}  // namespace anim::train
