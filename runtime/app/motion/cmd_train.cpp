// `motion train`: runs the C++ FlowMDM trainer (runtime/train), exports a bundle from a
// checkpoint, or averages the weights of several checkpoints into one bundle.
#include <torch/torch.h>

#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/generate/bundle_average.hpp"
#include "runtime/model/device.hpp"
#include "runtime/train/trainer.hpp"

namespace {

struct TrainArgs {
  std::string config;
  std::string out;
  bool resume = false;
  int64_t max_steps = -1;
  std::string export_ckpt;
  std::string data_dir;
  std::string init;
  std::vector<std::string> average;
  int world_size = 1;
  int rank = 0;
  std::string store = "127.0.0.1:29500";
  std::string iface;
  int dist_timeout_s = 300;
  std::string device = "cpu";
};

void reg(CLI::App& app) {
  static TrainArgs a;
  static std::string cmdline;
  auto* sub = app.add_subcommand("train", "Train the FlowMDM denoiser + text encoder (C++)");
  sub->add_option("--config", a.config, "training config TOML (config/train/<name>.toml)");
  sub->add_option("--out", a.out,
                  "run folder (checkpoints/, bundle/) or bundle folder for "
                  "--export-bundle (required; ranks above 0 write nothing)");
  sub->add_flag("--resume", a.resume, "continue from OUT/checkpoints/LATEST");
  sub->add_option("--max-steps", a.max_steps, "stop (with a checkpoint) after N steps of this run");
  sub->add_option("--data", a.data_dir, "dataset cache folder (overrides [data] dir)");
  sub->add_option("--init", a.init,
                  "fine-tune: start a new run from the weights of a bundle or checkpoint folder "
                  "(fresh optimiser, step 0)");
  sub->add_option("--export-bundle", a.export_ckpt,
                  "write a model bundle from checkpoint CKPT (a checkpoint folder or a run "
                  "folder) into --out, then exit");
  sub->add_option("--average", a.average,
                  "write a bundle into --out whose weights are the mean of these bundles or "
                  "checkpoint folders (same run and architecture), then exit")
      ->delimiter(',');
  sub->add_option("--world-size", a.world_size,
                  "data-parallel training over N processes (c10d/Gloo; one per core or machine; "
                  "each takes [train] batch_size, gradients averaged every step)")
      ->check(CLI::Range(1, 1024));
  sub->add_option("--rank", a.rank, "this process's rank, 0..N-1 (rank 0 loads, logs and saves)")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--store", a.store,
                  "HOST:PORT of rank 0's rendezvous store (rank 0 listens there; default "
                  "127.0.0.1:29500)");
  sub->add_option("--gloo-iface", a.iface,
                  "network interface for the gradient traffic (default: the store's loopback "
                  "address, else the host name's address)");
  sub->add_option("--dist-timeout", a.dist_timeout_s,
                  "seconds to wait for the other ranks (joining, and each step) before "
                  "stopping with an error")
      ->check(CLI::Range(1, 86400));
  sub->add_option("--device", a.device,
                  "where the model, batches and optimiser state live: cpu, cuda or cuda:N (cuda "
                  "needs a CUDA build of LibTorch; checkpoints are CPU tensors either way; "
                  "docs/training.md \"Devices\")")
      ->capture_default_str();
  sub->callback([] {
    if (!a.average.empty()) {
      std::cout << "averaging " << a.average.size() << " bundles\n";
      if (auto st = anim::generate::average_bundles(a.average, a.out); !st) {
        std::cerr << "motion train: " << st.message() << "\n";
        throw anim::cli::ExitCode{1};
      }
      std::cout << "bundle written to " << a.out << "\n";
      return;
    }
    if (!a.export_ckpt.empty()) {
      if (auto st = anim::train::export_bundle(a.export_ckpt, a.out); !st) {
        std::cerr << "motion train: " << st.message() << "\n";
        throw anim::cli::ExitCode{1};
      }
      std::cout << "bundle written to " << a.out << "\n";
      return;
    }
    if (a.out.empty() && a.rank == 0) {
      std::cerr << "motion train: --out is required\n";
      throw anim::cli::ExitCode{2};
    }
    if (a.config.empty()) {
      std::cerr << "motion train: --config is required (or --export-bundle / --average)\n";
      throw anim::cli::ExitCode{2};
    }
    // Refused before the config, the group and the dataset: nothing else runs on a bad device.
    auto device = anim::model::parse_device(a.device);
    if (!device) {
      std::cerr << "motion train: --device: " << device.message() << "\n";
      throw anim::cli::ExitCode{2};
    }
    auto cfg = anim::train::load_train_config(a.config);
    if (!cfg) {
      std::cerr << "motion train: " << cfg.message() << "\n";
      throw anim::cli::ExitCode{1};
    }
    if (!a.data_dir.empty()) cfg->data_dir = a.data_dir;
    anim::train::TrainOptions o;
    o.out_dir = a.out;
    o.resume = a.resume;
    o.max_steps = a.max_steps;
    o.init_from = a.init;
    o.device = *device;
    if (a.resume && !a.init.empty()) {
      std::cerr << "motion train: --init starts a new run; it cannot be combined with --resume\n";
      throw anim::cli::ExitCode{2};
    }
    o.command_line = "motion train --config " + a.config + " --out " + a.out;
    if (!a.init.empty()) o.command_line += " --init " + a.init;
    if (!device->is_cpu()) o.command_line += " --device " + a.device;
    o.stop = &anim::train::install_stop_handlers();
    std::unique_ptr<anim::train::Collective> group;
    if (a.world_size > 1 || a.rank != 0) {
      anim::train::DistOptions d;
      d.world_size = a.world_size;
      d.rank = a.rank;
      d.iface = a.iface;
      d.timeout = std::chrono::seconds(a.dist_timeout_s);
      if (auto st = anim::train::parse_store_address(a.store, &d); !st) {
        std::cerr << "motion train: " << st.message() << "\n";
        throw anim::cli::ExitCode{2};
      }
      std::cout << "rank " << a.rank << " of " << a.world_size << ": joining the group at "
                << a.store << " (waits up to " << a.dist_timeout_s << " s for the others)\n"
                << std::flush;
      auto g = anim::train::connect_gloo(d);
      if (!g) {
        std::cerr << "motion train: " << g.message() << "\n";
        throw anim::cli::ExitCode{1};
      }
      group = std::move(*g);
      o.group = group.get();
      o.command_line += " --world-size " + std::to_string(a.world_size);
    }
    auto r = anim::train::run_training(*cfg, o);
    if (!r) {
      std::cerr << "motion train: " << r.message() << "\n";
      throw anim::cli::ExitCode{1};
    }
    if (a.rank > 0) {
      std::cout << "done: rank " << a.rank << " at step " << r->step
                << " (rank 0 reports the loss and holds the checkpoint)\n";
      return;
    }
    std::cout << "done: step " << r->step << ", loss " << r->last_loss << ", val_loss "
              << r->val_loss << ", checkpoint " << r->checkpoint_dir << "\n";
  });
}

}  // namespace

ANIM_REGISTER_COMMAND("train", reg);
