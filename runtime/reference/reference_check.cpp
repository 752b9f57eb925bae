#include "runtime/reference/reference_check.hpp"

#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <regex>

#include "runtime/core/npy.hpp"
#include "runtime/diffusion/sampler.hpp"
#include "runtime/eval/json_io.hpp"
#include "runtime/metrics/jerk.hpp"
#include "runtime/model/flowmdm.hpp"

namespace anim::diffusion {

using eval::find;
using eval::Json;
using eval::read_json_file;
namespace fs = std::filesystem;

namespace {

struct Tol {
  double atol = 1e-5, rtol = 1e-4;
};

Result<torch::Tensor> load_npy(const std::string& path) {
  auto a = npy::read(path);
  if (!a) return a.status();
  if (a->dtype == npy::DType::kInt64 || a->dtype == npy::DType::kInt32) {
    auto v = a->to_int64();
    return torch::from_blob(v.data(), a->shape, torch::kLong).clone();
  }
  if (a->dtype == npy::DType::kFloat64) {
    auto v = a->to_double();
    return torch::from_blob(v.data(), a->shape, torch::kDouble).clone();
  }
  auto v = a->to_float();
  return torch::from_blob(v.data(), a->shape, torch::kFloat).clone();
}

double num(const Json& v, const char* key, double dflt) {
  const auto* p = find(v, key);
  return p && p->is_number() ? p->get<double>() : dflt;
}

std::string str(const Json& v, const char* key) {
  const auto* p = find(v, key);
  return p && p->is_string() ? p->get<std::string>() : std::string();
}

// Compares on frames where frame_mask [B,T] is true when given (frame axis = dim 1 of [B,T,...],
// dim 2 of [N,B,T,...]).
CheckItem compare(const std::string& group, const std::string& name, torch::Tensor got,
                  torch::Tensor want, Tol tol, const torch::Tensor& frame_mask = {}) {
  CheckItem it;
  it.group = group;
  it.tensor = name;
  got = got.detach().to(torch::kDouble);
  want = want.to(torch::kDouble);
  if (got.sizes() != want.sizes()) {
    std::ostringstream os;
    os << "shape mismatch: got " << got.sizes() << " want " << want.sizes();
    it.note = os.str();
    it.max_abs = INFINITY;
    return it;
  }
  if (frame_mask.defined() && got.dim() >= 2) {
    auto m = frame_mask.to(torch::kBool);
    if (got.dim() >= 4 && got.size(1) == m.size(0) && got.size(2) == m.size(1)) {
      got = got.permute({1, 2, 0, 3});  // [B,T,N,d]
      want = want.permute({1, 2, 0, 3});
    }
    if (got.size(0) == m.size(0) && got.size(1) == m.size(1)) {
      got = got.index({m});
      want = want.index({m});
      it.note = "valid frames only";
    }
  }
  auto diff = (got - want).abs();
  it.max_abs = diff.numel() ? diff.max().item<double>() : 0.0;
  auto rel = diff / want.abs().clamp_min(1e-300);
  it.max_rel = diff.numel() ? rel.max().item<double>() : 0.0;
  it.pass = (diff <= tol.atol + tol.rtol * want.abs()).all().item<bool>() &&
            !torch::isnan(got).any().item<bool>();
  return it;
}

struct Key {
  std::string base;  // x0, x_prev, time_emb, cond_tokens, ...
  std::optional<int64_t> t;
  std::string tag;  // "ape" / "rpe" / ""
  bool uncond = false, cfg = false;
};

Key parse_key(const std::string& name) {
  static const char* kBases[] = {
      "x0",       "x_prev", "time_emb",  "cond_tokens",   "pose_emb",
      "ape_term", "h_in",   "attn0_out", "block_outputs", "final_norm_out"};
  Key k;
  std::string rest = name;
  // Longest matching base name that appears as a '_'-delimited token sequence.
  size_t best = std::string::npos, best_len = 0;
  for (const char* b : kBases) {
    const std::string bs(b);
    for (size_t p = rest.find(bs); p != std::string::npos; p = rest.find(bs, p + 1)) {
      const bool left = p == 0 || rest[p - 1] == '_';
      const bool right = p + bs.size() == rest.size() || rest[p + bs.size()] == '_';
      if (left && right && bs.size() > best_len) {
        best = p;
        best_len = bs.size();
      }
    }
  }
  if (best == std::string::npos) return k;
  k.base = rest.substr(best, best_len);
  rest = rest.substr(0, best) + "_" + rest.substr(best + best_len);
  std::stringstream ss(rest);
  std::string tok;
  static const std::regex kT("t([0-9]+)");
  while (std::getline(ss, tok, '_')) {
    std::smatch m;
    if (tok.empty()) continue;
    if (std::regex_match(tok, m, kT))
      k.t = std::stoll(m[1]);
    else if (tok == "ape" || tok == "rpe")
      k.tag = tok;
    else if (tok == "uncond")
      k.uncond = true;
    else if (tok == "cfg")
      k.cfg = true;
  }
  return k;
}

torch::Tensor trace_get(const model::Trace& tr, const std::string& base) {
  if (base == "time_emb") return tr.time_emb;
  if (base == "cond_tokens") return tr.cond_tokens;
  if (base == "pose_emb") return tr.pose_emb;
  if (base == "ape_term") return tr.ape_term;
  if (base == "h_in") return tr.h_in;
  if (base == "attn0_out") return tr.attn0_out;
  if (base == "block_outputs") return tr.block_outputs;
  if (base == "final_norm_out") return tr.final_norm_out;
  return {};
}

class Checker {
 public:
  Checker(std::string dir, Json manifest) : dir_(std::move(dir)), man_(std::move(manifest)) {}

  Status setup() {
    const Json* cfg = find(man_, "config");
    if (!cfg || !cfg->is_object())
      return error(Errc::kParseError, dir_ + "/manifest.json: no config");
    model::FlowMDMConfig c;
    c.input_feats = static_cast<int64_t>(num(*cfg, "input_feats_F", 263));
    c.latent_dim = static_cast<int64_t>(num(*cfg, "latent_dim", 512));
    c.num_layers = static_cast<int64_t>(num(*cfg, "num_layers", 8));
    c.heads = static_cast<int64_t>(num(*cfg, "heads", 4));
    c.dim_head = static_cast<int64_t>(num(*cfg, "dim_head", 64));
    c.ff_size = static_cast<int64_t>(num(*cfg, "ff_size_arg", 1024));
    c.clip_dim = static_cast<int64_t>(num(*cfg, "clip_dim", 512));
    c.rotary_dim = static_cast<int64_t>(num(*cfg, "rotary_dim", 32));
    c.rpe_horizon = static_cast<int64_t>(num(*cfg, "rpe_horizon_H", 100));
    c.bpe_denoising_step = static_cast<int>(num(*cfg, "bpe_denoising_step_s", 125));
    guidance_ = num(*cfg, "guidance_scale", 2.5);
    if (Status s = c.validate(dir_ + "/manifest.json config"); !s) return s;
    if (const auto* ffi = find(*cfg, "ff_inner_dim");
        ffi && ffi->is_number() && static_cast<int64_t>(ffi->get<double>()) != c.ff_inner())
      return error(Errc::kUnsupported, dir_ + ": ff_inner_dim does not follow round(ff_size/d)*d");
    cfg_ = c;
    model_ = model::FlowMDM(c);
    model_->eval();
    if (Status s = model::load_reference_npy_params(model_, dir_ + "/params"); !s) return s;
    if (const auto* tols = find(man_, "tolerances")) {
      if (const auto* mt = find(*tols, "model_tensors"))
        tol_ = {num(*mt, "atol", 1e-5), num(*mt, "rtol", 1e-4)};
      if (const auto* dt = find(*tols, "diffusion")) diff_rtol_ = num(*dt, "rtol", 1e-12);
      if (const auto* me = find(*tols, "metrics"))
        metric_tol_ = {num(*me, "atol", 1e-6), num(*me, "rtol", 1e-5)};
    }
    return Status::ok();
  }

  std::vector<CheckItem>& items() { return items_; }
  model::FlowMDM model() const { return model_; }

  void fail(const std::string& group, const std::string& name, const std::string& why) {
    CheckItem it;
    it.group = group;
    it.tensor = name;
    it.max_abs = INFINITY;
    it.note = why;
    items_.push_back(it);
  }

  void check_buffers() {
    const auto* b = find(man_, "buffers");
    const auto* rows = b ? find(*b, "timestep_pe_rows") : nullptr;
    if (!rows) return;
    auto want = load_npy(dir_ + "/" + str(*rows, "file"));
    auto idx = load_npy(dir_ + "/" + str(*rows, "index_file"));
    if (!want || !idx) return fail("buffers", "timestep_pe_rows", "cannot read files");
    const int64_t d = cfg_.latent_dim;
    auto div = torch::exp(torch::arange(0, d, 2, torch::kFloat) * (-std::log(10000.0) / double(d)));
    auto ang = idx->to(torch::kFloat).unsqueeze(1) * div;
    auto pe = torch::stack({torch::sin(ang), torch::cos(ang)}, -1).reshape({-1, d});
    items_.push_back(compare("buffers", "timestep_pe_rows", pe, *want, tol_));
  }

  void check_diffusion() {
    const auto* d = find(man_, "diffusion");
    const auto* files = d ? find(*d, "files") : nullptr;
    if (!files) return;
    const auto s = Schedule::cosine(1000);
    const std::map<std::string, const std::vector<double>*> arrays = {
        {"betas", &s.betas},
        {"alphas_cumprod", &s.alphas_cumprod},
        {"alphas_cumprod_prev", &s.alphas_cumprod_prev},
        {"posterior_variance", &s.posterior_variance},
        {"posterior_log_variance_clipped", &s.posterior_log_variance_clipped},
        {"posterior_mean_coef1", &s.posterior_mean_coef1},
        {"posterior_mean_coef2", &s.posterior_mean_coef2},
        {"sqrt_alphas_cumprod", &s.sqrt_alphas_cumprod},
        {"sqrt_one_minus_alphas_cumprod", &s.sqrt_one_minus_alphas_cumprod}};
    for (const auto& [name, spec] : files->items()) {
      auto it = arrays.find(name);
      if (it == arrays.end()) {
        fail("diffusion", name, "unknown schedule array");
        continue;
      }
      auto want = load_npy(dir_ + "/" + str(spec, "file"));
      if (!want) {
        fail("diffusion", name, want.message());
        continue;
      }
      auto got = torch::from_blob(const_cast<double*>(it->second->data()),
                                  {static_cast<int64_t>(it->second->size())}, torch::kDouble);
      items_.push_back(compare("diffusion", name, got, *want, Tol{0.0, diff_rtol_}));
    }
  }

  void check_metrics() {
    const auto* m = find(man_, "metrics");
    const auto* files = m ? find(*m, "files") : nullptr;
    if (!files) return;
    auto file = [&](const std::string& key) -> Result<torch::Tensor> {
      const auto* f = find(*files, key);
      if (!f) return error(Errc::kNotFound, "metrics: no file entry '" + key + "'");
      return load_npy(dir_ + "/" + str(*f, "file"));
    };
    const int ltr = static_cast<int>(num(*m, "transition_length_L_tr", 30));
    const double javg = num(*m, "j_avg", eval::kReferenceBabelJAvg);
    auto bnd = file("boundaries");
    if (!bnd) return fail("metrics", "boundaries", bnd.message());
    std::vector<torch::Tensor> joints;
    std::vector<eval::JointsView> views;
    std::vector<std::vector<int64_t>> boundaries;
    for (int64_t c = 0; c < bnd->size(0); ++c) {
      auto j = file("joints_comp" + std::to_string(c));
      if (!j) return fail("metrics", "joints_comp" + std::to_string(c), j.message());
      joints.push_back(j->to(torch::kFloat).contiguous());
      auto b = (*bnd)[c].to(torch::kLong).contiguous();
      boundaries.emplace_back(b.data_ptr<int64_t>(), b.data_ptr<int64_t>() + b.numel());
    }
    for (auto& j : joints) views.push_back({j.data_ptr<float>(), j.size(0), j.size(1)});
    auto r = eval::transition_jerk(views, boundaries, ltr, javg);
    if (!r) return fail("metrics", "transition_jerk", r.message());
    auto to_t = [](const std::vector<double>& v) {
      return torch::from_blob(const_cast<double*>(v.data()), {static_cast<int64_t>(v.size())},
                              torch::kDouble)
          .clone();
    };
    if (auto w = file("jerk_per_window")) {
      std::vector<torch::Tensor> rows;
      for (auto& row : r->per_window) rows.push_back(to_t(row));
      items_.push_back(compare("metrics", "jerk_per_window",
                               rows.empty() ? torch::zeros({0}) : torch::stack(rows), *w,
                               Tol{metric_tol_.atol, 0.0}));
    }
    if (auto wi = file("window_index")) {
      std::vector<double> flat;
      for (auto& w : r->windows) {
        flat.push_back(double(w.composition));
        flat.push_back(double(w.first_frame));
        flat.push_back(double(w.tau));
      }
      items_.push_back(compare("metrics", "window_index",
                               to_t(flat).view({static_cast<int64_t>(r->windows.size()), 3}),
                               wi->to(torch::kDouble), Tol{0.0, 0.0}));
    }
    if (auto c = file("jerk_curve"))
      items_.push_back(
          compare("metrics", "jerk_curve", to_t(r->curve), *c, Tol{metric_tol_.atol, 0.0}));
    if (auto pj = file("PJ"))
      items_.push_back(compare("metrics", "PJ", to_t({r->pj}), *pj, Tol{0.0, metric_tol_.rtol}));
    if (auto auj = file("AUJ"))
      items_.push_back(compare("metrics", "AUJ", to_t({r->auj}), *auj, Tol{0.0, metric_tol_.rtol}));
  }

  void check_case(const Json& cs) {
    const std::string name = str(cs, "name");
    try {
      run_case(cs, name);
    } catch (const c10::Error& e) {
      fail(name, "(case)", std::string("torch error: ") + e.what_without_backtrace());
    } catch (const std::exception& e) {
      fail(name, "(case)", e.what());
    }
  }

 private:
  void run_case(const Json& cs, const std::string& name) {
    std::map<std::string, torch::Tensor> in;
    if (const auto* ins = find(cs, "inputs")) {
      for (const auto& [k, spec] : ins->items()) {
        auto t = load_npy(dir_ + "/" + str(spec, "file"));
        if (!t) return fail(name, k, t.message());
        in[k] = *t;
      }
    }
    if (!in.count("x_t")) return fail(name, "x_t", "case has no x_t input");
    const auto x_t = in["x_t"];
    const int64_t B = x_t.size(0);
    model::Conditions c;
    if (in.count("text_embeddings")) c.text_embeddings = in["text_embeddings"];
    if (in.count("conditions_mask")) c.conditions_mask = in["conditions_mask"].to(torch::kBool);
    if (in.count("pos_pe_abs")) c.pos_pe_abs = in["pos_pe_abs"];
    if (in.count("pe_bias")) c.pe_bias = in["pe_bias"];
    if (in.count("mask")) c.mask = in["mask"].to(torch::kBool);

    std::vector<int64_t> ts;
    if (const auto* tv = find(cs, "timesteps"))
      for (const auto& v : *tv) ts.push_back(static_cast<int64_t>(v.get<double>()));
    const auto* sv = find(cs, "bpe_denoising_step_s");
    const bool case_uncond = [&] {
      const auto* u = find(cs, "uncond");
      return u && u->is_boolean() && u->get<bool>();
    }();
    const auto* elem_modes = find(cs, "element_modes");

    // Per-element (training path) case: one forward with per-element t and mode.
    torch::Tensor frame_mask;
    if (elem_modes && elem_modes->is_array()) {
      if (static_cast<int64_t>(ts.size()) != B || static_cast<int64_t>(elem_modes->size()) != B)
        return fail(name, "(case)", "element_modes/timesteps must have B entries");
      std::vector<float> w;
      for (const auto& m : *elem_modes) w.push_back(m.get<std::string>() == "RPE" ? 1.f : 0.f);
      auto tt = torch::tensor(ts, torch::kLong);
      auto ww = torch::tensor(w, torch::kFloat);
      model::Trace tr;
      torch::NoGradGuard ng;
      auto x0 = model_->forward(x_t, tt, c, ww, case_uncond, &tr);
      frame_mask = c.mask;
      for_each_tensor(cs, name, [&](const std::string& key, const torch::Tensor& want) {
        const Key k = parse_key(key);
        torch::Tensor got = k.base == "x0" ? x0 : trace_get(tr, k.base);
        if (!got.defined()) return fail(name, key, "don't know how to compute '" + key + "'");
        items_.push_back(compare(name, key, got, want, tol_, frame_mask));
      });
      return;
    }

    std::map<std::string, torch::Tensor> outs_by_name;
    if (const auto* outs = find(cs, "outputs"))
      for (const auto& [k, spec] : outs->items())
        if (auto t = load_npy(dir_ + "/" + str(spec, "file"))) outs_by_name[k] = *t;

    for_each_tensor(cs, name, [&](const std::string& key, const torch::Tensor& want) {
      if (key == "sampler_noise") return;  // an input of the x_prev step, stored with outputs
      const Key k = parse_key(key);
      if (k.base.empty()) return fail(name, key, "don't know how to compute '" + key + "'");
      int64_t t;
      if (k.t)
        t = *k.t;
      else if (ts.size() == 1)
        t = ts[0];
      else
        return fail(name, key, "ambiguous timestep");
      int s = cfg_.bpe_denoising_step;
      if (sv && sv->is_number()) s = static_cast<int>(sv->get<double>());
      if (sv && sv->is_object()) {
        const auto* e = find(*sv, k.tag);
        if (!e) return fail(name, key, "no bpe_denoising_step_s for tag '" + k.tag + "'");
        s = static_cast<int>(e->get<double>());
      }
      const bool rpe = !model::bpe_use_ape(t, s);
      if (!k.tag.empty() && (k.tag == "rpe") != rpe) {
        // The file's name states the mode the reference used; our BPE rule must agree.
        return fail(name, key,
                    "BPE rule gives " + std::string(rpe ? "RPE" : "APE") +
                        " at t=" + std::to_string(t) + " s=" + std::to_string(s));
      }
      torch::NoGradGuard ng;
      const auto tt = torch::full({B}, t, torch::kLong);
      const auto ww = torch::full({B}, rpe ? 1.f : 0.f);
      if (k.cfg || k.base == "x_prev") {
        if (B != 1) return fail(name, key, "CFG check needs B = 1");
        auto g = guided_x0(model_, c, x_t[0], t, rpe, guidance_);
        if (!g) return fail(name, key, g.message());
        torch::Tensor got = g->unsqueeze(0);
        if (k.base == "x_prev") {
          if (!outs_by_name.count("sampler_noise"))
            return fail(name, key, "x_prev needs sampler_noise");
          static const Schedule sched = Schedule::cosine(1000);
          got = p_sample_step(sched, x_t, t, got, outs_by_name["sampler_noise"]);
        }
        items_.push_back(compare(name, key, got, want, tol_));
        return;
      }
      model::Trace tr;
      auto x0 = model_->forward(x_t, tt, c, ww, case_uncond || k.uncond, &tr);
      torch::Tensor got = k.base == "x0" ? x0 : trace_get(tr, k.base);
      items_.push_back(compare(name, key, got, want, tol_, c.mask));
    });
  }

  template <typename Fn>
  void for_each_tensor(const Json& cs, const std::string& name, Fn fn) {
    for (const char* group : {"outputs", "intermediates"}) {
      const auto* g = find(cs, group);
      if (!g) continue;
      for (const auto& [k, spec] : g->items()) {
        auto want = load_npy(dir_ + "/" + str(spec, "file"));
        if (!want) {
          fail(name, k, want.message());
          continue;
        }
        fn(k, *want);
      }
    }
  }

  std::string dir_;
  Json man_;
  model::FlowMDMConfig cfg_;
  model::FlowMDM model_{nullptr};
  double guidance_ = 2.5;
  Tol tol_;
  double diff_rtol_ = 1e-12;
  Tol metric_tol_{1e-6, 1e-5};
  std::vector<CheckItem> items_;
};

}  // namespace

Result<model::FlowMDM> load_fixture_model(const std::string& dir) {
  auto man = read_json_file(dir + "/manifest.json");
  if (!man) return man.status();
  try {
    Checker ck(dir, *man);
    if (Status s = ck.setup(); !s) return s;
    return ck.model();
  } catch (const c10::Error& e) {
    return error(Errc::kInternal, dir + ": " + e.what_without_backtrace());
  }
}

Result<double> fixture_guidance(const std::string& dir) {
  auto man = read_json_file(dir + "/manifest.json");
  if (!man) return man.status();
  const auto* cfg = find(*man, "config");
  if (!cfg) return error(Errc::kParseError, dir + "/manifest.json: no config");
  return num(*cfg, "guidance_scale", 2.5);
}

Result<std::vector<CheckItem>> run_reference_checks(const std::string& dir) {
  auto man = read_json_file(dir + "/manifest.json");
  if (!man) return man.status();
  try {
    Checker ck(dir, *man);
    if (Status s = ck.setup(); !s) return s;
    ck.check_buffers();
    if (const auto* cases = find(*man, "cases"))
      for (const auto& cs : *cases) ck.check_case(cs);
    ck.check_diffusion();
    ck.check_metrics();
    return ck.items();
  } catch (const c10::Error& e) {
    return error(Errc::kInternal, dir + ": " + e.what_without_backtrace());
  }
}

}  // namespace anim::diffusion
