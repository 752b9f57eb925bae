#include "runtime/train/trainer.hpp"

#include <toml++/toml.h>

#include <chrono>
#include <csignal>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <optional>
#include <set>
#include <sstream>

#include "runtime/core/npy.hpp"
#include "runtime/core/strings.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/generate/bundle.hpp"
#include "runtime/model/device.hpp"
#include "runtime/text/from_phrases.hpp"
#include "runtime/train/file_io.hpp"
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

// step-NNNNNNNNN exactly: not the .tmp folders being written nor the .broken ones set aside.
bool is_step_dir(const fs::path& p) {
  const std::string n = p.filename().string();
  if (n.size() != 14 || n.rfind("step-", 0) != 0) return false;
  for (size_t i = 5; i < n.size(); ++i)
    if (n[i] < '0' || n[i] > '9') return false;
  return true;
}

// The dataset a checkpoint's weights were trained on: they only fit this normalisation, feature
// layout and frame rate, so --resume refuses another (checkpoint file dataset.toml).
struct DataFingerprint {
  std::string layout;
  int64_t feature_dim = 0;
  int64_t fps = 0;
  std::string normalisation;  // fnv1a64 of mean then std (float32 bits); empty = unknown
  std::string dir;            // where it was read from, for messages only
};

std::string normalisation_hash(const std::vector<float>& mean, const std::vector<float>& stdv) {
  uint64_t h = 14695981039346656037ULL;
  for (const auto* v : {&mean, &stdv})
    for (const float x : *v) {
      uint32_t bits = 0;
      std::memcpy(&bits, &x, sizeof bits);
      for (int b = 0; b < 4; ++b) {
        h ^= (bits >> (8 * b)) & 0xffU;
        h *= 1099511628211ULL;
      }
    }
  std::ostringstream o;
  o << "fnv1a64:" << std::hex << std::setw(16) << std::setfill('0') << h;
  return o.str();
}

// Ranks that would average gradients of different data or networks: refused on every rank that
// differs from rank 0 (fnv hash of the normalisation, feature count, parameters, batch size).
Status check_same_setup(Collective& g, const DataFingerprint& d, int64_t params, int64_t batch) {
  uint64_t h = 0;
  if (d.normalisation.size() > 8) h = std::stoull(d.normalisation.substr(8), nullptr, 16);
  const std::vector<double> mine{static_cast<double>(h >> 32), static_cast<double>(h & 0xffffffffU),
                                 static_cast<double>(d.feature_dim), static_cast<double>(params),
                                 static_cast<double>(batch)};
  auto t = torch::tensor(mine, torch::kDouble);
  g.broadcast_from_root(t);
  auto a = t.accessor<double, 1>();
  static const char* kWhat[] = {"dataset normalisation", "dataset normalisation", "feature count",
                                "parameter count", "batch size"};
  for (int64_t i = 0; i < 5; ++i)
    if (a[i] != mine[static_cast<size_t>(i)])
      return error(Errc::kInvalidArgument,
                   "rank " + std::to_string(g.rank()) + ": " + kWhat[i] +
                       " differs from rank 0's; every rank needs the same dataset cache and "
                       "training config");
  return Status::ok();
}

std::string describe(const DataFingerprint& f) {
  return f.dir + " (layout " + f.layout + ", " + std::to_string(f.feature_dim) + " features, " +
         std::to_string(f.fps) + " fps, normalisation " +
         (f.normalisation.empty() ? "unknown" : f.normalisation) + ")";
}

// Extra files that make a checkpoint exportable as a bundle without the dataset.
struct RunInfo {
  std::string layout_name;
  skeleton::Skeleton skeleton;
  std::vector<float> mean, std;
  int fps = 30;
  std::string dataset_dir;
  std::string command_line;
  DataFingerprint data;
  // Lineage of an --init run: the bundle it started from and the steps and frames behind it
  // (its [training] total_steps / total_frames_seen, else steps / frames_seen), so each
  // bundle states everything its weights have seen.
  std::string init_from;
  int64_t init_total_steps = 0, init_total_frames = 0;
  bool init_lineage_known = false;
};

// What a bundle or checkpoint `dir` says of its lineage: the run it continues ([training]
// init_from, empty when none) and the steps and frames behind its weights, from total_steps /
// total_frames_seen, or from its own steps / frames_seen when it started from nothing. False
// (and 0) when it does not say.
bool read_lineage(const fs::path& dir, int64_t* steps, int64_t* frames, std::string* init_from) {
  *steps = *frames = 0;
  init_from->clear();
  try {
    const auto t = toml::parse_file((dir / "bundle.toml").string());
    auto num = [&](const char* key) -> std::optional<int64_t> {
      const auto v = t["training"][key].value<std::string>();
      if (!v) return std::nullopt;
      try {
        return std::stoll(*v);
      } catch (const std::exception&) {
        return std::nullopt;
      }
    };
    const auto from = t["training"]["init_from"].value<std::string>();
    if (from && *from != "none") *init_from = *from;
    auto st = num("total_steps"), fr = num("total_frames_seen");
    if (!st && init_from->empty()) {
      st = num("steps");
      fr = num("frames_seen");
    }
    if (!st || !fr) return false;
    *steps = *st;
    *frames = *fr;
    return true;
  } catch (const toml::parse_error&) {
    return false;
  }
}

std::string fingerprint_toml(const DataFingerprint& f) {
  toml::table t{{"layout", f.layout},
                {"feature_dim", f.feature_dim},
                {"fps", f.fps},
                {"normalisation", f.normalisation},
                {"dir", f.dir}};
  std::ostringstream o;
  o << "# The dataset these weights were trained on; --resume refuses another.\n" << t << "\n";
  return o.str();
}

// kNotFound: a checkpoint from before dataset.toml (the caller falls back to its bundle files);
// any other error: the checkpoint is damaged.
Result<DataFingerprint> read_fingerprint(const fs::path& ckpt) {
  const fs::path p = ckpt / "dataset.toml";
  if (!fs::exists(p)) return error(Errc::kNotFound, p.string() + ": missing");
  try {
    const auto t = toml::parse_file(p.string());
    DataFingerprint f;
    const auto layout = t["layout"].value<std::string>();
    const auto dim = t["feature_dim"].value<int64_t>();
    const auto fps = t["fps"].value<int64_t>();
    const auto norm = t["normalisation"].value<std::string>();
    if (!layout || !dim || !fps || !norm)
      return error(Errc::kParseError,
                   p.string() + ": needs layout, feature_dim, fps and normalisation");
    f.layout = *layout;
    f.feature_dim = *dim;
    f.fps = *fps;
    f.normalisation = *norm;
    f.dir = t["dir"].value_or(std::string("?"));
    return f;
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError, p.string() + ": " + std::string(e.description()));
  }
}

// The same facts from the bundle every checkpoint holds (bundle.toml, mean.npy, std.npy).
Result<DataFingerprint> fingerprint_from_bundle(const fs::path& ckpt) {
  try {
    const auto t = toml::parse_file((ckpt / "bundle.toml").string());
    auto mean = npy::read((ckpt / "mean.npy").string());
    if (!mean) return mean.status();
    auto stdv = npy::read((ckpt / "std.npy").string());
    if (!stdv) return stdv.status();
    DataFingerprint f;
    f.layout = t["bundle"]["feature_layout"].value_or(std::string("?"));
    f.feature_dim = t["bundle"]["feature_dim"].value_or(int64_t{0});
    f.fps = t["bundle"]["fps"].value_or(int64_t{0});
    f.normalisation = normalisation_hash(mean->to_float(), stdv->to_float());
    f.dir = t["training"]["dataset"].value_or(std::string("?"));
    return f;
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError,
                 (ckpt / "bundle.toml").string() + ": " + std::string(e.description()));
  }
}

// Hard error (kInvalidArgument) when the checkpoint was trained on other data; other errors
// mean the checkpoint is damaged.
Status check_dataset(const fs::path& ckpt, const DataFingerprint& now, std::ostream& log) {
  auto was = read_fingerprint(ckpt);
  if (!was && was.status().code() == Errc::kNotFound) {
    was = fingerprint_from_bundle(ckpt);
    if (!was) {
      log << "warning: " << ckpt.string()
          << " records no dataset (written before dataset.toml) and its mean.npy/std.npy do "
             "not read ("
          << was.message() << "); make sure this is the dataset it was trained on\n";
      return Status::ok();
    }
    log << "warning: " << ckpt.string()
        << " records no dataset (written before dataset.toml); compared the normalisation "
           "of its bundle instead\n";
  }
  if (!was) return was.status();
  if (was->layout == now.layout && was->feature_dim == now.feature_dim && was->fps == now.fps &&
      was->normalisation == now.normalisation)
    return Status::ok();
  return error(Errc::kInvalidArgument,
               "--resume: checkpoint " + ckpt.string() + " was trained on dataset " +
                   describe(*was) + " but this run's dataset is " + describe(now) +
                   "; its weights only fit the data they were trained on. Resume with that "
                   "dataset cache ([data] dir / --data) or start a new run in another --out");
}

// Architecture keys: weights of the same shapes can still mean a different model (2 heads of 32
// vs 4 of 16), so they are compared by value. Dropouts and the recipe may change on resume.
constexpr const char* kArchitectureKeys[][2] = {
    {"model", "input_feats"}, {"model", "latent_dim"}, {"model", "num_layers"},
    {"model", "heads"},       {"model", "dim_head"},   {"model", "ff_size"},
    {"model", "clip_dim"},    {"model", "rotary_dim"}, {"model", "rpe_horizon"},
    {"text", "embed_dim"},    {"text", "hidden_dim"},  {"text", "layers"},
    {"text", "heads"},        {"text", "max_tokens"}};

// The checkpoint's train_config.toml; an error means the checkpoint is damaged.
Result<toml::table> read_checkpoint_config(const fs::path& ckpt) {
  const fs::path p = ckpt / "train_config.toml";
  try {
    auto t = toml::parse_file(p.string());
    if (!t["model"].is_table() || !t["text"].is_table())
      return error(Errc::kParseError, p.string() + ": no [model] and [text] tables");
    return t;
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError, p.string() + ": " + std::string(e.description()));
  }
}

// Keys absent from an older checkpoint's config are not compared.
Status check_architecture(const fs::path& ckpt, const toml::table& was, const TrainConfig& cfg) {
  const auto now = toml::parse(to_toml_string(cfg));
  std::string diff;
  for (const auto& [table, key] : kArchitectureKeys) {
    const auto a = was[table][key].value<int64_t>();
    const auto b = now[table][key].value<int64_t>();
    if (a && b && *a != *b)
      diff += std::string(diff.empty() ? "" : "; ") + table + "." + key + " " + std::to_string(*a) +
              " in the checkpoint vs " + std::to_string(*b) + " now";
  }
  // The output parameterisation changes what the same weights mean (absent = x0).
  const auto pa = was["model"]["prediction"].value_or(std::string("x0"));
  const auto pb = now["model"]["prediction"].value_or(std::string("x0"));
  if (pa != pb)
    diff += std::string(diff.empty() ? "" : "; ") + "model.prediction " + pa +
            " in the checkpoint vs " + pb + " now";
  const auto sa = was["model"]["skip_sigma"].value_or(1.0);
  const auto sb = now["model"]["skip_sigma"].value_or(1.0);
  if (pa == "x0_skip" && pa == pb && sa != sb)
    diff += std::string(diff.empty() ? "" : "; ") + "model.skip_sigma " + std::to_string(sa) +
            " in the checkpoint vs " + std::to_string(sb) + " now";
  // The number of diffusion steps changes the schedule the optimiser state was built on (absent
  // = 1000); --init may change it (the fine-tune from a T = 1000 bundle), --resume may not.
  const auto ta = was["model"]["diffusion_steps"].value_or(int64_t{1000});
  const auto tb = now["model"]["diffusion_steps"].value_or(int64_t{1000});
  if (ta != tb)
    diff += std::string(diff.empty() ? "" : "; ") + "model.diffusion_steps " + std::to_string(ta) +
            " in the checkpoint vs " + std::to_string(tb) + " now";
  if (diff.empty()) return Status::ok();
  return error(Errc::kInvalidArgument, "--resume: the model architecture of " + cfg.source +
                                           " differs from checkpoint " +
                                           (ckpt / "train_config.toml").string() + ": " + diff +
                                           ". Resume with the configuration the run started with");
}

// Loads the checkpoint LATEST names into `s`, or, when that one is missing or damaged (an
// earlier failed write), the newest one that loads, with a warning; damaged ones are renamed
// to *.broken so that pruning cannot keep them in place of good ones. A checkpoint of another
// dataset or architecture is an error, not a reason to go further back.
Result<std::string> resume_run(TrainingSession& s, const TrainConfig& cfg,
                               const DataFingerprint& data, const fs::path& ckpt_root,
                               std::ostream& log) {
  std::vector<fs::path> candidates;
  std::vector<std::string> problems;  // why a newer checkpoint was passed over
  {
    std::ifstream l(ckpt_root / "LATEST");
    std::string name;
    if (!l)
      problems.push_back((ckpt_root / "LATEST").string() + " is missing");
    else if (!(l >> name))
      problems.push_back((ckpt_root / "LATEST").string() + " is empty");
    else if (!fs::is_directory(ckpt_root / name))
      problems.push_back((ckpt_root / "LATEST").string() + " names missing checkpoint " + name);
    else
      candidates.push_back(ckpt_root / name);
  }
  std::vector<fs::path> others;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(ckpt_root, ec))
    if (e.is_directory() && is_step_dir(e.path()) &&
        (candidates.empty() || e.path() != candidates.front()))
      others.push_back(e.path());
  std::sort(others.rbegin(), others.rend());
  candidates.insert(candidates.end(), others.begin(), others.end());

  std::vector<fs::path> broken;
  for (const auto& c : candidates) {
    Status st = Status::ok();
    if (auto was = read_checkpoint_config(c); !was)
      st = was.status();
    else if (auto arch = check_architecture(c, *was, cfg); !arch)
      return arch;
    if (st) {
      st = check_dataset(c, data, log);
      if (!st && st.code() == Errc::kInvalidArgument) return st;
    }
    if (st) st = s.load_state(c.string());
    if (!st) {
      problems.push_back(st.message());
      broken.push_back(c);
      continue;
    }
    if (!problems.empty()) {
      log << "warning: resuming from " << c.string()
          << ", the newest checkpoint that loads, because:\n";
      for (const auto& p : problems) log << "  " << p << "\n";
      for (const auto& b : broken) {
        fs::rename(b, b.string() + ".broken", ec);
        log << "  " << (ec ? "could not rename " : "renamed ") << b.string() << " to " << b.string()
            << ".broken" << (ec ? ": " + ec.message() : std::string()) << "\n";
      }
    }
    return c.string();
  }
  std::string why;
  for (const auto& p : problems) why += "\n  " + p;
  return error(Errc::kNotFound, "--resume: no checkpoint in " + ckpt_root.string() +
                                    " can be resumed:" + (why.empty() ? " none found" : why));
}

Status write_checkpoint(TrainingSession& s, const RunInfo& info, const fs::path& ckpt_root,
                        int64_t keep, double train_loss, double val_loss, std::string* out_dir) {
  const std::string name = step_name(s.steps_done());
  const fs::path tmp = ckpt_root / (name + ".tmp");
  const fs::path dst = ckpt_root / name;
  std::error_code ec;
  fs::remove_all(tmp, ec);
  // A failed checkpoint must not stay behind filling the disk that made it fail.
  auto failed = [&](Status st) {
    fs::remove_all(tmp, ec);
    return st;
  };
  if (auto st = s.save_state(tmp.string()); !st) return failed(st);
  if (auto st = write_text_file(tmp / "dataset.toml", fingerprint_toml(info.data)); !st)
    return failed(st);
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
  bc.sampling.jump_guard_speed = s.config().sampling.jump_guard_speed;
  bc.sampling.jump_guard_deviation = s.config().sampling.jump_guard_deviation;
  bc.sampling.decode = s.config().sampling.decode;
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
                 {"frames_seen", std::to_string(s.frames_seen())},
                 {"init_from", info.init_from.empty() ? "none" : info.init_from},
                 {"weights", s.has_ema() ? "ema" : "live"},
                 {"data_license", "CC BY-NC 4.0 (Bandai Namco Research Motion Dataset)"}};
  // Totals only when the whole lineage is known: an --init bundle that states none (written
  // before these keys) leaves them to the model card.
  if (info.init_from.empty() || info.init_lineage_known) {
    bc.training.emplace("total_steps", std::to_string(info.init_total_steps + s.steps_done()));
    bc.training.emplace("total_frames_seen",
                        std::to_string(info.init_total_frames + s.frames_seen()));
  }
  // The bundle ships the EMA weights when the run keeps one (swapped back right after).
  s.swap_ema();
  auto written = generate::write_bundle(tmp.string(), bc);
  s.swap_ema();
  if (!written) return failed(written);
  // Read the bundle back before it can become LATEST (and older checkpoints get pruned): a write
  // error the writers missed shows here as a truncated or unparsable file.
  if (auto b = generate::load_bundle(tmp.string()); !b)
    return failed(error(Errc::kIoError,
                        "checkpoint " + tmp.string() + " does not read back: " + b.message()));
  if (auto st = sync_folder_files(tmp); !st) return failed(st);
  fs::remove_all(dst, ec);
  fs::rename(tmp, dst, ec);
  if (ec) return failed(error(Errc::kIoError, "cannot rename checkpoint " + tmp.string()));
  if (auto st = sync_path(ckpt_root); !st) return st;
  if (auto st = write_text_durable(ckpt_root / "LATEST", name + "\n"); !st)
    return error(st.code(), "cannot update LATEST: " + st.message());
  // Keep the newest `keep` checkpoints, always including the one just written (a resumed run
  // can be behind checkpoints of an abandoned continuation).
  std::vector<fs::path> older;
  for (const auto& e : fs::directory_iterator(ckpt_root))
    if (e.is_directory() && is_step_dir(e.path()) && e.path() != dst) older.push_back(e.path());
  std::sort(older.begin(), older.end());
  const size_t keep_older = keep > 0 ? static_cast<size_t>(keep - 1) : 0;
  for (size_t i = 0; i + keep_older < older.size(); ++i) fs::remove_all(older[i], ec);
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
  // An SSH disconnect sends SIGHUP, whose default kills the run without a checkpoint. Under
  // nohup it is already ignored: the user asked for the run to outlive the session, keep that.
  struct sigaction hup {};
  if (sigaction(SIGHUP, nullptr, &hup) == 0 && hup.sa_handler != SIG_IGN)
    sigaction(SIGHUP, &sa, nullptr);
  // The same disconnect closes a `| tee` log pipe; the next progress line would then die of
  // SIGPIPE before the checkpoint. Ignored, the write just fails and training goes on.
  struct sigaction pipe {};
  pipe.sa_handler = SIG_IGN;
  sigemptyset(&pipe.sa_mask);
  sigaction(SIGPIPE, &pipe, nullptr);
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
    const fs::path tmp = fs::path(out_dir) / (std::string(f) + ".tmp");
    fs::copy_file(src, tmp, fs::copy_options::overwrite_existing, ec);
    if (ec) return error(Errc::kIoError, "cannot copy " + src.string() + ": " + ec.message());
    if (auto st = sync_path(tmp); !st) return st;
    fs::rename(tmp, fs::path(out_dir) / f, ec);
    if (ec) return error(Errc::kIoError, "cannot write " + out_dir + "/" + f);
  }
  return sync_path(out_dir);
}

namespace {

// Refuses augmentation settings the training clips cannot honour, before the first step.
Status check_augmentation(const TrainConfig& cfg, const ClipSet& train) {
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
  if (cfg.optim.composition_prob > 0) {
    CropSampler probe(train, cfg.optim.min_crop, cfg.optim.max_crop);
    if (auto st = probe.set_composition(composition_of(cfg.optim)); !st)
      return error(st.code(), cfg.source + ": train.composition_prob: " + st.message());
  }
  return Status::ok();
}

// What the checkpoints and the bundle record of the run's data.
RunInfo run_info(const TrainConfig& cfg, const data::MotionDataset& ds, const TrainOptions& opts) {
  RunInfo info;
  info.layout_name = ds.layout().name;
  info.skeleton = ds.layout().skeleton;
  info.mean = ds.mean();
  info.std = ds.std();
  info.fps = ds.fps();
  info.dataset_dir = cfg.data_dir;
  info.command_line = opts.command_line;
  info.data.layout = info.layout_name;
  info.data.feature_dim = ds.feature_dim();
  info.data.fps = info.fps;
  info.data.normalisation = normalisation_hash(info.mean, info.std);
  info.data.dir = cfg.data_dir;
  return info;
}

// Rank 0 before the first step: the checkpoint folder, --resume or --init (and the lineage
// behind it), the run's config file and the opening log line.
Status prepare_root(TrainingSession& s, const TrainConfig& cfg, const TrainOptions& opts,
                    RunInfo& info, const fs::path& out, const fs::path& ckpt_root,
                    const ClipSet& train, const ClipSet& val, std::ostream& log) {
  std::error_code ec;
  fs::create_directories(ckpt_root, ec);
  if (ec) return error(Errc::kIoError, "cannot create " + ckpt_root.string() + ": " + ec.message());
  if (opts.resume) {
    auto ck = resume_run(s, cfg, info.data, ckpt_root, log);
    if (!ck) return ck.status();
    log << "resumed from " << *ck << " at step " << s.steps_done() << "\n";
    // The lineage behind step 0 of this run, as the checkpoint's bundle states it.
    int64_t total = 0, frames = 0;
    info.init_lineage_known = read_lineage(*ck, &total, &frames, &info.init_from);
    info.init_total_steps = std::max<int64_t>(0, total - s.steps_done());
    info.init_total_frames = std::max<int64_t>(0, frames - s.frames_seen());
  } else if (fs::exists(ckpt_root / "LATEST")) {
    return error(Errc::kInvalidArgument, ckpt_root.string() +
                                             " already holds checkpoints; pass --resume to "
                                             "continue or choose another --out");
  } else if (!opts.init_from.empty()) {
    if (auto st = s.load_weights(opts.init_from); !st) return st;
    log << "initialised from the weights of " << opts.init_from << "\n";
    const auto was = model::read_weights_config(opts.init_from + "/denoiser.animw");
    if (was && was->diffusion_steps != cfg.model.diffusion_steps)
      log << "diffusion_steps " << was->diffusion_steps << " in those weights, "
          << cfg.model.diffusion_steps
          << " now: the network keeps seeing each noise level at the timestep it learned it "
             "at (docs/model.md, \"Number of diffusion steps\")\n";
  }
  if (!opts.resume && !opts.init_from.empty()) {
    info.init_from = opts.init_from;
    std::string unused;
    info.init_lineage_known =
        read_lineage(opts.init_from, &info.init_total_steps, &info.init_total_frames, &unused);
  }
  if (auto st = write_text_durable(out / "train_config.toml", to_toml_string(cfg)); !st) return st;
  log << "training: " << train.clips.size() << " train clips (" << train.total_frames()
      << " frames), " << val.clips.size() << " val clips; " << s.num_parameters()
      << " parameters; batch " << cfg.optim.batch_size << ", lr " << cfg.optim.lr << ", "
      << (cfg.optim.double_step ? "double" : "single") << " optimiser step, threads "
      << cfg.optim.threads << ", device " << model::device_name(opts.device) << "\n"
      << std::flush;
  return Status::ok();
}

// A data-parallel rank joins: the same data and model on every rank, then rank 0's state.
Status join_group(TrainingSession& s, Collective& group, const TrainConfig& cfg,
                  const RunInfo& info, bool root, std::ostream& log) {
  s.set_group(&group);
  try {
    if (auto st = check_same_setup(group, info.data, s.num_parameters(), cfg.optim.batch_size); !st)
      return st;
    s.sync_from_root();
  } catch (const std::exception& e) {
    return error(Errc::kUnavailable, "rank " + std::to_string(group.rank()) +
                                         ": cannot take rank 0's state: " + first_line(e.what()));
  }
  if (root)
    log << "data-parallel: " << group.world_size() << " ranks, batch " << cfg.optim.batch_size
        << " each (" << cfg.optim.batch_size * group.world_size() << " a step)\n";
  else
    log << "rank " << group.rank() << " of " << group.world_size()
        << ": following rank 0 from step " << s.steps_done() << " (rank 0 logs and saves)\n";
  log << std::flush;
  return Status::ok();
}

// The step loop to cfg.optim.steps (or a stop): steps, progress lines, validation and timed
// checkpoints on rank 0; then the final checkpoint and, for a finished run, the bundle.
class TrainLoop {
 public:
  using clock = std::chrono::steady_clock;
  TrainLoop(TrainingSession& s, const TrainConfig& cfg, const TrainOptions& opts,
            const RunInfo& info, const fs::path& out, Collective* group, bool root,
            std::ostream& log)
      : s_(s),
        cfg_(cfg),
        opts_(opts),
        info_(info),
        out_(out),
        ckpt_root_(out / "checkpoints"),
        group_(group),
        root_(root),
        log_(log),
        last_ckpt_(clock::now()),
        start_step_(s.steps_done()) {}

  Result<TrainSummary> run() {
    while (s_.steps_done() < cfg_.optim.steps) {
      bool stop = false;
      if (Status st = should_stop(&stop); !st) return st;
      if (stop) {
        stopped_ = true;
        break;
      }
      if (Status st = step(); !st) return st;
    }
    return finish();
  }

 private:
  Status checkpoint() {
    std::string dir;
    if (auto st = write_checkpoint(s_, info_, ckpt_root_, cfg_.optim.keep_checkpoints, last_loss_,
                                   val_loss_, &dir);
        !st)
      return st;
    sum_.checkpoint_dir = dir;
    log_ << "checkpoint " << dir << "\n" << std::flush;
    last_ckpt_ = clock::now();
    return Status::ok();
  }

  // A collective that fails means a rank died or hung: rank 0 keeps the last completed step.
  Status group_failed(const std::string& what) {
    const std::string msg = "data-parallel group failed at step " +
                            std::to_string(s_.steps_done()) + " (a rank stopped or stopped " +
                            "answering): " + what;
    if (root_) {
      log_ << msg << "; saving\n" << std::flush;
      if (auto cs = checkpoint(); !cs) return cs;
    }
    return error(Errc::kUnavailable, msg);
  }

  // A stop request, --max-steps, or (data-parallel) another rank's stop ends the loop here.
  Status should_stop(bool* stop) {
    bool stop_here = opts_.stop && opts_.stop->load();
    const bool max_reached =
        opts_.max_steps >= 0 && s_.steps_done() - start_step_ >= opts_.max_steps;
    if (group_ != nullptr) {
      // Every rank stops at the same step when any of them is asked to.
      auto flag = torch::tensor({stop_here || max_reached ? 1.0f : 0.0f});
      try {
        group_->all_reduce_sum(flag);
      } catch (const std::exception& e) {
        return group_failed(first_line(e.what()));
      }
      if (flag.item<float>() > 0 && !max_reached && !stop_here) {
        log_ << "another rank stops at step " << s_.steps_done() << "; "
             << (root_ ? "saving" : "rank 0 saves") << "\n";
        *stop = true;
        return Status::ok();
      }
    }
    if (stop_here) {
      log_ << "stop requested at step " << s_.steps_done() << "; "
           << (root_ ? "saving" : "rank 0 saves") << "\n";
      *stop = true;
      return Status::ok();
    }
    *stop = max_reached;
    return Status::ok();
  }

  // One optimiser step, then on rank 0 the progress line, validation and a timed checkpoint.
  Status step() {
    const auto t0 = clock::now();
    StepStats st;
    try {
      st = s_.step();
    } catch (const std::exception& e) {
      if (group_ != nullptr) return group_failed(first_line(e.what()));
      return error(Errc::kInternal, "training step " + std::to_string(s_.steps_done()) +
                                        " failed: " + first_line(e.what()));
    }
    const double dt = std::chrono::duration<double>(clock::now() - t0).count();
    if (!std::isfinite(st.loss))
      return error(Errc::kInternal, "loss became non-finite at step " +
                                        std::to_string(s_.steps_done()) +
                                        "; last checkpoint: " + sum_.checkpoint_dir);
    last_loss_ = st.loss;
    window_loss_ += st.loss;
    window_time_ += dt;
    total_time_ += dt;
    window_frames_ += st.valid_frames;
    total_frames_ += st.valid_frames;
    ++window_steps_;
    const int64_t step = s_.steps_done();
    if (!root_) return Status::ok();  // rank 0 logs, validates and saves; the others compute
    if (step % cfg_.optim.log_every == 0 || step == cfg_.optim.steps) log_progress(step);
    if (cfg_.optim.val_every > 0 && step % cfg_.optim.val_every == 0) {
      val_loss_ = s_.validate();
      log_ << "validation step " << step << "  val_loss " << std::setprecision(4) << val_loss_;
      if (s_.has_ema()) log_ << " (EMA)  live " << s_.validate_live();
      log_ << "\n" << std::flush;
    }
    const double since = std::chrono::duration<double>(clock::now() - last_ckpt_).count();
    if (cfg_.optim.checkpoint_minutes > 0 && since >= 60.0 * cfg_.optim.checkpoint_minutes)
      if (auto cs = checkpoint(); !cs) return cs;
    return Status::ok();
  }

  void log_progress(int64_t step) {
    const double sps = window_time_ / static_cast<double>(window_steps_);
    log_ << "step " << step << "/" << cfg_.optim.steps << "  loss " << std::setprecision(4)
         << window_loss_ / static_cast<double>(window_steps_) << "  frames/s "
         << std::setprecision(5) << static_cast<double>(window_frames_) / window_time_
         << "  s/step " << std::setprecision(3) << sps << "  ETA "
         << hms(sps * static_cast<double>(cfg_.optim.steps - step)) << "\n"
         << std::flush;
    window_loss_ = window_time_ = 0;
    window_frames_ = window_steps_ = 0;
  }

  // After the loop: the last checkpoint (rank 0), the summary and, when finished, the bundle.
  Result<TrainSummary> finish() {
    sum_.step = s_.steps_done();
    if (!root_) {
      log_ << "rank " << group_->rank() << ": stopped at step " << sum_.step << "\n";
      return sum_;
    }
    if (cfg_.optim.val_batches > 0) val_loss_ = s_.validate();
    if (auto cs = checkpoint(); !cs) return cs;
    sum_.last_loss = last_loss_;
    sum_.val_loss = val_loss_;
    sum_.frames_per_second = total_time_ > 0 ? static_cast<double>(total_frames_) / total_time_ : 0;
    log_ << "steps this run " << s_.steps_done() - start_step_ << ", mean training frames/s "
         << sum_.frames_per_second << ", val_loss " << val_loss_ << "\n";
    if (!stopped_ && s_.steps_done() >= cfg_.optim.steps) {
      sum_.bundle_dir = (out_ / "bundle").string();
      if (auto st = export_bundle(sum_.checkpoint_dir, sum_.bundle_dir); !st) return st;
      log_ << "bundle written to " << sum_.bundle_dir << "\n";
    }
    return sum_;
  }

  TrainingSession& s_;
  const TrainConfig& cfg_;
  const TrainOptions& opts_;
  const RunInfo& info_;
  const fs::path out_, ckpt_root_;
  Collective* const group_;
  const bool root_;
  std::ostream& log_;
  clock::time_point last_ckpt_;
  const int64_t start_step_;
  double window_loss_ = 0, window_time_ = 0, total_time_ = 0, last_loss_ = 0,
         val_loss_ = std::nan("");
  int64_t window_frames_ = 0, window_steps_ = 0, total_frames_ = 0;
  TrainSummary sum_;
  bool stopped_ = false;
};

}  // namespace

Result<TrainSummary> run_training(const TrainConfig& cfg_in, const TrainOptions& opts) {
  std::ostream& log = opts.log ? *opts.log : std::cout;
  TrainConfig cfg = cfg_in;
  // Before the dataset is read: a device this build cannot use fails in a moment.
  if (auto st = model::check_device(opts.device); !st) return st;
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
  if (Status st = check_augmentation(cfg, train); !st) return st;
  RunInfo info = run_info(cfg, *ds, opts);

  TrainingSession s(cfg, std::move(*vocab), train, &val, opts.device);
  Collective* group = opts.group != nullptr && opts.group->world_size() > 1 ? opts.group : nullptr;
  const bool root = group == nullptr || group->rank() == 0;
  const fs::path out(opts.out_dir);
  if (root)
    if (Status st = prepare_root(s, cfg, opts, info, out, out / "checkpoints", train, val, log);
        !st)
      return st;
  if (group != nullptr)
    if (Status st = join_group(s, *group, cfg, info, root, log); !st) return st;
  return TrainLoop(s, cfg, opts, info, out, group, root, log).run();
}

}  // namespace anim::train
