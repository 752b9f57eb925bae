#include "runtime/model/config.hpp"

#include <cmath>
#include <functional>
#include <map>

namespace anim::model {

int64_t FlowMDMConfig::ff_inner() const {
  // The reference passes ff_mult = round(ff_size / d) to x-transformers (python round).
  const double r = static_cast<double>(ff_size) / static_cast<double>(latent_dim);
  auto mult = static_cast<int64_t>(std::nearbyint(r));
  if (mult < 1) mult = 1;
  return mult * latent_dim;
}

Status FlowMDMConfig::validate(const std::string& where) const {
  auto bad = [&](const std::string& what) {
    return error(Errc::kInvalidArgument, where + ": invalid model config: " + what);
  };
  if (input_feats <= 0) return bad("input_feats must be > 0");
  if (latent_dim <= 0 || latent_dim % 2 != 0) return bad("latent_dim must be even and > 0");
  if (num_layers <= 0) return bad("num_layers must be > 0");
  if (heads <= 0 || dim_head <= 0) return bad("heads and dim_head must be > 0");
  if (ff_size <= 0) return bad("ff_size must be > 0");
  if (clip_dim <= 0) return bad("clip_dim must be > 0");
  if (rotary_dim <= 0 || rotary_dim % 2 != 0 || rotary_dim > dim_head)
    return bad("rotary_dim must be even, > 0 and <= dim_head");
  if (rpe_horizon < 0) return bad("rpe_horizon must be >= 0");
  if (dropout < 0 || dropout >= 1) return bad("dropout must be in [0,1)");
  if (layer_dropout < 0 || layer_dropout >= 1) return bad("layer_dropout must be in [0,1)");
  if (cond_mask_prob < 0 || cond_mask_prob > 1) return bad("cond_mask_prob must be in [0,1]");
  if (bpe_denoising_step < -1 || bpe_denoising_step > 1000)
    return bad("bpe_denoising_step must be in [-1,1000]");
  if (prediction != "x0" && prediction != "v" && prediction != "x0_skip")
    return bad("prediction must be \"x0\", \"v\" or \"x0_skip\", got \"" + prediction + "\"");
  if (!(skip_sigma > 0 && skip_sigma <= 100)) return bad("skip_sigma must be in (0, 100]");
  if (diffusion_steps < 2 || diffusion_steps > 1000)
    return bad("diffusion_steps must be in [2, 1000], got " + std::to_string(diffusion_steps));
  return Status::ok();
}

Result<FlowMDMConfig> config_from_toml(const toml::table& t, const std::string& where) {
  FlowMDMConfig c;
  std::map<std::string, std::function<Status(const toml::node&, const std::string&)>> setters;
  auto int_key = [&](const char* name, auto* field) {
    setters[name] = [field](const toml::node& n, const std::string& w) {
      auto v = n.value<int64_t>();
      if (!n.is_integer() || !v) return error(Errc::kParseError, w + ": expected an integer");
      *field = static_cast<std::remove_pointer_t<decltype(field)>>(*v);
      return Status::ok();
    };
  };
  auto num_key = [&](const char* name, double* field) {
    setters[name] = [field](const toml::node& n, const std::string& w) {
      if (!n.is_number()) return error(Errc::kParseError, w + ": expected a number");
      *field = *n.value<double>();
      return Status::ok();
    };
  };
  int_key("input_feats", &c.input_feats);
  int_key("latent_dim", &c.latent_dim);
  int_key("num_layers", &c.num_layers);
  int_key("heads", &c.heads);
  int_key("dim_head", &c.dim_head);
  int_key("ff_size", &c.ff_size);
  int_key("clip_dim", &c.clip_dim);
  int_key("rotary_dim", &c.rotary_dim);
  int_key("rpe_horizon", &c.rpe_horizon);
  int_key("bpe_denoising_step", &c.bpe_denoising_step);
  int_key("diffusion_steps", &c.diffusion_steps);
  num_key("ape_scale_init", &c.ape_scale_init);
  num_key("dropout", &c.dropout);
  num_key("layer_dropout", &c.layer_dropout);
  num_key("cond_mask_prob", &c.cond_mask_prob);
  num_key("skip_sigma", &c.skip_sigma);
  setters["prediction"] = [&c](const toml::node& n, const std::string& w) {
    if (!n.is_string())
      return error(Errc::kParseError, w + ": expected \"x0\", \"v\" or \"x0_skip\"");
    c.prediction = *n.value<std::string>();
    return Status::ok();
  };

  for (const auto& [k, node] : t) {
    const std::string key(k.str());
    std::string w = where + ": key '" + key + "'";
    if (auto src = node.source(); src.begin) w += " (line " + std::to_string(src.begin.line) + ")";
    auto it = setters.find(key);
    if (it == setters.end()) return error(Errc::kParseError, w + ": unknown model config key");
    if (Status s = it->second(node, w); !s) return s;
  }
  if (Status s = c.validate(where); !s) return s;
  return c;
}

toml::table to_toml(const FlowMDMConfig& c) {
  toml::table t{{"input_feats", c.input_feats},
                {"latent_dim", c.latent_dim},
                {"num_layers", c.num_layers},
                {"heads", c.heads},
                {"dim_head", c.dim_head},
                {"ff_size", c.ff_size},
                {"clip_dim", c.clip_dim},
                {"rotary_dim", c.rotary_dim},
                {"rpe_horizon", c.rpe_horizon},
                {"ape_scale_init", c.ape_scale_init},
                {"dropout", c.dropout},
                {"layer_dropout", c.layer_dropout},
                {"cond_mask_prob", c.cond_mask_prob},
                {"bpe_denoising_step", static_cast<int64_t>(c.bpe_denoising_step)}};
  // Written only when not the reference's, so reference-like weight files keep their exact
  // header.
  if (c.prediction != "x0") t.insert("prediction", c.prediction);
  if (c.prediction == "x0_skip") t.insert("skip_sigma", c.skip_sigma);
  if (c.diffusion_steps != 1000)
    t.insert("diffusion_steps", static_cast<int64_t>(c.diffusion_steps));
  return t;
}

}  // namespace anim::model
