// Weights I/O: the fixtures' per-parameter .npy folder and our own single-file format
// ("ANIMW1": magic, TOML config, then named float32 tensors; see docs/model.md).
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "runtime/core/npy.hpp"
#include "runtime/model/flowmdm.hpp"

namespace anim::model {

namespace fs = std::filesystem;

namespace {

constexpr char kMagic[8] = {'A', 'N', 'I', 'M', 'W', '1', '\n', '\0'};

// Parameters and persistent buffers under their reference state-dict names.
std::vector<std::pair<std::string, torch::Tensor>> state(const FlowMDMImpl& m) {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (const auto& p : m.named_parameters(true)) out.emplace_back(p.key(), p.value());
  for (const auto& b : m.named_buffers(true)) out.emplace_back(b.key(), b.value());
  return out;
}

// Fixed tables the reference saves but we recompute per call (see docs/model.md).
bool ignorable_reference_key(const std::string& k) {
  return k == "sequence_pos_encoder.pe" || k == "embed_timestep.sequence_pos_encoder.pe" ||
         k == "t_pos_encoder.pe" || k == "seqTransEncoder.attn_layers.rotary_pos_emb.last_timestep";
}

std::string shape_str(at::IntArrayRef s) {
  std::vector<int64_t> v(s.begin(), s.end());
  return npy::shape_to_string(v);
}

template <typename T>
void put(std::ostream& o, T v) {
  o.write(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool get(std::istream& i, T& v) {
  return static_cast<bool>(i.read(reinterpret_cast<char*>(&v), sizeof(T)));
}

struct FileContents {
  FlowMDMConfig cfg;
  std::vector<std::pair<std::string, torch::Tensor>> tensors;
};

Result<FileContents> read_file(const std::string& path, bool config_only) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return error(Errc::kNotFound, path + ": cannot open weights file");
  char magic[8];
  if (!in.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0)
    return error(Errc::kParseError, path + ": not an ANIMW1 weights file (bad magic)");
  uint32_t cfg_len = 0;
  if (!get(in, cfg_len) || cfg_len > (1u << 20))
    return error(Errc::kParseError, path + ": truncated or corrupt config header");
  std::string cfg_text(cfg_len, '\0');
  if (!in.read(cfg_text.data(), cfg_len))
    return error(Errc::kParseError, path + ": truncated config");
  FileContents fc;
  try {
    auto tbl = toml::parse(cfg_text, path + " (embedded config)");
    auto c = config_from_toml(tbl, path + " (embedded config)");
    if (!c) return c.status();
    fc.cfg = *c;
  } catch (const toml::parse_error& e) {
    return error(Errc::kParseError, path + ": embedded config: " + std::string(e.description()));
  }
  if (config_only) return fc;
  uint32_t n = 0;
  if (!get(in, n) || n > 100000) return error(Errc::kParseError, path + ": bad tensor count");
  for (uint32_t i = 0; i < n; ++i) {
    uint32_t name_len = 0, ndim = 0;
    if (!get(in, name_len) || name_len > 4096)
      return error(Errc::kParseError, path + ": corrupt tensor name #" + std::to_string(i));
    std::string name(name_len, '\0');
    if (!in.read(name.data(), name_len) || !get(in, ndim) || ndim > 8)
      return error(Errc::kParseError, path + ": corrupt tensor header #" + std::to_string(i));
    std::vector<int64_t> shape(ndim);
    int64_t numel = 1;
    for (auto& s : shape) {
      if (!get(in, s) || s < 0 || s > (int64_t{1} << 31))
        return error(Errc::kParseError, path + ": corrupt shape of '" + name + "'");
      numel *= s;
    }
    if (numel > (int64_t{1} << 31)) return error(Errc::kParseError, path + ": tensor too large");
    auto t = torch::empty(shape, torch::kFloat);
    if (!in.read(reinterpret_cast<char*>(t.data_ptr<float>()), numel * 4))
      return error(Errc::kParseError, path + ": truncated data of '" + name + "'");
    fc.tensors.emplace_back(name, t);
  }
  return fc;
}

Status assign(FlowMDMImpl& m, const std::map<std::string, torch::Tensor>& src,
              const std::string& where, const std::set<std::string>& unexpected_in) {
  std::vector<std::string> missing, mismatched;
  std::set<std::string> unexpected = unexpected_in;
  auto dst = state(m);
  std::set<std::string> names;
  for (auto& [name, _] : dst) names.insert(name);
  for (auto& [name, _] : src)
    if (!names.count(name) && !ignorable_reference_key(name)) unexpected.insert(name);
  for (auto& [name, t] : dst) {
    auto it = src.find(name);
    if (it == src.end()) {
      missing.push_back(name);
    } else if (it->second.sizes() != t.sizes()) {
      mismatched.push_back(name + " expected " + shape_str(t.sizes()) + " got " +
                           shape_str(it->second.sizes()));
    }
  }
  if (!missing.empty() || !unexpected.empty() || !mismatched.empty()) {
    std::ostringstream os;
    os << where << ": weights do not match the model:";
    for (auto& s : missing) os << "\n  missing: " << s;
    for (auto& s : unexpected) os << "\n  unexpected: " << s;
    for (auto& s : mismatched) os << "\n  shape mismatch: " << s;
    return error(Errc::kInvalidArgument, os.str());
  }
  torch::NoGradGuard ng;
  for (auto& [name, t] : dst) t.copy_(src.at(name));
  return Status::ok();
}

}  // namespace

Status load_reference_npy_params(FlowMDM& m, const std::string& params_dir) {
  std::error_code ec;
  if (!fs::is_directory(params_dir, ec))
    return error(Errc::kNotFound, params_dir + ": parameter folder not found");
  std::map<std::string, torch::Tensor> src;
  for (const auto& e : fs::directory_iterator(params_dir, ec)) {
    if (e.path().extension() != ".npy") continue;
    const std::string name = e.path().stem().string();
    auto a = npy::read(e.path().string());
    if (!a) return a.status();
    auto v = a->to_float();
    auto t = torch::from_blob(v.data(), a->shape, torch::kFloat).clone();
    src.emplace(name, t);
  }
  if (ec) return error(Errc::kIoError, params_dir + ": " + ec.message());
  return assign(*m, src, params_dir, {});
}

Status save_weights(const FlowMDM& m, const std::string& path) {
  std::ostringstream cfg;
  cfg << to_toml(m->config());
  const std::string cfg_text = cfg.str();
  const std::string tmp = path + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary | std::ios::trunc);
    if (!o) return error(Errc::kIoError, tmp + ": cannot write");
    o.write(kMagic, 8);
    put(o, static_cast<uint32_t>(cfg_text.size()));
    o.write(cfg_text.data(), static_cast<std::streamsize>(cfg_text.size()));
    auto st = state(*m);
    put(o, static_cast<uint32_t>(st.size()));
    for (auto& [name, t] : st) {
      // CPU tensors on disk whatever the device: a file written on a GPU loads anywhere.
      auto c = t.detach().to(torch::kCPU, torch::kFloat).contiguous();
      put(o, static_cast<uint32_t>(name.size()));
      o.write(name.data(), static_cast<std::streamsize>(name.size()));
      put(o, static_cast<uint32_t>(c.dim()));
      for (auto s : c.sizes()) put(o, static_cast<int64_t>(s));
      o.write(reinterpret_cast<const char*>(c.data_ptr<float>()), c.numel() * 4);
    }
    o.close();  // the last buffer is written here, and a full disk shows only here
    if (!o) return error(Errc::kIoError, tmp + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return error(Errc::kIoError, path + ": rename failed: " + ec.message());
  return Status::ok();
}

Result<FlowMDMConfig> read_weights_config(const std::string& path) {
  auto fc = read_file(path, true);
  if (!fc) return fc.status();
  return fc->cfg;
}

Status load_weights(FlowMDM& m, const std::string& path) {
  auto fc = read_file(path, false);
  if (!fc) return fc.status();
  const auto& a = fc->cfg;
  const auto& b = m->config();
  // Only the architecture must agree; dropouts and the BPE step are run-time choices.
  const bool same = a.input_feats == b.input_feats && a.latent_dim == b.latent_dim &&
                    a.num_layers == b.num_layers && a.heads == b.heads &&
                    a.dim_head == b.dim_head && a.ff_inner() == b.ff_inner() &&
                    a.clip_dim == b.clip_dim && a.rotary_dim == b.rotary_dim &&
                    a.rpe_horizon == b.rpe_horizon;
  if (!same) {
    std::ostringstream os;
    os << path << ": model architecture in file differs from the model's:\n"
       << to_toml(a) << "\nvs\n"
       << to_toml(b);
    return error(Errc::kInvalidArgument, os.str());
  }
  std::map<std::string, torch::Tensor> src;
  for (auto& [n, t] : fc->tensors) src[n] = t;
  return assign(*m, src, path, {});
}

Result<FlowMDM> load_model(const std::string& path, torch::Device device) {
  auto cfg = read_weights_config(path);
  if (!cfg) return cfg.status();
  FlowMDM m(*cfg);
  if (Status s = load_weights(m, path); !s) return s;
  m->to(device);
  m->eval();
  return m;
}

}  // namespace anim::model
