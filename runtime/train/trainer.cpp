#include "runtime/train/trainer.hpp"

#include <toml++/toml.h>

#include <chrono>
#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <set>
#include <sstream>

#include "runtime/data/dataset.hpp"
#include "runtime/generate/bundle.hpp"
#include "runtime/text/from_phrases.hpp"
#include "runtime/train/session.hpp"

namespace anim::train {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) { g_stop.store(true); }

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string hms(double s) {
  if (!(s >= 0) || s > 1e8) return "?";
  const auto n = static_cast<int64_t>(s);
  std::ostringstream o;
  o << n / 3600 << "h" << std::setw(2) << std::setfill('0') << (n / 60) % 60 << "m" << std::setw(2)
    << n % 60 << "s";
  return o.str();
}

std::string step_name(int64_t step) {
  std::ostringstream o;
  o << "step-" << std::setw(9) << std::setfill('0') << step;
  return o.str();
}

// Extra files that make a checkpoint exportable as a bundle without the dataset.
struct RunInfo {
  std::string layout_name;
  skeleton::Skeleton skeleton;
  std::vector<float> mean, std;
  int fps = 30;
  std::string dataset_dir;
  std::string command_line;
};

Status write_checkpoint(TrainingSession& s, const RunInfo& info, const fs::path& ckpt_root,
                        int64_t keep, double train_loss, double val_loss, std::string* out_dir) {
  const std::string name = step_name(s.steps_done());
  const fs::path tmp = ckpt_root / (name + ".tmp");
  const fs::path dst = ckpt_root / name;
  std::error_code ec;
  fs::remove_all(tmp, ec);
  if (auto st = s.save_state(tmp.string()); !st) return st;
  generate::BundleContents bc;
  bc.fps = info.fps;
  bc.layout_name = info.layout_name;
  bc.skeleton = &info.skeleton;
  bc.mean = &info.mean;
  bc.std = &info.std;
  bc.model = &s.model();
  bc.encoder = &s.encoder();
  bc.sampling.steps = s.config().sampling.steps;
  bc.sampling.guidance = s.config().sampling.guidance;
  bc.sampling.eta = s.config().sampling.eta;
  bc.sampling.condition_blend = static_cast<int>(s.config().sampling.condition_blend);
  bc.sampling.attention_window = static_cast<int>(s.config().sampling.attention_window);
  bc.sampling.attention_window_min_t = static_cast<int>(s.config().sampling.attention_window_min_t);
  bc.sampling.attention_full_zone = static_cast<int>(s.config().sampling.attention_full_zone);
  bc.sampling.bpe_denoising_step = s.config().model.bpe_denoising_step;
  std::ostringstream tl, vl;
  tl << train_loss;
  vl << val_loss;
  bc.training = {{"steps", std::to_string(s.steps_done())},
                 {"train_loss", tl.str()},
                 {"val_loss", vl.str()},
                 {"seed", std::to_string(s.config().optim.seed)},
                 {"dataset", info.dataset_dir},
                 {"config", s.config().source},
                 {"command", info.command_line},
                 {"saved_at", utc_now()},
                 {"parameters", std::to_string(s.num_parameters())},
                 {"data_license", "CC BY-NC 4.0 (Bandai Namco Research Motion Dataset)"}};
  if (auto st = generate::write_bundle(tmp.string(), bc); !st) return st;
  fs::remove_all(dst, ec);
  fs::rename(tmp, dst, ec);
  if (ec) return error(Errc::kIoError, "cannot rename checkpoint " + tmp.string());
  {
    std::ofstream l(ckpt_root / "LATEST.tmp");
    l << name << "\n";
  }
  fs::rename(ckpt_root / "LATEST.tmp", ckpt_root / "LATEST", ec);
  if (ec) return error(Errc::kIoError, "cannot update " + (ckpt_root / "LATEST").string());
  // Keep the newest `keep` checkpoints.
  std::vector<fs::path> all;
  for (const auto& e : fs::directory_iterator(ckpt_root))
    if (e.is_directory() && e.path().filename().string().rfind("step-", 0) == 0 &&
        e.path().extension() != ".tmp")
      all.push_back(e.path());
  std::sort(all.begin(), all.end());
  for (size_t i = 0; i + static_cast<size_t>(keep) < all.size(); ++i) fs::remove_all(all[i], ec);
  *out_dir = dst.string();
  return Status::ok();
}

}  // namespace

const std::atomic<bool>& install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop;
}

Result<std::string> resolve_checkpoint(const std::string& path) {
  const fs::path p(path);
  if (fs::exists(p / "state.toml")) return p.string();
  for (const fs::path& root : {p / "checkpoints", p}) {
    std::ifstream l(root / "LATEST");
    std::string name;
    if (l >> name) {
      if (fs::exists(root / name / "state.toml")) return (root / name).string();
      return error(Errc::kNotFound,
                   (root / "LATEST").string() + " names missing checkpoint " + name);
    }
  }
  return error(Errc::kNotFound,
               "no checkpoint at " + path + " (expected state.toml or checkpoints/LATEST)");
}

Status export_bundle(const std::string& checkpoint_dir, const std::string& out_dir) {
  auto ck = resolve_checkpoint(checkpoint_dir);
  if (!ck) return ck.status();
  auto b = generate::load_bundle(*ck);  // validates every file
  if (!b) return error(b.status().code(), "checkpoint is not a loadable bundle: " + b.message());
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return error(Errc::kIoError, "cannot create " + out_dir + ": " + ec.message());
  for (const char* f : {"denoiser.animw", "text_encoder.pt", "vocab.txt", "mean.npy", "std.npy",
                        "skeleton.toml", "train_config.toml", "bundle.toml"}) {
    const fs::path src = fs::path(*ck) / f;
    if (!fs::exists(src)) continue;
    fs::copy_file(src, fs::path(out_dir) / (std::string(f) + ".tmp"),
                  fs::copy_options::overwrite_existing, ec);
    if (ec) return error(Errc::kIoError, "cannot copy " + src.string() + ": " + ec.message());
    fs::rename(fs::path(out_dir) / (std::string(f) + ".tmp"), fs::path(out_dir) / f, ec);
    if (ec) return error(Errc::kIoError, "cannot write " + out_dir + "/" + f);
  }
  return Status::ok();
}

Result<TrainSummary> run_training(const TrainConfig& cfg_in, const TrainOptions& opts) {
  std::ostream& log = opts.log ? *opts.log : std::cout;
  TrainConfig cfg = cfg_in;
  if (cfg.data_dir.empty())
    return error(Errc::kInvalidArgument, cfg.source + ": [data] dir is required");
  auto ds = data::MotionDataset::load(cfg.data_dir);
  if (!ds) return error(ds.status().code(), "dataset: " + ds.message());
  if (!cfg.model_input_feats_set) cfg.model.input_feats = ds->feature_dim();
  if (cfg.model.input_feats != ds->feature_dim())
    return error(Errc::kInvalidArgument,
                 cfg.source + ": model.input_feats " + std::to_string(cfg.model.input_feats) +
                     " but the dataset has " + std::to_string(ds->feature_dim()) + " features");
  auto vocab = text::vocabulary_from_phrases();
  if (!vocab) return vocab.status();
  torch::set_num_threads(cfg.optim.threads);

  const ClipSet train = clips_from_dataset(*ds, "train");
  const ClipSet val = clips_from_dataset(*ds, "val");
  if (train.clips.empty()) return error(Errc::kInvalidArgument, "dataset has no training clips");
  {
    // Speed augmentation names content labels: a typo would silently augment nothing.
    for (const auto& label : cfg.optim.speed_contents) {
      bool known = false;
      for (const auto& c : train.clips) known = known || c.group == label;
      if (!known) {
        std::set<std::string> labels;
        for (const auto& c : train.clips) labels.insert(c.group);
        std::string list;
        for (const auto& l : labels) list += (list.empty() ? "" : ", ") + l;
        return error(Errc::kInvalidArgument, cfg.source +
                                                 ": train.speed_contents: no training "
                                                 "clip has content '" +
                                                 label + "' (known: " + list + ")");
      }
    }
    CropSampler probe(train, cfg.optim.min_crop, cfg.optim.max_crop);
    if (auto st = probe.set_speed_augment(speed_augment_of(cfg.optim)); !st) return st;
  }
  RunInfo info;
  info.layout_name = ds->layout().name;
  info.skeleton = ds->layout().skeleton;
  info.mean = ds->mean();
  info.std = ds->std();
  info.fps = ds->fps();
  info.dataset_dir = cfg.data_dir;
  info.command_line = opts.command_line;

  TrainingSession s(cfg, std::move(*vocab), train, &val);
  const fs::path out(opts.out_dir);
  const fs::path ckpt_root = out / "checkpoints";
  std::error_code ec;
  fs::create_directories(ckpt_root, ec);
  if (ec) return error(Errc::kIoError, "cannot create " + ckpt_root.string() + ": " + ec.message());
  if (opts.resume) {
    auto ck = resolve_checkpoint(out.string());
    if (!ck) return ck.status();
    if (auto st = s.load_state(*ck); !st) return st;
    log << "resumed from " << *ck << " at step " << s.steps_done() << "\n";
  } else if (fs::exists(ckpt_root / "LATEST")) {
    return error(Errc::kInvalidArgument, ckpt_root.string() +
                                             " already holds checkpoints; pass --resume to "
                                             "continue or choose another --out");
  } else if (!opts.init_from.empty()) {
    if (auto st = s.load_weights(opts.init_from); !st) return st;
    log << "initialised from the weights of " << opts.init_from << "\n";
  }
  {
    std::ofstream c(out / "train_config.toml");
    c << to_toml_string(cfg);
  }
  log << "training: " << train.clips.size() << " train clips (" << train.total_frames()
      << " frames), " << val.clips.size() << " val clips; " << s.num_parameters()
      << " parameters; batch " << cfg.optim.batch_size << ", lr " << cfg.optim.lr << ", "
      << (cfg.optim.double_step ? "double" : "single") << " optimiser step, threads "
      << cfg.optim.threads << "\n"
      << std::flush;

  using clock = std::chrono::steady_clock;
  auto last_ckpt = clock::now();
  const int64_t start_step = s.steps_done();
  double window_loss = 0, window_time = 0, total_time = 0, last_loss = 0, val_loss = std::nan("");
  int64_t window_frames = 0, window_steps = 0, total_frames = 0;
  TrainSummary sum;
  auto checkpoint = [&]() -> Status {
    std::string dir;
    if (auto st = write_checkpoint(s, info, ckpt_root, cfg.optim.keep_checkpoints, last_loss,
                                   val_loss, &dir);
        !st)
      return st;
    sum.checkpoint_dir = dir;
    log << "checkpoint " << dir << "\n" << std::flush;
    last_ckpt = clock::now();
    return Status::ok();
  };
  bool stopped = false;
  while (s.steps_done() < cfg.optim.steps) {
    if (opts.stop && opts.stop->load()) {
      log << "stop requested at step " << s.steps_done() << "; saving\n";
      stopped = true;
      break;
    }
    if (opts.max_steps >= 0 && s.steps_done() - start_step >= opts.max_steps) {
      stopped = true;
      break;
    }
    const auto t0 = clock::now();
    StepStats st;
    try {
      st = s.step();
    } catch (const std::exception& e) {
      std::string msg = e.what();
      if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
      return error(Errc::kInternal,
                   "training step " + std::to_string(s.steps_done()) + " failed: " + msg);
    }
    const double dt = std::chrono::duration<double>(clock::now() - t0).count();
    if (!std::isfinite(st.loss))
      return error(Errc::kInternal, "loss became non-finite at step " +
                                        std::to_string(s.steps_done()) +
                                        "; last checkpoint: " + sum.checkpoint_dir);
    last_loss = st.loss;
    window_loss += st.loss;
    window_time += dt;
    total_time += dt;
    window_frames += st.valid_frames;
    total_frames += st.valid_frames;
    ++window_steps;
    const int64_t step = s.steps_done();
    if (step % cfg.optim.log_every == 0 || step == cfg.optim.steps) {
      const double sps = window_time / static_cast<double>(window_steps);
      log << "step " << step << "/" << cfg.optim.steps << "  loss " << std::setprecision(4)
          << window_loss / static_cast<double>(window_steps) << "  frames/s "
          << std::setprecision(5) << static_cast<double>(window_frames) / window_time << "  s/step "
          << std::setprecision(3) << sps << "  ETA "
          << hms(sps * static_cast<double>(cfg.optim.steps - step)) << "\n"
          << std::flush;
      window_loss = window_time = 0;
      window_frames = window_steps = 0;
    }
    if (cfg.optim.val_every > 0 && step % cfg.optim.val_every == 0) {
      val_loss = s.validate();
      log << "validation step " << step << "  val_loss " << std::setprecision(4) << val_loss << "\n"
          << std::flush;
    }
    const double since = std::chrono::duration<double>(clock::now() - last_ckpt).count();
    if (cfg.optim.checkpoint_minutes > 0 && since >= 60.0 * cfg.optim.checkpoint_minutes)
      if (auto cs = checkpoint(); !cs) return cs;
  }
  if (cfg.optim.val_batches > 0) val_loss = s.validate();
  if (auto cs = checkpoint(); !cs) return cs;
  sum.step = s.steps_done();
  sum.last_loss = last_loss;
  sum.val_loss = val_loss;
  sum.frames_per_second = total_time > 0 ? static_cast<double>(total_frames) / total_time : 0;
  log << "steps this run " << s.steps_done() - start_step << ", mean training frames/s "
      << sum.frames_per_second << ", val_loss " << val_loss << "\n";
  if (!stopped && s.steps_done() >= cfg.optim.steps) {
    sum.bundle_dir = (out / "bundle").string();
    if (auto st = export_bundle(sum.checkpoint_dir, sum.bundle_dir); !st) return st;
    log << "bundle written to " << sum.bundle_dir << "\n";
  }
  return sum;
}

}  // namespace anim::train
