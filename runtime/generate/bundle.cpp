#include "runtime/generate/bundle.hpp"

#include <toml++/toml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "runtime/core/npy.hpp"
#include "runtime/generate/decode_key.hpp"
#include "runtime/model/device.hpp"

namespace anim::generate {

namespace fs = std::filesystem;

namespace {

Result<std::string> read_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  if (!f) return error(Errc::kNotFound, p.string() + ": missing or unreadable");
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

Status write_text_atomic(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    if (!f) return error(Errc::kIoError, "cannot write " + tmp.string());
    f << text;
    f.close();  // small files sit in the buffer until close, where a full disk shows
    if (!f) return error(Errc::kIoError, "write failed: " + tmp.string());
  }
  std::error_code ec;
  fs::rename(tmp, p, ec);
  if (ec) return error(Errc::kIoError, "cannot rename " + tmp.string() + ": " + ec.message());
  return Status::ok();
}

Status rename_into(const fs::path& tmp, const fs::path& p) {
  std::error_code ec;
  fs::rename(tmp, p, ec);
  if (ec) return error(Errc::kIoError, "cannot rename " + tmp.string() + ": " + ec.message());
  return Status::ok();
}

std::string key_where(const std::string& file, const std::string& key, const toml::node* n) {
  std::string w = file + ": key '" + key + "'";
  if (n != nullptr)
    if (auto s = n->source(); s.begin) w += " (line " + std::to_string(s.begin.line) + ")";
  return w;
}

template <typename T>
Result<T> need(const toml::table& root, const std::string& file, const std::string& path) {
  const toml::node* n = root.at_path(path).node();
  if (n == nullptr) return error(Errc::kParseError, file + ": missing key '" + path + "'");
  auto v = n->value<T>();
  if (!v) return error(Errc::kParseError, key_where(file, path, n) + ": wrong type");
  return *v;
}

Result<std::vector<float>> read_vector(const fs::path& p, int64_t expect) {
  auto a = npy::read(p.string());
  if (!a) return a.status();
  if (a->shape.size() != 1 || (expect > 0 && a->shape[0] != expect)) {
    return error(Errc::kParseError, p.string() + ": expected shape [" + std::to_string(expect) +
                                        "], found " + npy::shape_to_string(a->shape));
  }
  auto v = a->to_float();
  for (float x : v)
    if (!std::isfinite(x)) return error(Errc::kParseError, p.string() + ": non-finite value");
  return v;
}

}  // namespace

std::string skeleton_to_toml(const skeleton::Skeleton& s) {
  toml::array names, parents, offsets;
  for (int j = 0; j < s.num_joints(); ++j) {
    names.push_back(s.names[static_cast<size_t>(j)]);
    parents.push_back(static_cast<int64_t>(s.parents[static_cast<size_t>(j)]));
    const auto& o = s.offsets[static_cast<size_t>(j)];
    offsets.push_back(toml::array{o.x(), o.y(), o.z()});
  }
  toml::table t{
      {"skeleton",
       toml::table{
           {"names", names}, {"parents", parents}, {"offsets", offsets}, {"units", "metres"}}}};
  std::ostringstream o;
  o << t;
  return o.str();
}

Result<skeleton::Skeleton> skeleton_from_toml(const std::string& text, const std::string& where) {
  toml::table root;
  try {
    root = toml::parse(text, where);
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError, where + ":" + std::to_string(e.source().begin.line) + ": " +
                                        std::string(e.description()));
  }
  auto* names = root.at_path("skeleton.names").as_array();
  auto* parents = root.at_path("skeleton.parents").as_array();
  auto* offsets = root.at_path("skeleton.offsets").as_array();
  if (!names || !parents || !offsets)
    return error(Errc::kParseError, where + ": needs skeleton.names, .parents and .offsets arrays");
  if (names->size() != parents->size() || names->size() != offsets->size())
    return error(Errc::kParseError, where + ": skeleton arrays differ in length");
  skeleton::Skeleton s;
  for (size_t j = 0; j < names->size(); ++j) {
    auto n = (*names)[j].value<std::string>();
    auto p = (*parents)[j].value<int64_t>();
    auto* o = (*offsets)[j].as_array();
    if (!n || !p || !o || o->size() != 3)
      return error(Errc::kParseError, where + ": bad skeleton entry " + std::to_string(j));
    Eigen::Vector3d off;
    for (int k = 0; k < 3; ++k) {
      auto v = (*o)[static_cast<size_t>(k)].value<double>();
      if (!v) return error(Errc::kParseError, where + ": bad offset of joint " + *n);
      off[k] = *v;
    }
    if (*p >= static_cast<int64_t>(j) || *p < -1)
      return error(Errc::kParseError, where + ": joint " + *n + " has invalid parent");
    s.add_joint(*n, static_cast<int>(*p), off);
  }
  if (auto st = s.validate(); !st) return error(Errc::kParseError, where + ": " + st.message());
  return s;
}

namespace {

// A file the bundle names under `key` (default `dflt`), inside the bundle folder.
fs::path file_of(const fs::path& dir, const toml::table& root, const char* key, const char* dflt) {
  return dir / root.at_path(key).value_or(std::string(dflt));
}

// [bundle]: format, name, fps and the feature layout.
Status read_header(const toml::table& root, const std::string& toml_file, Bundle& b) {
  auto format = need<int64_t>(root, toml_file, "bundle.format");
  if (!format) return format.status();
  if (*format != kBundleFormat)
    return error(Errc::kUnsupported, toml_file + ": bundle format " + std::to_string(*format) +
                                         " not supported (expected " +
                                         std::to_string(kBundleFormat) + ")");
  b.name = root.at_path("bundle.name").value_or(std::string("unnamed"));
  auto fps = need<int64_t>(root, toml_file, "bundle.fps");
  if (!fps) return fps.status();
  if (*fps <= 0 || *fps > 1000) return error(Errc::kParseError, toml_file + ": bad bundle.fps");
  b.fps = static_cast<int>(*fps);
  auto layout = need<std::string>(root, toml_file, "bundle.feature_layout");
  if (!layout) return layout.status();
  b.layout_name = *layout;
  auto lay = skeleton::layout_by_name(*layout);
  if (!lay) return error(Errc::kParseError, toml_file + ": " + lay.message());
  b.layout = *lay;
  return Status::ok();
}

// The normalisation statistics and the skeleton.
Status read_data_files(const fs::path& dir, const toml::table& root, Bundle& b) {
  auto mean = read_vector(file_of(dir, root, "bundle.mean", "mean.npy"), b.layout.dim);
  if (!mean) return mean.status();
  auto stdv = read_vector(file_of(dir, root, "bundle.std", "std.npy"), b.layout.dim);
  if (!stdv) return stdv.status();
  b.mean = std::move(*mean);
  b.std = std::move(*stdv);

  const fs::path skel_file = file_of(dir, root, "bundle.skeleton", "skeleton.toml");
  auto skel_text = read_text(skel_file);
  if (!skel_text) return skel_text.status();
  auto skel = skeleton_from_toml(*skel_text, skel_file.string());
  if (!skel) return skel.status();
  b.skeleton = std::move(*skel);
  return Status::ok();
}

// The denoiser's weights, in eval mode; its input must be the layout's features.
Status load_denoiser(const fs::path& den, torch::Device device, Bundle& b) {
  auto m = model::load_model(den.string(), device);
  if (!m) return m.status();
  b.model = *m;
  b.model->eval();
  if (b.model->config().input_feats != b.layout.dim)
    return error(Errc::kParseError, den.string() + ": denoiser has " +
                                        std::to_string(b.model->config().input_feats) +
                                        " input features, layout '" + b.layout_name + "' has " +
                                        std::to_string(b.layout.dim));
  return Status::ok();
}

// [text]: the learned encoder, its vocabulary and weights, sized to the denoiser's clip_dim.
Status load_text_encoder(const fs::path& dir, const toml::table& root, const std::string& toml_file,
                         Bundle& b) {
  auto kind = root.at_path("text.encoder").value_or(std::string("learned"));
  if (kind != "learned")
    return error(Errc::kUnsupported, toml_file + ": text.encoder '" + kind +
                                         "' not supported by bundles (only 'learned')");
  text::LearnedEncoderConfig tc;
  for (auto [key, field] :
       {std::pair{"text.embed_dim", &tc.embed_dim}, std::pair{"text.hidden_dim", &tc.hidden_dim},
        std::pair{"text.out_dim", &tc.out_dim}, std::pair{"text.layers", &tc.layers},
        std::pair{"text.heads", &tc.heads}, std::pair{"text.max_tokens", &tc.max_tokens}}) {
    auto v = need<int64_t>(root, toml_file, key);
    if (!v) return v.status();
    if (*v < 0 || *v > 65536) return error(Errc::kParseError, toml_file + ": bad " + key);
    *field = *v;
  }
  if (tc.out_dim != b.model->config().clip_dim)
    return error(Errc::kParseError, toml_file + ": text.out_dim " + std::to_string(tc.out_dim) +
                                        " != denoiser clip_dim " +
                                        std::to_string(b.model->config().clip_dim));
  if (tc.embed_dim <= 0 || tc.heads <= 0 || tc.max_tokens <= 0 ||
      (tc.layers > 0 && tc.embed_dim % tc.heads != 0))
    return error(Errc::kParseError, toml_file + ": inconsistent [text] sizes");
  auto vocab = text::Vocabulary::load(file_of(dir, root, "text.vocabulary", "vocab.txt").string());
  if (!vocab) return vocab.status();
  b.encoder = std::make_shared<text::LearnedTextEncoder>(std::move(*vocab), tc);
  if (auto st =
          b.encoder->load_weights(file_of(dir, root, "text.weights", "text_encoder.pt").string());
      !st)
    return st;
  b.encoder->to(b.model->device());
  b.encoder->set_training(false);
  return Status::ok();
}

// [sampling]: the defaults generation runs with, checked against the denoiser.
Status read_sampling(const toml::table& root, const std::string& toml_file, const fs::path& den,
                     Bundle& b) {
  b.sampling.steps = static_cast<int>(root.at_path("sampling.steps").value_or(int64_t{20}));
  // [model] in bundle.toml mirrors the denoiser's header; the number of diffusion steps changes
  // what the weights mean, so a hand-edited one must not silently disagree (absent = 1000).
  const int T_steps = b.model->config().diffusion_steps;
  if (const auto listed = root.at_path("model.diffusion_steps").value<int64_t>();
      listed && *listed != T_steps)
    return error(Errc::kParseError, toml_file + ": [model] diffusion_steps " +
                                        std::to_string(*listed) + " but " + den.string() +
                                        " was trained with " + std::to_string(T_steps));
  if (b.sampling.steps < 1 || b.sampling.steps > T_steps)
    return error(Errc::kParseError, toml_file + ": [sampling] steps " +
                                        std::to_string(b.sampling.steps) + " must be in [1, " +
                                        std::to_string(T_steps) +
                                        "] (the model's diffusion_steps)");
  b.sampling.guidance = root.at_path("sampling.guidance").value_or(1.5);
  b.sampling.eta = root.at_path("sampling.eta").value_or(0.0);
  if (!(b.sampling.eta >= 0.0 && b.sampling.eta <= 1.0))
    return error(Errc::kParseError, toml_file + ": [sampling] eta must be in [0, 1]");
  // Integer [sampling] keys: absent = 0 (what bundles written before the key meant).
  auto sampling_int = [&](const char* key, int64_t hi, const std::string& why, int* out) -> Status {
    const int64_t v = root.at_path(std::string("sampling.") + key).value_or(int64_t{0});
    if (v < 0 || v > hi)
      return error(Errc::kParseError, toml_file + ": [sampling] " + key + " " + std::to_string(v) +
                                          " must be in [0, " + std::to_string(hi) + "]" + why);
    *out = static_cast<int>(v);
    return Status::ok();
  };
  if (auto st = sampling_int("condition_blend", 100, "", &b.sampling.condition_blend); !st)
    return st;
  b.sampling.bpe_denoising_step =
      static_cast<int>(root.at_path("sampling.bpe_denoising_step")
                           .value_or(int64_t{b.model->config().bpe_denoising_step}));
  if (auto st =
          sampling_int("attention_window", b.model->config().rpe_horizon,
                       " (the model's rpe_horizon; 0 = the horizon)", &b.sampling.attention_window);
      !st)
    return st;
  if (auto st = sampling_int("attention_window_min_t", 999, "", &b.sampling.attention_window_min_t);
      !st)
    return st;
  if (auto st = sampling_int("attention_full_zone", 1000, "", &b.sampling.attention_full_zone); !st)
    return st;
  b.sampling.jump_guard_speed = root.at_path("sampling.jump_guard_speed").value_or(0.0);
  if (!(b.sampling.jump_guard_speed >= 0.0 && b.sampling.jump_guard_speed <= 1000.0))
    return error(Errc::kParseError,
                 toml_file + ": [sampling] jump_guard_speed must be in [0, 1000] m/s (0 = off)");
  b.sampling.jump_guard_deviation = root.at_path("sampling.jump_guard_deviation").value_or(0.0);
  if (!(b.sampling.jump_guard_deviation >= 0.0 && b.sampling.jump_guard_deviation <= 10.0))
    return error(Errc::kParseError,
                 toml_file + ": [sampling] jump_guard_deviation must be in [0, 10] m (0 = off)");
  auto decode = decode_options_from_toml(root, toml_file);
  if (!decode) return decode.status();
  b.sampling.decode = *decode;
  return Status::ok();
}

// [training]: provenance, kept as text (key -> value).
void read_training(const toml::table& root, Bundle& b) {
  auto* t = root.at_path("training").as_table();
  if (t == nullptr) return;
  for (const auto& [k, v] : *t) {
    std::ostringstream s;
    if (auto str = v.value<std::string>())
      s << *str;
    else if (auto i = v.as_integer())
      s << i->get();
    else if (auto f = v.as_floating_point())
      s << f->get();
    else if (auto bo = v.as_boolean())
      s << (bo->get() ? "true" : "false");
    else
      continue;
    b.training[std::string(k.str())] = s.str();
  }
}

}  // namespace

Result<std::shared_ptr<Bundle>> load_bundle(const std::string& dir_in, torch::Device device) {
  if (auto st = model::check_device(device); !st) return st;
  const fs::path dir(dir_in);
  if (!fs::is_directory(dir))
    return error(Errc::kNotFound, "model bundle folder not found: " + dir_in);
  const std::string toml_file = (dir / "bundle.toml").string();
  auto text = read_text(toml_file);
  if (!text) return text.status();
  toml::table root;
  try {
    root = toml::parse(*text, toml_file);
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError, toml_file + ":" + std::to_string(e.source().begin.line) + ": " +
                                        std::string(e.description()));
  }
  auto b = std::make_shared<Bundle>();
  b->dir = dir_in;
  if (auto st = read_header(root, toml_file, *b); !st) return st;
  if (auto st = read_data_files(dir, root, *b); !st) return st;
  const fs::path den = file_of(dir, root, "bundle.denoiser", "denoiser.animw");
  if (auto st = load_denoiser(den, device, *b); !st) return st;
  if (auto st = load_text_encoder(dir, root, toml_file, *b); !st) return st;
  if (auto st = read_sampling(root, toml_file, den, *b); !st) return st;
  read_training(root, *b);
  return b;
}

Status write_bundle(const std::string& dir_in, const BundleContents& c) {
  if (!c.model || !c.encoder || !c.mean || !c.std || !c.skeleton)
    return error(Errc::kInvalidArgument, "write_bundle: incomplete contents");
  const fs::path dir(dir_in);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return error(Errc::kIoError, "cannot create " + dir_in + ": " + ec.message());
  const int64_t F = static_cast<int64_t>(c.mean->size());
  if (auto st = npy::write((dir / "mean.npy.tmp").string(), {F}, *c.mean); !st) return st;
  if (auto st = rename_into(dir / "mean.npy.tmp", dir / "mean.npy"); !st) return st;
  if (auto st = npy::write((dir / "std.npy.tmp").string(), {F}, *c.std); !st) return st;
  if (auto st = rename_into(dir / "std.npy.tmp", dir / "std.npy"); !st) return st;
  if (auto st = write_text_atomic(dir / "skeleton.toml", skeleton_to_toml(*c.skeleton)); !st)
    return st;
  if (auto st = model::save_weights(*c.model, (dir / "denoiser.animw.tmp").string()); !st)
    return st;
  if (auto st = rename_into(dir / "denoiser.animw.tmp", dir / "denoiser.animw"); !st) return st;
  if (auto st = c.encoder->save_weights((dir / "text_encoder.pt.tmp").string()); !st) return st;
  if (auto st = rename_into(dir / "text_encoder.pt.tmp", dir / "text_encoder.pt"); !st) return st;
  if (auto st = write_text_atomic(dir / "vocab.txt", c.encoder->vocabulary().serialize()); !st)
    return st;

  const auto& tc = c.encoder->config();
  toml::table training;
  for (const auto& [k, v] : c.training) training.insert(k, v);
  toml::table root{
      {"bundle", toml::table{{"format", int64_t{kBundleFormat}},
                             {"name", c.name},
                             {"fps", int64_t{c.fps}},
                             {"feature_layout", c.layout_name},
                             {"feature_dim", F},
                             {"denoiser", "denoiser.animw"},
                             {"mean", "mean.npy"},
                             {"std", "std.npy"},
                             {"skeleton", "skeleton.toml"}}},
      {"model", model::to_toml((*c.model)->config())},
      {"text", toml::table{{"encoder", "learned"},
                           {"weights", "text_encoder.pt"},
                           {"vocabulary", "vocab.txt"},
                           {"embed_dim", tc.embed_dim},
                           {"hidden_dim", tc.hidden_dim},
                           {"out_dim", tc.out_dim},
                           {"layers", tc.layers},
                           {"heads", tc.heads},
                           {"max_tokens", tc.max_tokens}}},
      {"sampling",
       toml::table{{"steps", int64_t{c.sampling.steps}},
                   {"guidance", c.sampling.guidance},
                   {"eta", c.sampling.eta},
                   {"bpe_denoising_step", int64_t{c.sampling.bpe_denoising_step}},
                   {"condition_blend", int64_t{c.sampling.condition_blend}},
                   {"attention_window", int64_t{c.sampling.attention_window}},
                   {"attention_window_min_t", int64_t{c.sampling.attention_window_min_t}},
                   {"attention_full_zone", int64_t{c.sampling.attention_full_zone}},
                   {"jump_guard_speed", c.sampling.jump_guard_speed}}},
      {"training", training}};
  if (c.sampling.jump_guard_deviation > 0)
    root["sampling"].as_table()->insert("jump_guard_deviation", c.sampling.jump_guard_deviation);
  decode_options_to_toml(c.sampling.decode, *root["sampling"].as_table());
  std::ostringstream o;
  o << "# FlowMDM model bundle (see models/MODEL_CARD.md and docs/training.md)\n" << root << "\n";
  // bundle.toml last: its presence marks a complete bundle.
  return write_text_atomic(dir / "bundle.toml", o.str());
}

std::string default_bundle_dir(const std::string& source_dir) {
  if (const char* env = std::getenv("ANIM_MODEL_DIR"); env && *env) return env;
  const fs::path src = fs::path(source_dir) / "models" / "default";
  if (fs::exists(src / "bundle.toml")) return src.string();
  const fs::path installed = fs::path("/usr/local/share/flowmotion/models/default");
  if (fs::exists(installed / "bundle.toml")) return installed.string();
  return src.string();
}

}  // namespace anim::generate
