// `motion dataset ...`: build and inspect the training set cache.
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/data/dataset.hpp"

namespace {

constexpr anim::cli::Fail fail{"motion dataset"};

void reg(CLI::App& app) {
  auto* sub = app.add_subcommand("dataset", "Training set: build the cache, print its summary");
  sub->require_subcommand(1);

  auto* build = sub->add_subcommand(
      "build", "Read both Bandai Namco archives and write DIR/dataset.bin (+ mean/std/clips.tsv)");
  static anim::data::BuildOptions opt;
  opt.data_dir = std::string(ANIM_SHARED_DIR) + "/data/bandai-namco";
  build->add_option("--out", opt.out_dir, "output folder")->required();
  build->add_option("--data", opt.data_dir, "folder with the two .tar.xz archives")
      ->capture_default_str();
  build->add_option("--work", opt.work_dir, "extraction folder (default DIR/.extract, removed)");
  build->add_flag("--keep-extracted", opt.keep_extracted, "keep the extracted BVH files");
  build->add_option("--seed", opt.seed, "split seed")->capture_default_str();
  build->add_option("--threads", opt.threads, "parser threads")->capture_default_str();
  build->add_option("--max-clips", opt.max_clips, "use only N clips (quick tests)");
  build->callback([] {
    if (auto s = anim::data::build_dataset(opt, std::cout); !s) fail("build", s.message());
  });

  auto* info = sub->add_subcommand("info", "Load DIR/dataset.bin and print its summary");
  static std::string dir;
  info->add_option("DIR", dir, "dataset folder")->required();
  info->callback([] {
    auto ds = anim::data::MotionDataset::load(dir);
    if (!ds) fail("info", ds.message());
    std::cout << anim::data::summarize(ds->clips(), ds->fps());
    std::cout << "features: " << ds->feature_dim() << "-D, layout " << ds->layout().name << ", "
              << ds->skeleton().num_joints() << " joints\n";
  });
}

}  // namespace

ANIM_REGISTER_COMMAND("dataset", reg);
