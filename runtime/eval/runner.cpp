#include "runtime/eval/runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <random>

#include "runtime/data/dataset.hpp"
#include "runtime/eval/cli_util.hpp"
#include "runtime/eval/evaluator.hpp"
#include "runtime/eval/protocol.hpp"
#include "runtime/eval/real_stats.hpp"
#include "runtime/eval/stats.hpp"
#include "runtime/generate/generator.hpp"
#include "runtime/metrics/jerk.hpp"
#include "runtime/model/device.hpp"
#include "runtime/render/plot.hpp"
#include "runtime/render/png.hpp"

namespace anim::eval {

namespace fs = std::filesystem;

void apply_quick(RunOptions& o) {
  o.quick = true;
  o.reps = 2;
  if (o.max_compositions < 0) o.max_compositions = 2;
  if (o.max_segments < 0) o.max_segments = 8;
}

namespace {

const char* kMetrics[] = {"acc_content", "acc_style",    "fid", "diversity",
                          "tr_fid",      "tr_diversity", "pj",  "auj"};

// Everything measured on one replication of one (scenario, variant) row.
struct Sample {
  Embeddings seg, tr;
  int correct_c = 0, correct_s = 0, labelled = 0;
  std::vector<JointsView> views;
  std::vector<std::vector<float>> joints_store;
  std::vector<std::vector<int64_t>> taus;
};

struct RowAcc {
  std::map<std::string, std::vector<double>> values;
  std::vector<double> curve_sum;
  int curves = 0;
  double seconds = 0;
};

Status add_motion(const Evaluator& ev, const std::vector<float>& norm, int64_t T, int64_t F,
                  const std::vector<int64_t>& starts, const std::vector<ProtocolSegment>* labels,
                  Sample& s, int tr_len) {
  std::vector<FeatureView> segs, trs;
  for (size_t i = 0; i + 1 < starts.size(); ++i) {
    const int64_t a = starts[i], len = std::min<int64_t>(starts[i + 1] - a, 200);
    if (len >= 8) segs.push_back({norm.data() + a * F, len});
  }
  for (size_t i = 1; i + 1 < starts.size(); ++i) {
    const int64_t first = window_start(starts[i], tr_len);
    if (first >= 0 && first + tr_len <= T) trs.push_back({norm.data() + first * F, tr_len});
  }
  auto a = ev.run(segs);
  if (!a) return a.status();
  for (size_t i = 0; i < a->size(); ++i) {
    s.seg.add((*a)[i].embedding);
    if (labels && i < labels->size() && !(*labels)[i].content.empty()) {
      ++s.labelled;
      s.correct_c += (*a)[i].content == ev.content_index((*labels)[i].content);
      s.correct_s += (*a)[i].style == ev.style_index((*labels)[i].style);
    }
  }
  auto b = ev.run(trs);
  if (!b) return b.status();
  for (const auto& r : *b) s.tr.add(r.embedding);
  return Status::ok();
}

// Adds `count` curves whose per-frame sum is `curve` (one replication's mean curve, or a stored
// replication's sum).
void add_curves(RowAcc& acc, const std::vector<double>& curve, int count) {
  if (acc.curve_sum.empty()) acc.curve_sum.assign(curve.size(), 0.0);
  for (size_t k = 0; k < acc.curve_sum.size() && k < curve.size(); ++k)
    acc.curve_sum[k] += curve[k];
  acc.curves += count;
}

void finish_sample(const Sample& s, const Embeddings& ref_seg, const Embeddings& ref_tr,
                   double j_avg, int tr_len, uint64_t seed, RowAcc& acc) {
  if (s.labelled > 0) {
    acc.values["acc_content"].push_back(static_cast<double>(s.correct_c) / s.labelled);
    acc.values["acc_style"].push_back(static_cast<double>(s.correct_s) / s.labelled);
  }
  if (auto f = fid(s.seg, ref_seg)) acc.values["fid"].push_back(*f);
  if (auto d = diversity(s.seg, 300, seed)) acc.values["diversity"].push_back(*d);
  if (auto f = fid(s.tr, ref_tr)) acc.values["tr_fid"].push_back(*f);
  if (auto d = diversity(s.tr, 300, seed + 1)) acc.values["tr_diversity"].push_back(*d);
  if (auto tj = transition_jerk(s.views, s.taus, tr_len, j_avg)) {
    acc.values["pj"].push_back(tj->pj);
    acc.values["auj"].push_back(tj->auj);
    add_curves(acc, tj->curve, 1);
  }
}

// 64-bit FNV-1a of a file's bytes: identifies the model and evaluator a resume directory was
// filled with (a retrained model in the same folder must not mix with old replications).
Result<std::string> file_fingerprint(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return error(Errc::kNotFound, "cannot read " + path);
  uint64_t h = 1469598103934665603ull;
  char buf[1 << 16];
  while (f) {
    f.read(buf, sizeof buf);
    for (std::streamsize i = 0; i < f.gcount(); ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
  }
  char out[17];
  std::snprintf(out, sizeof out, "%016llx", static_cast<unsigned long long>(h));
  return std::string(out);
}

// Everything that changes a replication's numbers. The evaluator, protocol and model are named
// by content, not path.
Result<Json> run_identity(const RunOptions& o, const std::string& protocol_version, double j_avg) {
  auto id = Json::object();
  id["protocol_version"] = protocol_version;
  std::vector<std::pair<const char*, std::string>> files{
      {"protocol", o.protocol_path}, {"evaluator", o.evaluator_dir + "/evaluator.pt"}};
  if (!o.variants.empty()) {
    files.emplace_back("model", o.model_dir + "/denoiser.animw");
    files.emplace_back("bundle", o.model_dir + "/bundle.toml");
  }
  for (const auto& [key, path] : files) {
    auto f = file_fingerprint(path);
    if (!f) return f.status();
    id[key] = *f;
  }
  id["guidance"] = o.guidance;
  id["eta"] = o.eta;
  id["attention_window"] = o.attention_window;
  id["attention_window_min_t"] = o.attention_window_min_t;
  id["attention_full_zone"] = o.attention_full_zone;
  // Only an override is named: a bundle's own setting is in its fingerprint already, and the
  // replications stored before the option existed keep their identity.
  if (o.jump_guard >= 0) id["jump_guard"] = o.jump_guard;
  id["seed"] = o.seed;
  id["compositions"] = o.max_compositions;
  id["segments"] = o.max_segments;
  id["j_avg"] = j_avg;
  return id;
}

std::string rep_path(const std::string& dir, const std::string& scenario, const std::string& row,
                     int rep) {
  std::string r = row;
  for (char& ch : r) {
    if (ch == '/') ch = '-';
  }
  return dir + "/" + scenario + "/" + r + "/rep-" + std::to_string(rep) + ".json";
}

Json rep_to_json(const RowAcc& one) {
  auto j = Json::object();
  auto v = Json::object();
  for (const auto& [k, vals] : one.values) v[k] = vals;
  j["values"] = v;
  j["curve"] = one.curve_sum;
  j["curves"] = one.curves;
  j["seconds"] = one.seconds;
  return j;
}

// A stored replication; a file that does not parse is reported and generated again.
Result<RowAcc> rep_from_json(const Json& j) {
  RowAcc one;
  try {
    for (const auto& [k, vals] : j.at("values").items()) {
      for (const auto& x : vals)
        one.values[k].push_back(x.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                            : x.get<double>());
    }
    for (const auto& x : j.at("curve")) one.curve_sum.push_back(x.get<double>());
    one.curves = j.at("curves").get<int>();
    one.seconds = j.at("seconds").get<double>();
  } catch (const std::exception& e) {
    return error(Errc::kInvalidArgument, e.what());
  }
  return one;
}

void merge(RowAcc& acc, const RowAcc& one) {
  for (const auto& [k, vals] : one.values)
    acc.values[k].insert(acc.values[k].end(), vals.begin(), vals.end());
  add_curves(acc, one.curve_sum, one.curves);
  acc.seconds += one.seconds;
}

std::string fmt_ci(const MeanCi& m) {
  char b[64];
  if (m.n == 0) return "-";
  std::snprintf(b, sizeof b, "%.3f±%.3f", m.mean, m.ci95);
  return b;
}

// The protocol's scenarios the run was asked for must exist (named before the slow loads).
Status check_scenarios(const Protocol& proto, const RunOptions& o) {
  const auto have = proto.scenarios();
  for (const auto& want : o.scenarios) {
    if (std::find(have.begin(), have.end(), want) == have.end()) {
      std::string list;
      for (const auto& h : have) list += (list.empty() ? "" : ", ") + h;
      return error(Errc::kInvalidArgument,
                   "unknown scenario '" + want + "' (the protocol has: " + list + ")");
    }
  }
  return Status::ok();
}

// The model bundle of the generated rows, checked against the evaluator's features and the
// steps asked for; null when there are none (GT rows need no model).
Result<std::shared_ptr<generate::Bundle>> load_model(const RunOptions& o, int64_t F) {
  std::shared_ptr<generate::Bundle> bundle;
  if (o.variants.empty()) return bundle;
  auto device = model::parse_device(o.device);
  if (!device) return device.status();
  auto b = generate::load_bundle(o.model_dir, *device);
  if (!b) return b.status();
  bundle = *b;
  if (bundle->feature_dim() != F) {
    return error(Errc::kInvalidArgument, "model features are " +
                                             std::to_string(bundle->feature_dim()) +
                                             "-D but the evaluator expects " + std::to_string(F));
  }
  const int most = bundle->model->config().diffusion_steps;
  std::vector<int> asked(o.steps.begin(), o.steps.end());
  for (const auto& r : o.rows) asked.push_back(r.second);
  for (int st : asked)
    if (st > most)
      return error(Errc::kInvalidArgument, std::to_string(st) +
                                               " sampler steps exceed the model's "
                                               "diffusion_steps " +
                                               std::to_string(most));
  return bundle;
}

// The AUJ reference: the option, else our own constant, else the reference paper's.
double resolve_j_avg(const RunOptions& o) {
  double j_avg = o.j_avg;
  if (j_avg <= 0) {
    auto own = load_own_j_avg(std::string(ANIM_SOURCE_DIR) + "/config/eval/constants.toml");
    j_avg = own ? *own : kReferenceBabelJAvg;
  }
  return j_avg;
}

// The bundle's sampler defaults with this run's overrides (jump guard set on `gen`): every
// generated row starts from them, and the report names the values used.
Result<diffusion::SampleOptions> sampler_options(const RunOptions& o,
                                                 const generate::Bundle* bundle,
                                                 generate::Generator& gen) {
  diffusion::SampleOptions base_opts;
  if (!bundle) return base_opts;
  base_opts = gen.default_options();
  if (o.guidance > 0) base_opts.guidance = o.guidance;
  if (o.eta >= 0) base_opts.eta = o.eta;
  if (o.attention_window >= 0) {
    // As motion generate and motiond: the model never attended further than its horizon.
    const auto h = bundle->model->config().rpe_horizon;
    if (o.attention_window > h)
      return error(Errc::kInvalidArgument,
                   "attention window " + std::to_string(o.attention_window) +
                       " exceeds the model's rpe_horizon " + std::to_string(h));
    base_opts.attention_window = o.attention_window;
  }
  if (o.attention_window_min_t >= 0) base_opts.attention_window_min_t = o.attention_window_min_t;
  if (o.attention_full_zone >= 0) base_opts.attention_full_zone = o.attention_full_zone;
  if (o.jump_guard >= 0) gen.set_jump_guard_speed(o.jump_guard);
  return base_opts;
}

// Binds the resume directory to this run's identity: stores it on first use, refuses a
// directory filled under other settings.
Status claim_resume_dir(const RunOptions& o, const std::string& protocol_version, double j_avg,
                        std::ostream& log) {
  auto id = run_identity(o, protocol_version, j_avg);
  if (!id) return id.status();
  const std::string id_path = o.resume_dir + "/run.json";
  std::error_code ec;
  fs::create_directories(o.resume_dir, ec);
  if (ec) return error(Errc::kIoError, "resume dir " + o.resume_dir + ": " + ec.message());
  if (fs::exists(id_path)) {
    auto old = read_json_file(id_path);
    if (!old) return old.status();
    for (const auto& [k, v] : id->items()) {
      const Json* was = find(*old, k);
      if (!was || *was != v) {
        return error(Errc::kInvalidArgument, "resume dir " + o.resume_dir +
                                                 " holds a run with a different " + k + " (" +
                                                 (was ? was->dump() : std::string("missing")) +
                                                 ", now " + v.dump() + "); use another directory");
      }
    }
    // Keys named only when set (an override such as jump_guard) must not be dropped either:
    // the stored replications were made with it.
    for (const auto& [k, v] : old->items()) {
      if (!find(*id, k))
        return error(Errc::kInvalidArgument, "resume dir " + o.resume_dir + " holds a run with " +
                                                 k + " = " + v.dump() +
                                                 ", now not set; use another directory");
    }
  } else {
    // Jobs of one run may start together (scripts/eval-full.sh): each writes under its own
    // name and renames, so none reads another's half-written identity.
    const std::string tmp = id_path + ".tmp." + std::to_string(::getpid());
    if (auto st = write_json_file(tmp, *id); !st) return st;
    fs::rename(tmp, id_path, ec);
    if (ec) return error(Errc::kIoError, "cannot store " + id_path + ": " + ec.message());
  }
  log << "eval: resume dir " << o.resume_dir << "\n";
  return Status::ok();
}

// Real reference sets: whole test clips (<= 200 frames) and random 30-frame crops.
Status build_reference_sets(const data::MotionDataset& ds, const Evaluator& ev,
                            const std::vector<size_t>& test, int tr_len, int64_t F,
                            Embeddings& ref_seg, Embeddings& ref_tr) {
  std::vector<FeatureView> a, b;
  std::mt19937_64 rng(99);
  for (size_t i : test) {
    const auto& c = ds.clips()[i];
    if (c.length < tr_len) continue;
    a.push_back({ds.features(i), std::min<int64_t>(c.length, 200)});
    b.push_back({ds.features(i) +
                     static_cast<int64_t>(rng() % static_cast<uint64_t>(c.length - tr_len + 1)) * F,
                 tr_len});
  }
  auto ra = ev.run(a);
  if (!ra) return ra.status();
  for (const auto& r : *ra) ref_seg.add(r.embedding);
  auto rb = ev.run(b);
  if (!rb) return rb.status();
  for (const auto& r : *rb) ref_tr.add(r.embedding);
  return Status::ok();
}

// The report's settings (the rows are added as they are measured).
Json report_header(const RunOptions& o, const std::string& protocol_version, double j_avg,
                   const generate::Bundle* bundle, const diffusion::SampleOptions& base_opts,
                   const generate::Generator& gen, int tr_len) {
  auto report = Json::object();
  report["protocol"] = protocol_version;
  report["model"] = o.model_dir;
  report["quick"] = o.quick;
  report["reps"] = o.reps;
  report["j_avg"] = j_avg;
  report["guidance"] = o.guidance;  // <0: the bundle's default
  report["eta"] = o.eta;
  if (bundle) {  // the window actually used, bundle default or override
    report["attention_window"] = base_opts.attention_window;
    report["attention_window_min_t"] = base_opts.attention_window_min_t;
    report["attention_full_zone"] = base_opts.attention_full_zone;
    report["jump_guard_speed"] = gen.jump_guard_speed();
    report["jump_guard_deviation"] = gen.jump_guard_deviation();
  }
  report["transition_len"] = tr_len;
  return report;
}

// What every row of a run reads: the options, the loaded inputs and the reference sets.
struct RunContext {
  const RunOptions& o;
  const data::MotionDataset& ds;
  const Evaluator& ev;
  const generate::Bundle* bundle;  // null: GT rows only
  generate::Generator& gen;
  const diffusion::SampleOptions& base_opts;
  const std::vector<size_t>& test;  // the test split's clips
  const Embeddings& ref_seg;
  const Embeddings& ref_tr;
  int64_t F;
  int tr_len;
  double j_avg;
  std::ostream& log;
};

// One scenario's share of the protocol, cut to the run's limits.
struct ScenarioPlan {
  std::vector<const Composition*> comps;
  // (content, style) of every segment in protocol order: what the GT row draws real clips of.
  std::vector<std::pair<std::string, std::string>> combos;
  int64_t n_segments = 0;
};

// The scenario's compositions and segment labels within --compositions / --segments.
ScenarioPlan plan_scenario(const Protocol& proto, const std::string& scenario,
                           const RunOptions& o) {
  ScenarioPlan plan;
  for (const auto& c : proto.compositions) {
    if (c.scenario == scenario &&
        (o.max_compositions < 0 || static_cast<int>(plan.comps.size()) < o.max_compositions)) {
      plan.comps.push_back(&c);
    }
  }
  // Real segments for the GT row: the test clips the protocol labels came from are in the same
  // pool, so draw real clips with the protocol's (content, style) combos where possible.
  for (const auto* c : plan.comps) {
    for (size_t s = 0;
         s < c->segments.size() && (o.max_segments < 0 || static_cast<int>(s) < o.max_segments);
         ++s) {
      plan.combos.emplace_back(c->segments[s].content, c->segments[s].style);
      ++plan.n_segments;
    }
  }
  return plan;
}

// The rows of every scenario: GT first, then --rows, else every variant x every steps value.
std::vector<std::pair<std::string, int>> row_definitions(const RunOptions& o) {
  std::vector<std::pair<std::string, int>> row_defs{{"GT", 0}};
  if (!o.rows.empty()) {
    row_defs.insert(row_defs.end(), o.rows.begin(), o.rows.end());
  } else {
    for (const auto& v : o.variants) {
      for (int st : o.steps) row_defs.emplace_back(v, st);
    }
  }
  return row_defs;
}

// One replication of the GT row: real clips of the same combos, cut like generated segments,
// concatenated in protocol order only for counting; transitions are random real windows (there
// are no real transitions).
Status measure_gt(const RunContext& c, const ScenarioPlan& plan, uint64_t seed, RowAcc& one) {
  const auto& ds = c.ds;
  const int64_t F = c.F;
  const int tr_len = c.tr_len;
  Sample s;
  std::mt19937_64 rng(seed);
  std::vector<ProtocolSegment> labels;
  std::vector<float> cat;
  std::vector<int64_t> starts{0};
  for (const auto& [content, style] : plan.combos) {
    std::vector<size_t> pool;
    for (size_t i : c.test) {
      if (ds.clips()[i].content == content && ds.clips()[i].style == style &&
          ds.clips()[i].length >= tr_len) {
        pool.push_back(i);
      }
    }
    if (pool.empty()) {
      for (size_t i : c.test) {
        if (ds.clips()[i].content == content && ds.clips()[i].length >= tr_len) pool.push_back(i);
      }
    }
    if (pool.empty()) continue;
    const size_t ci = pool[rng() % pool.size()];
    const int64_t len = std::min<int64_t>(ds.clips()[ci].length, 200);
    cat.insert(cat.end(), ds.features(ci), ds.features(ci) + len * F);
    starts.push_back(starts.back() + len);
    ProtocolSegment lab;
    lab.content = ds.clips()[ci].content;
    lab.style = ds.clips()[ci].style;
    labels.push_back(lab);
  }
  // Segment metrics only (the concatenation's "transitions" are not real motion).
  Sample tmp;
  if (auto st = add_motion(c.ev, cat, starts.back(), F, starts, &labels, tmp, tr_len); !st)
    return st;
  s.seg = tmp.seg;
  s.correct_c = tmp.correct_c;
  s.correct_s = tmp.correct_s;
  s.labelled = tmp.labelled;
  auto real = measure_real_jerk(
      ds, "test", std::max<int64_t>(8, plan.n_segments - static_cast<int64_t>(plan.comps.size())),
      seed, tr_len);
  if (!real) return real.status();
  // Transition embeddings of real windows at the same places measure_real_jerk used.
  std::vector<FeatureView> w;
  std::mt19937_64 rng2(seed + 5);
  for (int k = 0; k < real->windows; ++k) {
    const size_t ci = c.test[rng2() % c.test.size()];
    const auto& clip = ds.clips()[ci];
    if (clip.length < tr_len) continue;
    w.push_back(
        {ds.features(ci) +
             static_cast<int64_t>(rng2() % static_cast<uint64_t>(clip.length - tr_len + 1)) * F,
         tr_len});
  }
  auto rw = c.ev.run(w);
  if (!rw) return rw.status();
  for (const auto& r : *rw) s.tr.add(r.embedding);
  finish_sample(s, c.ref_seg, c.ref_tr, c.j_avg, tr_len, seed, one);
  // PJ/AUJ of real windows replace the (empty) jerk of the sample.
  one.values["pj"].push_back(real->windows_jerk.pj);
  one.values["auj"].push_back(real->windows_jerk.auj);
  add_curves(one, real->windows_jerk.curve, 1);
  return Status::ok();
}

// One composition generated under a variant: denormalised features, joints and segment starts
// (with the end frame last).
struct GeneratedMotion {
  std::vector<float> raw;
  std::vector<int64_t> starts{0};
  std::vector<float> joints;
};

// Generates composition `ci` under `variant`: "naive" samples each segment alone and decodes the
// concatenated features as one motion; the others compose the segments together.
Result<GeneratedMotion> generate_composition(const RunContext& c,
                                             const std::vector<generate::SegmentRequest>& req,
                                             const std::string& variant, size_t ci,
                                             diffusion::SampleOptions opts, uint64_t seed) {
  GeneratedMotion g;
  if (variant == "naive") {
    std::vector<float> norm_cat;
    for (size_t k = 0; k < req.size(); ++k) {
      opts.seed = seed + k * 31 + ci * 1009;
      auto c1 = c.gen.compose({req[k]}, opts);
      if (!c1)
        return error(c1.status().code(), "compose (naive) '" + req[k].text + "': " + c1.message());
      norm_cat.insert(norm_cat.end(), c1->features_normalised.begin(),
                      c1->features_normalised.end());
      g.raw.insert(g.raw.end(), c1->features.begin(), c1->features.end());
      g.starts.push_back(g.starts.back() + c1->frames);
    }
    auto j = generate::joints_from_normalised(*c.bundle, norm_cat.data(), g.starts.back());
    if (!j) return j.status();
    g.joints = std::move(j).value();
  } else {
    opts.seed = seed + ci * 1009;
    auto comp = c.gen.compose(req, opts);
    if (!comp) return error(comp.status().code(), "compose: " + comp.message());
    g.raw = comp->features;
    g.joints = comp->joints;
    g.starts = comp->segment_starts;
    if (g.starts.empty() || g.starts.back() != comp->frames) g.starts.push_back(comp->frames);
  }
  return g;
}

// One replication of a generated row: every composition of the scenario generated with the
// variant's positional encoding, then measured against the reference sets.
Status measure_generated(const RunContext& c, const ScenarioPlan& plan, const std::string& variant,
                         int steps, uint64_t seed, RowAcc& one) {
  const RunOptions& o = c.o;
  const int tr_len = c.tr_len;
  Sample s;
  auto opts = c.base_opts;
  opts.steps = steps;
  opts.seed = seed;
  if (variant == "ape")
    opts.pe_mode = diffusion::PeMode::kApe;
  else if (variant == "rpe")
    opts.pe_mode = diffusion::PeMode::kRpe;
  else
    opts.pe_mode = diffusion::PeMode::kBpe;
  for (size_t ci = 0; ci < plan.comps.size(); ++ci) {
    const Composition& comp = *plan.comps[ci];
    std::vector<generate::SegmentRequest> req;
    std::vector<ProtocolSegment> labels;
    for (size_t k = 0;
         k < comp.segments.size() && (o.max_segments < 0 || static_cast<int>(k) < o.max_segments);
         ++k) {
      req.push_back({comp.segments[k].text, comp.segments[k].frames});
      labels.push_back(comp.segments[k]);
    }
    auto g = generate_composition(c, req, variant, ci, opts, seed);
    if (!g) return g.status();
    const std::vector<int64_t>& starts = g->starts;
    const int64_t T = starts.back();
    const auto norm = c.ev.normalise(g->raw.data(), T);
    if (auto st = add_motion(c.ev, norm, T, c.F, starts, &labels, s, tr_len); !st) return st;
    const int64_t J = static_cast<int64_t>(g->joints.size()) / (T * 3);
    s.joints_store.push_back(std::move(g->joints));
    s.views.push_back({nullptr, T, J});
    std::vector<int64_t> taus;
    for (size_t k = 1; k + 1 < starts.size(); ++k) {
      const int64_t first = window_start(starts[k], tr_len);
      if (first >= 0 && first + tr_len <= T) taus.push_back(starts[k]);
    }
    s.taus.push_back(taus);
  }
  for (size_t k = 0; k < s.views.size(); ++k) s.views[k].data = s.joints_store[k].data();
  finish_sample(s, c.ref_seg, c.ref_tr, c.j_avg, tr_len, seed, one);
  return Status::ok();
}

// A replication stored by an earlier run; nothing (and a log line) when it does not parse.
std::optional<RowAcc> load_stored_rep(const std::string& stored, std::ostream& log) {
  auto j = read_json_file(stored);
  auto one = j ? rep_from_json(*j) : Result<RowAcc>(j.status());
  if (one) return std::move(one).value();
  log << "eval: " << stored << " unreadable (" << one.message() << "), generating again\n";
  return std::nullopt;
}

// Stores a finished replication under a temporary name and renames it, so an interruption
// never leaves a half-written replication that a resume would trust.
Status store_rep(const std::string& stored, const RowAcc& one) {
  fs::create_directories(fs::path(stored).parent_path());
  if (auto st = write_json_file(stored + ".tmp", rep_to_json(one)); !st) return st;
  std::error_code ec;
  fs::rename(stored + ".tmp", stored, ec);
  if (ec) return error(Errc::kIoError, "cannot store " + stored + ": " + ec.message());
  return Status::ok();
}

// The R replications of one row, each loaded from the resume dir or measured (and stored);
// `reps_done` counts those in `acc`.
Status run_row(const RunContext& c, const std::string& scenario, const ScenarioPlan& plan,
               const std::string& variant, int steps, const std::string& row_name, RowAcc& acc,
               int& reps_done) {
  const RunOptions& o = c.o;
  for (int rep = 0; rep < o.reps; ++rep) {
    const std::string stored =
        o.resume_dir.empty() ? std::string() : rep_path(o.resume_dir, scenario, row_name, rep);
    if (!stored.empty() && fs::exists(stored)) {
      if (auto one = load_stored_rep(stored, c.log)) {
        merge(acc, *one);
        ++reps_done;
        c.log << "eval: " << scenario << " " << row_name << " rep " << rep + 1 << "/" << o.reps
              << " loaded from " << stored << "\n";
        continue;
      }
    }
    if (o.stored_only && variant != "GT") continue;
    RowAcc one;
    const auto t0 = std::chrono::steady_clock::now();
    const uint64_t seed = o.seed + static_cast<uint64_t>(rep) * 7919;
    if (auto st = variant == "GT" ? measure_gt(c, plan, seed, one)
                                  : measure_generated(c, plan, variant, steps, seed, one);
        !st)
      return st;
    one.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    merge(acc, one);
    ++reps_done;
    if (!stored.empty()) {
      if (auto st = store_rep(stored, one); !st) return st;
    }
    c.log << "eval: " << scenario << " " << row_name << " rep " << rep + 1 << "/" << o.reps
          << " done (" << static_cast<int>(one.seconds) << " s)\n";
  }
  return Status::ok();
}

// A row's aggregate over its replications: mean and 95% CI of each metric (JSON and table
// cells) and the mean jerk curve.
struct RowSummary {
  Json row;
  std::string cells[8];
  std::vector<double> mean_curve;
};

RowSummary summarise_row(const std::string& scenario, const std::string& row_name,
                         const std::string& variant, int steps, int reps_done, const RowAcc& acc) {
  RowSummary r;
  auto& row = r.row;
  row = Json::object();
  row["scenario"] = scenario;
  row["row"] = row_name;
  row["reps"] = reps_done;
  row["variant"] = variant;
  row["steps"] = steps;
  row["seconds"] = acc.seconds;
  for (int m = 0; m < 8; ++m) {
    const auto it = acc.values.find(kMetrics[m]);
    const MeanCi ci = it == acc.values.end() ? MeanCi{} : mean_ci(it->second);
    r.cells[m] = fmt_ci(ci);
    auto mv = Json::object();
    mv["mean"] = ci.mean;
    mv["ci95"] = ci.ci95;
    mv["n"] = ci.n;
    row[kMetrics[m]] = mv;
  }
  r.mean_curve.resize(acc.curve_sum.size());
  auto cj = Json::array();
  for (size_t k = 0; k < acc.curve_sum.size(); ++k) {
    r.mean_curve[k] = acc.curve_sum[k] / std::max(1, acc.curves);
    cj.push_back(r.mean_curve[k]);
  }
  row["jerk_curve"] = cj;
  return r;
}

// The table's header line and one row's line (a row short of R replications says how many).
std::string table_header() {
  char line[512];
  std::snprintf(line, sizeof line, "%-14s %-14s %-14s %-14s %-14s | %-14s %-14s %-14s %-14s %8s\n",
                "row", "acc_content", "acc_style", "FID", "diversity", "tr_FID", "tr_div", "PJ",
                "AUJ", "sec");
  return line;
}

std::string table_line(const std::string& row_name, int reps_done, int reps, const RowSummary& r,
                       double seconds) {
  char line[512];
  std::snprintf(
      line, sizeof line, "%-14s %-14s %-14s %-14s %-14s | %-14s %-14s %-14s %-14s %8.1f\n",
      (reps_done < reps ? row_name + " " + std::to_string(reps_done) + "/" + std::to_string(reps)
                        : row_name)
          .c_str(),
      r.cells[0].c_str(), r.cells[1].c_str(), r.cells[2].c_str(), r.cells[3].c_str(),
      r.cells[4].c_str(), r.cells[5].c_str(), r.cells[6].c_str(), r.cells[7].c_str(), seconds);
  return line;
}

// Per row name, the sum of its scenarios' mean jerk curves and how many were added.
struct CurveTotals {
  std::map<std::string, std::vector<double>> sum;
  std::map<std::string, int> n;
  void add(const std::string& row_name, const std::vector<double>& mean_curve) {
    auto& cv = sum[row_name];
    if (cv.empty()) cv.assign(mean_curve.size(), 0.0);
    if (cv.size() == mean_curve.size()) {
      for (size_t k = 0; k < cv.size(); ++k) cv[k] += mean_curve[k];
      ++n[row_name];
    }
  }
};

// The transition jerk plot: each row's curve averaged over the scenarios, j_avg as a line.
Status write_plot(const std::string& path, const CurveTotals& totals, double j_avg) {
  std::vector<render::Series> curves;
  int i = 0;
  for (const auto& [name, cv] : totals.sum) {
    render::Series s;
    s.name = name;
    s.colour = render::series_colour(name == "GT" ? 0 : ++i);
    const auto n = totals.n.find(name);
    const int count = n == totals.n.end() ? 0 : n->second;
    for (double v : cv) s.y.push_back(v / std::max(1, count));
    if (s.y.size() >= 2) curves.push_back(s);
  }
  render::PlotOptions po;
  po.title = "TRANSITION JERK (MEAN OVER SCENARIOS)";
  po.y_label = "M/FRAME3";
  po.h_line = j_avg;
  auto img = render::line_plot(curves, po);
  if (!img) return img.status();
  return render::write_png(path, *img);
}

}  // namespace

Result<Json> run_evaluation(const RunOptions& o, std::ostream& out, std::ostream& log) {
  const auto t_start = std::chrono::steady_clock::now();
  // Load: checked before the dataset and models load, which takes seconds.
  if (o.stored_only && o.resume_dir.empty())
    return error(Errc::kInvalidArgument, "--stored-only reports a --resume-dir; none given");
  auto proto = load_protocol(o.protocol_path);
  if (!proto) return proto.status();
  if (auto st = check_scenarios(*proto, o); !st) return st;
  auto ds = data::MotionDataset::load(o.dataset_dir);
  if (!ds) return error(ds.status().code(), "dataset " + o.dataset_dir + ": " + ds.message());
  auto ev = Evaluator::load(o.evaluator_dir);
  if (!ev) return ev.status();
  const int64_t F = ev->config().feature_dim;
  auto bundle = load_model(o, F);
  if (!bundle) return bundle.status();
  const double j_avg = resolve_j_avg(o);
  const int tr_len = proto->transition_len;
  generate::Generator gen(*bundle);
  auto base_opts = sampler_options(o, bundle->get(), gen);
  if (!base_opts) return base_opts.status();
  if (!o.resume_dir.empty()) {
    if (auto st = claim_resume_dir(o, proto->version, j_avg, log); !st) return st;
  }

  // Real reference sets.
  const auto test = ds->clips_in_split("test");
  Embeddings ref_seg, ref_tr;
  if (auto st = build_reference_sets(*ds, *ev, test, tr_len, F, ref_seg, ref_tr); !st) return st;
  log << "eval: reference sets: " << ref_seg.n << " real test clips, " << ref_tr.n
      << " real 30-frame crops\n";

  // Measure every row of every scenario, printing the table as rows finish.
  auto report = report_header(o, proto->version, j_avg, bundle->get(), *base_opts, gen, tr_len);
  const RunContext ctx{o,       *ds,    *ev, bundle->get(), gen,   *base_opts, test,
                       ref_seg, ref_tr, F,   tr_len,        j_avg, log};
  auto rows = Json::array();
  CurveTotals curves;
  for (const auto& scenario : proto->scenarios()) {
    if (!o.scenarios.empty() &&
        std::find(o.scenarios.begin(), o.scenarios.end(), scenario) == o.scenarios.end()) {
      continue;
    }
    const ScenarioPlan plan = plan_scenario(*proto, scenario, o);
    out << "\n== scenario " << scenario << " (" << plan.comps.size() << " compositions) ==\n";
    out << table_header();
    for (const auto& [variant, steps] : row_definitions(o)) {
      RowAcc acc;
      const std::string row_name = variant == "GT" ? "GT" : variant + "/" + std::to_string(steps);
      int reps_done = 0;
      if (auto st = run_row(ctx, scenario, plan, variant, steps, row_name, acc, reps_done); !st)
        return st;
      if (o.stored_only && variant != "GT" && reps_done == 0) continue;
      const RowSummary summary = summarise_row(scenario, row_name, variant, steps, reps_done, acc);
      rows.push_back(summary.row);
      curves.add(row_name, summary.mean_curve);
      out << table_line(row_name, reps_done, o.reps, summary, acc.seconds) << std::flush;
    }
  }

  // Outputs.
  report["rows"] = rows;
  const double total =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  report["seconds_total"] = total;
  out << "\n(accuracy = evaluator recognition of generated segments; FID/diversity on the "
         "evaluator embedding;"
         " PJ/AUJ in m/frame^3, j_avg "
      << j_avg << "; ± = 1.96 std/sqrt(R), R = " << o.reps << "; total " << total << " s)\n";
  if (!o.plot_out.empty()) {
    if (auto st = write_plot(o.plot_out, curves, j_avg); !st) return st;
    report["plot"] = o.plot_out;
  }
  if (!o.json_out.empty()) {
    if (auto st = write_json_file(o.json_out, report); !st) return st;
  }
  return report;
}

}  // namespace anim::eval
