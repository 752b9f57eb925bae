#include "runtime/train/train_config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "runtime/generate/decode_key.hpp"

namespace anim::train {

namespace {

std::string where_of(const std::string& src, const std::string& table, const std::string& key,
                     const toml::node& n) {
  std::string w = src + ": key '" + table + "." + key + "'";
  if (auto s = n.source(); s.begin) w += " (line " + std::to_string(s.begin.line) + ")";
  return w;
}

using Setter = std::function<Status(const toml::node&, const std::string&)>;

template <typename T>
Setter int_setter(T* f, int64_t lo, int64_t hi) {
  return [f, lo, hi](const toml::node& n, const std::string& w) -> Status {
    if (!n.is_integer()) return error(Errc::kParseError, w + ": expected an integer");
    const int64_t v = *n.value<int64_t>();
    if (v < lo || v > hi) {
      return error(Errc::kOutOfRange, w + ": " + std::to_string(v) + " not in [" +
                                          std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    *f = static_cast<T>(v);
    return Status::ok();
  };
}

Setter num_setter(double* f, double lo, double hi) {
  return [f, lo, hi](const toml::node& n, const std::string& w) -> Status {
    if (!n.is_number()) return error(Errc::kParseError, w + ": expected a number");
    const double v = *n.value<double>();
    if (!(v >= lo && v <= hi)) {
      return error(Errc::kOutOfRange, w + ": " + std::to_string(v) + " out of range [" +
                                          std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
    *f = v;
    return Status::ok();
  };
}

Setter choice_setter(std::string* f, std::vector<std::string> allowed) {
  return [f, allowed](const toml::node& n, const std::string& w) -> Status {
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "\"" : ", \"") + a + "\"";
    if (!n.is_string()) return error(Errc::kParseError, w + ": expected one of " + list);
    const std::string v = *n.value<std::string>();
    if (std::find(allowed.begin(), allowed.end(), v) == allowed.end())
      return error(Errc::kInvalidArgument, w + ": \"" + v + "\" is not one of " + list);
    *f = v;
    return Status::ok();
  };
}

Status apply(const toml::table& t, const std::string& src, const std::string& name,
             const std::map<std::string, Setter>& setters) {
  for (const auto& [k, node] : t) {
    const std::string key(k.str());
    const std::string w = where_of(src, name, key, node);
    auto it = setters.find(key);
    if (it == setters.end()) return error(Errc::kParseError, w + ": unknown key");
    if (auto s = it->second(node, w); !s) return s;
  }
  return Status::ok();
}

// [data]: only the dataset folder.
Status parse_data(const toml::table& d, const std::string& source, TrainConfig& c) {
  for (const auto& [k, node] : d) {
    const std::string key(k.str());
    const std::string w = where_of(source, "data", key, node);
    if (key != "dir") return error(Errc::kParseError, w + ": unknown key");
    if (!node.is_string()) return error(Errc::kParseError, w + ": expected a string");
    c.data_dir = *node.value<std::string>();
  }
  return Status::ok();
}

// [text]: the learned text encoder's sizes.
Status parse_text(const toml::table& t, const std::string& source, TrainConfig& c) {
  auto& x = c.text;
  std::map<std::string, Setter> s{{"embed_dim", int_setter(&x.embed_dim, 1, 4096)},
                                  {"hidden_dim", int_setter(&x.hidden_dim, 1, 8192)},
                                  {"layers", int_setter(&x.layers, 0, 8)},
                                  {"heads", int_setter(&x.heads, 1, 64)},
                                  {"max_tokens", int_setter(&x.max_tokens, 1, 256)}};
  if (auto st = apply(t, source, "text", s); !st) return st;
  if (x.layers > 0 && x.embed_dim % x.heads != 0)
    return error(Errc::kInvalidArgument, source + ": text.embed_dim must be divisible by heads");
  return Status::ok();
}

// [train]: the optimiser, crops, augmentation, validation and checkpoints.
Status parse_train(const toml::table& t, const std::string& source, TrainConfig& c) {
  auto& o = c.optim;
  std::map<std::string, Setter> s{
      {"seed", int_setter(&o.seed, 0, INT64_MAX)},
      {"steps", int_setter(&o.steps, 1, int64_t{1} << 40)},
      {"batch_size", int_setter(&o.batch_size, 1, 4096)},
      {"lr", num_setter(&o.lr, 0.0, 1.0)},
      {"weight_decay", num_setter(&o.weight_decay, 0.0, 10.0)},
      {"double_step",
       [&o](const toml::node& n, const std::string& w) -> Status {
         if (!n.is_boolean()) return error(Errc::kParseError, w + ": expected true/false");
         o.double_step = *n.value<bool>();
         return Status::ok();
       }},
      {"min_crop", int_setter(&o.min_crop, 2, 100000)},
      {"max_crop", int_setter(&o.max_crop, 2, 100000)},
      {"rpe_ratio", num_setter(&o.rpe_ratio, 0.0, 1.0)},
      {"content_balance", num_setter(&o.content_balance, 0.0, 1.0)},
      {"speed_prob", num_setter(&o.speed_prob, 0.0, 1.0)},
      {"speed_max", num_setter(&o.speed_max, 1.0, 4.0)},
      {"speed_contents",
       [&o](const toml::node& n, const std::string& w) -> Status {
         const auto* a = n.as_array();
         if (a == nullptr) return error(Errc::kParseError, w + ": expected an array of labels");
         o.speed_contents.clear();
         for (const auto& e : *a) {
           if (!e.is_string())
             return error(Errc::kParseError, w + ": expected content labels (strings)");
           o.speed_contents.push_back(*e.value<std::string>());
         }
         return Status::ok();
       }},
      {"composition_prob", num_setter(&o.composition_prob, 0.0, 1.0)},
      {"composition_blend", int_setter(&o.composition_blend, 0, 100)},
      {"threads", int_setter(&o.threads, 1, 256)},
      {"loss_weighting", choice_setter(&o.loss_weighting, {"none", "min_snr", "v", "edm"})},
      {"min_snr_gamma", num_setter(&o.min_snr_gamma, 0.01, 1e6)},
      {"velocity_loss", num_setter(&o.velocity_loss, 0.0, 1e3)},
      {"ema_decay", num_setter(&o.ema_decay, 0.0, 0.999999)},
      {"warmup_steps", int_setter(&o.warmup_steps, 0, int64_t{1} << 40)},
      {"crop_length", choice_setter(&o.crop_length, {"clip", "batch"})},
      {"log_every", int_setter(&o.log_every, 1, int64_t{1} << 40)},
      {"val_every", int_setter(&o.val_every, 0, int64_t{1} << 40)},
      {"val_batches", int_setter(&o.val_batches, 0, 100000)},
      {"checkpoint_minutes", num_setter(&o.checkpoint_minutes, 0.0, 1e6)},
      {"keep_checkpoints", int_setter(&o.keep_checkpoints, 1, 1000)}};
  if (auto st = apply(t, source, "train", s); !st) return st;
  if (o.min_crop > o.max_crop)
    return error(Errc::kInvalidArgument, source + ": train.min_crop > train.max_crop");
  if (o.speed_prob > 0 && o.speed_max <= 1.0)
    return error(Errc::kInvalidArgument,
                 source +
                     ": train.speed_prob > 0 needs train.speed_max > 1 (the fastest "
                     "playback; 1 = as captured)");
  return Status::ok();
}

// [sampling]: the sampler the run's bundle is exported with (decode keys: the bundle's own).
Status parse_sampling(const toml::table& root, const toml::table& t, const std::string& source,
                      TrainConfig& c) {
  auto& p = c.sampling;
  std::map<std::string, Setter> s{
      {"steps", int_setter(&p.steps, 1, 1000)},
      {"guidance", num_setter(&p.guidance, 0.0, 100.0)},
      {"eta", num_setter(&p.eta, 0.0, 1.0)},
      {"condition_blend", int_setter(&p.condition_blend, 0, 100)},
      {"attention_window", int_setter(&p.attention_window, 0, 100000)},
      {"attention_window_min_t", int_setter(&p.attention_window_min_t, 0, 999)},
      {"attention_full_zone", int_setter(&p.attention_full_zone, 0, 1000)},
      {"jump_guard_speed", num_setter(&p.jump_guard_speed, 0.0, 1000.0)},
      {"jump_guard_deviation", num_setter(&p.jump_guard_deviation, 0.0, 10.0)}};
  // The decode keys are the bundle's own (runtime/generate/decode_key.hpp), read below.
  const Setter later = [](const toml::node&, const std::string&) { return Status::ok(); };
  s.emplace("decode", later);
  s.emplace("decode_velocity_weight", later);
  if (auto st = apply(t, source, "sampling", s); !st) return st;
  auto decode = generate::decode_options_from_toml(root, source);
  if (!decode) return decode.status();
  p.decode = *decode;
  if (p.attention_window > c.model.rpe_horizon)
    return error(Errc::kInvalidArgument,
                 source + ": sampling.attention_window exceeds model.rpe_horizon");
  return Status::ok();
}

}  // namespace

Result<TrainConfig> parse_train_config(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    return error(Errc::kParseError, source + ":" + std::to_string(b.line) + ":" +
                                        std::to_string(b.column) + ": " +
                                        std::string(e.description()));
  }
  TrainConfig c;
  c.source = source;
  for (const auto& [k, node] : root) {
    const std::string key(k.str());
    if (key != "data" && key != "model" && key != "text" && key != "train" && key != "sampling")
      return error(Errc::kParseError, where_of(source, "", key, node) + ": unknown table");
    if (!node.is_table())
      return error(Errc::kParseError, where_of(source, "", key, node) + ": expected a table");
  }
  if (auto* d = root["data"].as_table())
    if (auto st = parse_data(*d, source, c); !st) return st;
  if (auto* m = root["model"].as_table()) {
    auto r = model::config_from_toml(*m, source + " [model]");
    if (!r) return r.status();
    c.model = *r;
    c.model_input_feats_set = m->contains("input_feats");
  }
  if (auto* t = root["text"].as_table())
    if (auto st = parse_text(*t, source, c); !st) return st;
  if (auto* t = root["train"].as_table())
    if (auto st = parse_train(*t, source, c); !st) return st;
  if (auto* t = root["sampling"].as_table())
    if (auto st = parse_sampling(root, *t, source, c); !st) return st;
  if (c.sampling.steps > c.model.diffusion_steps)
    return error(Errc::kInvalidArgument,
                 source + ": sampling.steps " + std::to_string(c.sampling.steps) +
                     " exceeds model.diffusion_steps " + std::to_string(c.model.diffusion_steps) +
                     " (a sampler can visit at most the model's steps)");
  c.text.out_dim = c.model.clip_dim;
  return c;
}

Result<TrainConfig> load_train_config(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return error(Errc::kNotFound, "cannot open training config " + path);
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_train_config(ss.str(), path);
}

std::string to_toml_string(const TrainConfig& c) {
  toml::table root;
  root.insert("data", toml::table{{"dir", c.data_dir}});
  root.insert("model", model::to_toml(c.model));
  root.insert("text", toml::table{{"embed_dim", c.text.embed_dim},
                                  {"hidden_dim", c.text.hidden_dim},
                                  {"layers", c.text.layers},
                                  {"heads", c.text.heads},
                                  {"max_tokens", c.text.max_tokens}});
  const auto& o = c.optim;
  root.insert("train", toml::table{{"seed", static_cast<int64_t>(o.seed)},
                                   {"steps", o.steps},
                                   {"batch_size", o.batch_size},
                                   {"lr", o.lr},
                                   {"weight_decay", o.weight_decay},
                                   {"double_step", o.double_step},
                                   {"min_crop", o.min_crop},
                                   {"max_crop", o.max_crop},
                                   {"rpe_ratio", o.rpe_ratio},
                                   {"content_balance", o.content_balance},
                                   {"threads", static_cast<int64_t>(o.threads)},
                                   {"log_every", o.log_every},
                                   {"val_every", o.val_every},
                                   {"val_batches", o.val_batches},
                                   {"checkpoint_minutes", o.checkpoint_minutes},
                                   {"keep_checkpoints", o.keep_checkpoints}});
  if (o.speed_prob > 0) {  // written only when on, so older configs keep their exact text
    auto* t = root["train"].as_table();
    t->insert("speed_prob", o.speed_prob);
    t->insert("speed_max", o.speed_max);
    toml::array labels;
    for (const auto& l : o.speed_contents) labels.push_back(l);
    t->insert("speed_contents", labels);
  }
  // The recipe keys below are written only when not the reference's, as speed_prob.
  auto* tt = root["train"].as_table();
  if (o.loss_weighting != "none") {
    tt->insert("loss_weighting", o.loss_weighting);
    tt->insert("min_snr_gamma", o.min_snr_gamma);
  }
  if (o.velocity_loss > 0) tt->insert("velocity_loss", o.velocity_loss);
  if (o.ema_decay > 0) tt->insert("ema_decay", o.ema_decay);
  if (o.warmup_steps > 0) tt->insert("warmup_steps", o.warmup_steps);
  if (o.crop_length != "clip") tt->insert("crop_length", o.crop_length);
  if (o.composition_prob > 0) {
    tt->insert("composition_prob", o.composition_prob);
    tt->insert("composition_blend", o.composition_blend);
  }
  root.insert("sampling", toml::table{{"steps", static_cast<int64_t>(c.sampling.steps)},
                                      {"guidance", c.sampling.guidance},
                                      {"eta", c.sampling.eta},
                                      {"condition_blend", c.sampling.condition_blend},
                                      {"attention_window", c.sampling.attention_window},
                                      {"attention_window_min_t", c.sampling.attention_window_min_t},
                                      {"attention_full_zone", c.sampling.attention_full_zone}});
  if (c.sampling.jump_guard_speed > 0)  // as speed_prob: older configs keep their exact text
    root["sampling"].as_table()->insert("jump_guard_speed", c.sampling.jump_guard_speed);
  if (c.sampling.jump_guard_deviation > 0)
    root["sampling"].as_table()->insert("jump_guard_deviation", c.sampling.jump_guard_deviation);
  generate::decode_options_to_toml(c.sampling.decode, *root["sampling"].as_table());
  std::ostringstream out;
  out << root;
  return out.str();
}

}  // namespace anim::train
