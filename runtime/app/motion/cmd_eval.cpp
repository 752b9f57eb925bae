// `motion eval ...`: jerk metrics of any joints file, the evaluator, the protocol and the report.
#include <ATen/Parallel.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/eval/cli_util.hpp"
#include "runtime/eval/evaluator.hpp"
#include "runtime/eval/json_io.hpp"
#include "runtime/eval/protocol.hpp"
#include "runtime/eval/real_stats.hpp"
#include "runtime/eval/runner.hpp"
#include "runtime/metrics/jerk.hpp"
#include "runtime/model/device.hpp"

namespace {

using anim::eval::find;

constexpr anim::cli::Fail fail{"motion"};

std::string default_constants() {
  return std::string(ANIM_SOURCE_DIR) + "/config/eval/constants.toml";
}

struct JerkArgs {
  std::string joints;
  std::string boundaries;
  int window = anim::eval::kDefaultTransitionLen;
  double fps = 30.0;
  std::string j_avg = "ours";
};

void run_jerk(const JerkArgs& a, const std::string& cmd = "eval jerk") {
  auto arr = anim::npy::read(a.joints);
  if (!arr) fail(cmd, arr.message());
  if (arr->shape.size() != 3 || arr->shape[2] != 3) {
    fail(cmd,
         a.joints + ": expected joints [T,J,3], got " + anim::npy::shape_to_string(arr->shape));
  }
  auto b = anim::eval::parse_int_list(a.boundaries, "--boundaries");
  if (!b) fail(cmd, b.message());
  double j_avg = anim::eval::kReferenceBabelJAvg;
  std::string j_src = "reference Babel constant";
  if (a.j_avg == "ours") {
    auto own = anim::eval::load_own_j_avg(default_constants());
    if (own) {
      j_avg = *own;
      j_src = "our real data (config/eval/constants.toml)";
    } else {
      j_src = "reference Babel constant (" + own.message() + ")";
    }
  } else if (a.j_avg != "ref") {
    try {
      j_avg = std::stod(a.j_avg);
      j_src = "--j-avg";
    } catch (...) {
      fail(cmd, "--j-avg must be 'ours', 'ref' or a number, got '" + a.j_avg + "'");
    }
  }
  const auto data = arr->to_float();
  const int64_t T = arr->shape[0], J = arr->shape[1];
  const double f3 = a.fps * a.fps * a.fps;
  if (b->empty()) {
    // No boundaries: score the whole sequence frame by frame (useful for recorded streams).
    const auto per = anim::eval::jerk_per_frame(data.data(), T, J);
    double mx = 0, mean = 0;
    for (double v : per) {
      mx = std::max(mx, v);
      mean += v;
    }
    if (!per.empty()) mean /= static_cast<double>(per.size());
    std::printf("frames %lld joints %lld (no boundaries: whole-sequence jerk)\n",
                static_cast<long long>(T), static_cast<long long>(J));
    std::printf("max %.9g m/frame^3 (%.6g m/s^3)  mean %.9g m/frame^3 (%.6g m/s^3)\n", mx, mx * f3,
                mean, mean * f3);
    return;
  }
  std::vector<anim::eval::JointsView> views{{data.data(), T, J}};
  auto r = anim::eval::transition_jerk(views, {*b}, a.window, j_avg);
  if (!r) fail(cmd, a.joints + ": " + r.message());
  std::printf("# %s: %lld frames, %lld joints, %zu transitions, window %d, fps %g\n",
              a.joints.c_str(), static_cast<long long>(T), static_cast<long long>(J),
              r->windows.size(), a.window, a.fps);
  std::printf("# j_avg %.9g m/frame^3 from %s\n", j_avg, j_src.c_str());
  std::printf("# k  jerk_m_per_frame3  jerk_m_per_s3\n");
  for (size_t k = 0; k < r->curve.size(); ++k) {
    std::printf("%3zu  %.9g  %.6g\n", k, r->curve[k], r->curve[k] * f3);
  }
  std::printf("PJ  %.9g m/frame^3  (%.6g m/s^3)\n", r->pj, r->pj * f3);
  std::printf("AUJ %.9g m/frame^3  (sum over %zu frames)\n", r->auj, r->curve.size());
}

// A `motionctl record` file pair (docs/protocol.md): BASE.json names the .npy, the fps and the
// segments; boundaries are the segment starts after the first.
void run_stream(const std::string& file, int window, std::string j_avg) {
  const std::string cmd = "eval stream";
  std::string json_path = file;
  if (json_path.size() > 4 && json_path.substr(json_path.size() - 4) == ".npy") {
    json_path = json_path.substr(0, json_path.size() - 4) + ".json";
  }
  auto v = anim::eval::read_json_file(json_path);
  if (!v) fail(cmd, v.message());
  const auto* fmt = find(*v, "format");
  if (!fmt || !fmt->is_string() || fmt->get<std::string>() != "flowmotion.stream_record") {
    fail(cmd, json_path + ": 'format' must be \"flowmotion.stream_record\"");
  }
  JerkArgs a;
  a.window = window;
  a.j_avg = std::move(j_avg);
  const auto* npy = find(*v, "npy");
  if (!npy || !npy->is_string()) fail(cmd, json_path + ": key 'npy' missing");
  a.joints = (std::filesystem::path(json_path).parent_path() / npy->get<std::string>()).string();
  if (const auto* f = find(*v, "fps"); f && f->is_number() && f->get<double>() > 0)
    a.fps = f->get<double>();
  std::string b;
  if (const auto* segs = find(*v, "segments"); segs && segs->is_array()) {
    for (const auto& sg : *segs) {
      const auto* st = find(sg, "start");
      if (!st || !st->is_number()) fail(cmd, json_path + ": every segment needs a numeric 'start'");
      const auto tau = static_cast<long long>(st->get<double>());
      // Boundaries whose window does not fit in the recording are skipped, not errors: a
      // recording may start or stop mid-transition.
      if (tau - window / 2 < 0) continue;
      if (const auto* fr = find(*v, "frames");
          fr && fr->is_number() && tau + (window - window / 2) > fr->get<double>())
        continue;
      b += (b.empty() ? "" : ",") + std::to_string(tau);
    }
  }
  if (const auto* ff = find(*v, "filled_frames"); ff && ff->is_array() && ff->size() > 0) {
    std::printf("# warning: %zu frames were interpolated by the recorder (dropped messages)\n",
                ff->size());
  }
  a.boundaries = b;
  run_jerk(a, cmd);
}

anim::data::MotionDataset load_dataset(const std::string& cmd, const std::string& dir) {
  auto ds = anim::data::MotionDataset::load(dir);
  if (!ds) fail(cmd, dir + ": " + ds.message());
  return std::move(ds).value();
}

struct DatasetArgs {
  std::string dataset;
  std::string out;
  int steps = 1200;
  int threads = 1;
  int windows = 2000;
  std::string split = "test";
};

void run_train(const DatasetArgs& a) {
  const std::string cmd = "eval train-evaluator";
  auto ds = load_dataset(cmd, a.dataset);
  anim::eval::TrainEvaluatorOptions o;
  o.steps = a.steps;
  o.threads = a.threads;
  auto r = anim::eval::train_evaluator(ds, o, a.out, std::cerr);
  if (!r) fail(cmd, r.message());
  std::printf("evaluator written to %s in %.1f s\n", a.out.c_str(), r->seconds);
  std::printf("real test clips: %lld  content acc %.4f  style acc %.4f  (chance %.4f / %.4f)\n",
              static_cast<long long>(r->test_clips), r->content_acc_test, r->style_acc_test,
              r->chance_content, r->chance_style);
  std::printf("real test 30-frame crops: content acc %.4f  style acc %.4f\n",
              r->content_acc_test_crop30, r->style_acc_test_crop30);
  std::printf("real train clips: %lld  content acc %.4f  style acc %.4f\n",
              static_cast<long long>(r->train_clips), r->content_acc_train, r->style_acc_train);
  auto v = anim::eval::Json::object();
  v["test_clips"] = static_cast<int64_t>(r->test_clips);
  v["content_acc_test"] = r->content_acc_test;
  v["style_acc_test"] = r->style_acc_test;
  v["content_acc_test_crop30"] = r->content_acc_test_crop30;
  v["style_acc_test_crop30"] = r->style_acc_test_crop30;
  v["train_clips"] = static_cast<int64_t>(r->train_clips);
  v["content_acc_train"] = r->content_acc_train;
  v["style_acc_train"] = r->style_acc_train;
  v["chance_content"] = r->chance_content;
  v["chance_style"] = r->chance_style;
  v["train_seconds"] = r->seconds;
  v["steps"] = o.steps;
  v["seed"] = o.seed;
  if (auto st = anim::eval::write_json_file(a.out + "/evaluator_metrics.json", v); !st)
    fail(cmd, st.message());
}

void run_protocol(const DatasetArgs& a) {
  const std::string cmd = "eval make-protocol";
  auto ds = load_dataset(cmd, a.dataset);
  auto p = anim::eval::make_protocol(ds, {});
  if (!p) fail(cmd, p.message());
  if (auto st = anim::eval::save_protocol(a.out, *p); !st) fail(cmd, st.message());
  std::map<std::string, int> n;
  for (const auto& c : p->compositions) ++n[c.scenario];
  std::printf("wrote %s:", a.out.c_str());
  for (const auto& [k, v] : n) std::printf(" %s %d", k.c_str(), v);
  std::printf(" compositions\n");
}

void print_pct(const char* what, const anim::eval::Percentiles& p, double fps) {
  const double f3 = fps * fps * fps;
  std::printf(
      "%-22s p50 %.5f p90 %.5f p99 %.5f p99.9 %.5f max %.5f m/frame^3  (p99 %.1f, max %.1f "
      "m/s^3)\n",
      what, p.p50, p.p90, p.p99, p.p999, p.max, p.p99 * f3, p.max * f3);
}

void run_measure(const DatasetArgs& a) {
  const std::string cmd = "eval measure-real";
  auto ds = load_dataset(cmd, a.dataset);
  auto r = anim::eval::measure_real_jerk(ds, a.split, a.windows, 4242);
  if (!r) fail(cmd, r.message());
  const double fps = r->fps, f3 = fps * fps * fps;
  std::printf("split %s: %lld clips, %lld jerk frames, fps %d\n", r->split.c_str(),
              static_cast<long long>(r->clips), static_cast<long long>(r->frames), r->fps);
  std::printf(
      "j_avg (mean per-frame jerk, max over joints, L1 xyz) = %.9f m/frame^3 = %.3f m/s^3"
      "   (reference Babel 0.016383045)\n",
      r->j_avg, r->j_avg * f3);
  print_pct("per-frame jerk", r->per_frame, fps);
  print_pct("per-clip max jerk", r->per_clip_max, fps);
  print_pct("single-window PJ", r->window_pj, fps);
  std::printf("%d random %d-frame windows: PJ %.6f AUJ %.6f (the GT row)\n", r->windows,
              r->windows_jerk.transition_len, r->windows_jerk.pj, r->windows_jerk.auj);
  if (a.out.empty()) return;
  std::ofstream out(a.out);
  if (!out) fail(cmd, a.out + ": cannot write");
  char buf[2048];
  std::snprintf(
      buf, sizeof buf,
      "# Jerk constants of our real data, written by `motion eval measure-real --dataset %s "
      "--split %s"
      " --windows %d` (docs/evaluation.md).\n"
      "# Per frame: third forward difference of joint positions (m/frame^3, no dt), L1 over xyz, "
      "max over\n"
      "# the %lld joints; j_avg = mean over all %lld frames of the %lld real %s clips.\n\n"
      "[jerk]\nfps = %d\nj_avg_m_per_frame3 = %.9f\nj_avg_m_per_s3 = %.6f\n"
      "reference_babel_j_avg_m_per_frame3 = 0.016383045\n\n"
      "[jerk.per_frame]  # m/frame^3\np50 = %.9f\np90 = %.9f\np99 = %.9f\np999 = %.9f\nmax = "
      "%.9f\n\n"
      "[jerk.per_clip_max]  # m/frame^3\np50 = %.9f\np90 = %.9f\np99 = %.9f\nmax = %.9f\n\n"
      "[jerk.window_pj]  # PJ of single %d-frame real windows, m/frame^3\np50 = %.9f\np90 = %.9f\n"
      "p99 = %.9f\nmax = %.9f\n\n"
      "[jerk.gt_windows]  # %d random real windows averaged like transitions\npj = %.9f\nauj = "
      "%.9f\n",
      a.dataset.c_str(), a.split.c_str(), a.windows, static_cast<long long>(ds.layout().num_joints),
      static_cast<long long>(r->frames), static_cast<long long>(r->clips), a.split.c_str(), r->fps,
      r->j_avg, r->j_avg * f3, r->per_frame.p50, r->per_frame.p90, r->per_frame.p99,
      r->per_frame.p999, r->per_frame.max, r->per_clip_max.p50, r->per_clip_max.p90,
      r->per_clip_max.p99, r->per_clip_max.max, r->windows_jerk.transition_len, r->window_pj.p50,
      r->window_pj.p90, r->window_pj.p99, r->window_pj.max, r->windows, r->windows_jerk.pj,
      r->windows_jerk.auj);
  out << buf;
  out.close();  // the file sits in the buffer until close, where a full disk shows
  if (!out) fail(cmd, a.out + ": write failed");
  std::printf("wrote %s\n", a.out.c_str());
}

// Joint positions of real clips (concatenated, like a composition) for `motion render` and
// `motion eval jerk`: the GT side of every picture.
void run_export(const DatasetArgs& a, const std::string& names) {
  const std::string cmd = "eval export-clips";
  auto ds = load_dataset(cmd, a.dataset);
  std::vector<float> all;
  std::string bounds, caps;
  int64_t J = 0, total = 0;
  for (const auto& name : anim::eval::split(names, ',')) {
    size_t idx = ds.clips().size();
    for (size_t i = 0; i < ds.clips().size(); ++i) {
      if (ds.clips()[i].name == name) idx = i;
    }
    if (idx == ds.clips().size())
      fail(cmd, "no clip named '" + name + "' (see " + a.dataset + "/clips.tsv)");
    auto j = anim::eval::clip_joints(ds, idx, &J);
    if (!j) fail(cmd, name + ": " + j.message());
    if (total > 0) bounds += (bounds.empty() ? "" : ",") + std::to_string(total);
    caps += (caps.empty() ? "" : "|") + ds.clips()[idx].content + " " + ds.clips()[idx].style;
    all.insert(all.end(), j->begin(), j->end());
    total += static_cast<int64_t>(j->size()) / (J * 3);
  }
  if (auto st = anim::npy::write(a.out, {total, J, 3}, all); !st) fail(cmd, st.message());
  std::printf("wrote %s [%lld, %lld, 3]\n--boundaries %s --captions \"%s\"\n", a.out.c_str(),
              static_cast<long long>(total), static_cast<long long>(J), bounds.c_str(),
              caps.c_str());
}

struct RunArgs {
  anim::eval::RunOptions o;
  std::string variants = "bpe,ape,rpe,naive";
  std::string steps;
  std::string scenarios;
  std::string rows;
  int threads = 0;
};

bool is_variant(const std::string& v) {
  return v == "bpe" || v == "ape" || v == "rpe" || v == "naive";
}

void run_report(RunArgs& a) {
  const std::string cmd = "eval";
  auto& o = a.o;
  if (a.variants == "none") a.variants.clear();
  if ((o.model_dir.empty() && !a.variants.empty()) || o.protocol_path.empty()) {
    fail(cmd,
         "needs --model DIR and --protocol FILE (or a subcommand: jerk, train-evaluator, "
         "make-protocol, measure-real)");
  }
  o.variants.clear();
  for (const auto& v :
       a.variants.empty() ? std::vector<std::string>{} : anim::eval::split(a.variants, ',')) {
    if (!is_variant(v)) fail(cmd, "--variants: unknown '" + v + "' (bpe, ape, rpe, naive)");
    o.variants.push_back(v);
  }
  if (o.quick) anim::eval::apply_quick(o);
  if (!a.steps.empty()) {
    auto st = anim::eval::parse_int_list(a.steps, "--steps");
    if (!st) fail(cmd, st.message());
    o.steps.assign(st->begin(), st->end());
  }
  for (int s : o.steps) {
    if (s < 1 || s > 1000) fail(cmd, "--steps must be in 1..1000");
  }
  if (o.reps < 1) fail(cmd, "--reps must be >= 1");
  if (!a.rows.empty()) {
    o.rows.clear();
    o.variants.clear();
    for (const auto& r : anim::eval::split(a.rows, ',')) {
      const auto slash = r.find('/');
      const std::string v = r.substr(0, slash);
      if (slash == std::string::npos || !is_variant(v))
        fail(cmd, "--rows: '" + r + "' is not VARIANT/STEPS (variant bpe, ape, rpe or naive)");
      auto st = anim::eval::parse_int_list(r.substr(slash + 1), "--rows");
      if (!st || st->size() != 1 || (*st)[0] < 1 || (*st)[0] > 1000)
        fail(cmd, "--rows: '" + r + "' needs one step count in 1..1000");
      o.rows.emplace_back(v, (*st)[0]);
      if (std::find(o.variants.begin(), o.variants.end(), v) == o.variants.end())
        o.variants.push_back(v);
    }
  }
  if (a.threads < 0) fail(cmd, "--threads must be >= 0");
  // Refused before the dataset and the evaluator load.
  if (auto d = anim::model::parse_device(o.device); !d) fail(cmd, "--device: " + d.message());
  if (a.threads > 0) at::set_num_threads(a.threads);
  if (!a.scenarios.empty()) o.scenarios = anim::eval::split(a.scenarios, ',');
  auto r = anim::eval::run_evaluation(o, std::cout, std::cerr);
  if (!r) fail(cmd, r.message());
}

void reg(CLI::App& app) {
  auto* ev = app.add_subcommand("eval", "Evaluation: jerk metrics, evaluator, protocol, report");
  ev->require_subcommand(0, 1);
  static RunArgs ra;
  const std::string src = ANIM_SOURCE_DIR;
  ra.o.dataset_dir = src + "/build/dataset";
  ra.o.evaluator_dir = src + "/models/evaluator";
  ev->add_option("--model", ra.o.model_dir, "model bundle directory");
  ev->add_option("--protocol", ra.o.protocol_path, "protocol JSON (config/eval/protocol_v1.json)");
  ev->add_option("--dataset", ra.o.dataset_dir, "dataset cache (real clips for GT rows)")
      ->capture_default_str();
  ev->add_option("--evaluator", ra.o.evaluator_dir, "evaluator directory")->capture_default_str();
  ev->add_flag("--quick", ra.o.quick,
               "CI mode: 2 compositions x 8 segments per scenario, R=2, 10 steps");
  ev->add_option("--json", ra.o.json_out, "write the report JSON here");
  ev->add_option("--plot", ra.o.plot_out, "write the transition jerk curve PNG here");
  ev->add_option("--variants", ra.variants,
                 "comma list of bpe, ape, rpe, naive; none = GT rows only (no model)")
      ->capture_default_str();
  ev->add_option("--steps", ra.steps, "sampler steps, comma list (default 10)");
  ev->add_option("--reps", ra.o.reps, "replications R")->capture_default_str();
  ev->add_option("--compositions", ra.o.max_compositions, "compositions per scenario (-1 = all)");
  ev->add_option("--segments", ra.o.max_segments, "segments per composition (-1 = all)");
  ev->add_option("--guidance", ra.o.guidance, "CFG scale (default: bundle)");
  ev->add_option("--eta", ra.o.eta, "fast-sampler stochasticity 0..1 (default: bundle)")
      ->check(CLI::Range(0.0, 1.0));
  ev->add_option("--attention-window", ra.o.attention_window,
                 "queries attend to keys within this many frames, except near boundaries (0 = "
                 "the model's horizon; default: bundle)");
  ev->add_option("--attention-window-min-t", ra.o.attention_window_min_t,
                 "lowest t of the narrowed window, 0-999 (default: bundle)")
      ->check(CLI::Range(-1, 999));
  ev->add_option("--attention-full-zone", ra.o.attention_full_zone,
                 "frames either side of a boundary that keep the full horizon (default: bundle)")
      ->check(CLI::Range(-1, 1000));
  ev->add_option("--jump-guard", ra.o.jump_guard,
                 "spread one-frame joint steps faster than this many m/s (0 = off; default: "
                 "bundle)")
      ->check(CLI::Range(0.0, 1000.0));
  ev->add_option("--j-avg", ra.o.j_avg, "AUJ reference (default config/eval/constants.toml)");
  ev->add_option("--resume-dir", ra.o.resume_dir,
                 "keep every finished replication here and reuse it on the next run with the "
                 "same settings (long runs over several sittings)");
  ev->add_flag("--stored-only", ra.o.stored_only,
               "tabulate the replications stored in --resume-dir without generating any (a "
               "row names how many of R it has)");
  ev->add_option("--threads", ra.threads,
                 "LibTorch intra-op threads (0 = its default, one per core); 1 when several "
                 "runs share the machine")
      ->capture_default_str();
  ev->add_option("--device", ra.o.device,
                 "where the model generates: cpu, cuda or cuda:N (cuda needs a CUDA build of "
                 "LibTorch; docs/training.md \"Devices\")")
      ->capture_default_str();
  ev->add_option("--rows", ra.rows,
                 "explicit rows VARIANT/STEPS, comma list (e.g. bpe/10,bpe/20,ape/20); "
                 "replaces --variants x --steps");
  ev->add_option("--scenarios", ra.scenarios,
                 "comma list of scenarios to run (default all: in-distribution, "
                 "out-of-distribution, extrapolation)");
  ev->callback([ev] {
    if (ev->get_subcommands().empty()) run_report(ra);
  });

  static std::string stream_file;
  static JerkArgs sa;
  auto* sr = ev->add_subcommand(
      "stream", "Transition jerk of a `motionctl record` file (BASE.json or BASE.npy)");
  sr->add_option("FILE", stream_file, "recording (BASE.json beside BASE.npy)")->required();
  sr->add_option("--window", sa.window, "transition window length L_tr (frames)")
      ->capture_default_str();
  sr->add_option("--j-avg", sa.j_avg, "'ours', 'ref' or a number")->capture_default_str();
  sr->callback([] { run_stream(stream_file, sa.window, sa.j_avg); });

  static DatasetArgs xa;
  static std::string clip_names;
  auto* x = ev->add_subcommand("export-clips",
                               "Joint positions [T,J,3] of real clips (concatenated) to .npy");
  x->add_option("--dataset", xa.dataset, "dataset cache directory")->required();
  x->add_option("--clips", clip_names, "comma-separated clip names (clips.tsv)")->required();
  x->add_option("--out", xa.out, ".npy to write")->required();
  x->callback([] { run_export(xa, clip_names); });

  static DatasetArgs ta;
  auto* t = ev->add_subcommand("train-evaluator",
                               "Train the content/style evaluator on the real train split");
  t->add_option("--dataset", ta.dataset, "dataset cache directory")->required();
  t->add_option("--out", ta.out, "output directory (models/evaluator)")->required();
  t->add_option("--steps", ta.steps, "optimiser steps")->capture_default_str();
  t->add_option("--threads", ta.threads, "torch threads")->capture_default_str();
  t->callback([] { run_train(ta); });

  static DatasetArgs pa;
  auto* p = ev->add_subcommand("make-protocol",
                               "Write the fixed evaluation protocol JSON from the dataset");
  p->add_option("--dataset", pa.dataset, "dataset cache directory")->required();
  p->add_option("--out", pa.out, "protocol JSON to write")->required();
  p->callback([] { run_protocol(pa); });

  static DatasetArgs ma;
  auto* m = ev->add_subcommand("measure-real", "j_avg and jerk distribution of real clips");
  m->add_option("--dataset", ma.dataset, "dataset cache directory")->required();
  m->add_option("--split", ma.split, "split to measure")->capture_default_str();
  m->add_option("--windows", ma.windows, "random windows for the GT PJ/AUJ")->capture_default_str();
  m->add_option("--out", ma.out, "constants TOML to write (config/eval/constants.toml)");
  m->callback([] { run_measure(ma); });

  static JerkArgs ja;
  auto* j =
      ev->add_subcommand("jerk", "Transition jerk curve, PJ and AUJ of a joints [T,J,3] .npy");
  j->add_option("JOINTS", ja.joints, "joint positions [T,J,3] float32, metres")->required();
  j->add_option("--boundaries", ja.boundaries,
                "comma-separated boundary frames tau (first frame of next segment)");
  j->add_option("--window", ja.window, "transition window length L_tr (frames)")
      ->capture_default_str();
  j->add_option("--fps", ja.fps, "frame rate for the m/s^3 column")->capture_default_str();
  j->add_option("--j-avg", ja.j_avg,
                "'ours' (config/eval/constants.toml), 'ref' (0.016383045) or a number")
      ->capture_default_str();
  j->callback([] { run_jerk(ja); });
}

}  // namespace

ANIM_REGISTER_COMMAND("eval", reg);
