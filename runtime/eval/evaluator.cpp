#include "runtime/eval/evaluator.hpp"

#include <torch/torch.h>

#include <chrono>
#include <filesystem>
#include <ostream>
#include <random>

#include "runtime/core/npy.hpp"
#include "runtime/data/dataset.hpp"
#include "runtime/eval/json_io.hpp"

namespace anim::eval {

namespace {

// Two strided convolutions cut the frame rate by 4 (local motion patterns), a bidirectional GRU
// summarises the whole sequence; its final states give the embedding.
struct NetImpl : torch::nn::Module {
  torch::nn::Conv1d c1{nullptr}, c2{nullptr};
  torch::nn::GRU gru{nullptr};
  torch::nn::Linear emb{nullptr}, head_c{nullptr}, head_s{nullptr};

  NetImpl(const EvaluatorConfig& c) {
    c1 = register_module(
        "c1",
        torch::nn::Conv1d(
            torch::nn::Conv1dOptions(c.feature_dim, c.conv_channels, 4).stride(2).padding(1)));
    c2 = register_module(
        "c2",
        torch::nn::Conv1d(
            torch::nn::Conv1dOptions(c.conv_channels, c.conv_channels, 4).stride(2).padding(1)));
    gru = register_module("gru", torch::nn::GRU(torch::nn::GRUOptions(c.conv_channels, c.gru_hidden)
                                                    .batch_first(true)
                                                    .bidirectional(true)));
    emb = register_module("emb", torch::nn::Linear(2 * c.gru_hidden, c.embed_dim));
    head_c = register_module(
        "head_c", torch::nn::Linear(c.embed_dim, static_cast<int64_t>(c.contents.size())));
    head_s = register_module("head_s",
                             torch::nn::Linear(c.embed_dim, static_cast<int64_t>(c.styles.size())));
  }
  // x [B, T, F] -> embedding [B, E]
  torch::Tensor embed(const torch::Tensor& x) {
    auto h = torch::leaky_relu(c1->forward(x.transpose(1, 2)), 0.2);
    h = torch::leaky_relu(c2->forward(h), 0.2).transpose(1, 2);
    auto out = gru->forward(h);
    auto hn = std::get<1>(out);  // [2, B, H]
    auto cat = torch::cat({hn[0], hn[1]}, -1);
    return emb->forward(cat);
  }
};
TORCH_MODULE(Net);

}  // namespace

struct Evaluator::Impl {
  EvaluatorConfig cfg;
  Net net{nullptr};
};

Evaluator::Evaluator() : impl_(std::make_unique<Impl>()) {}
Evaluator::~Evaluator() = default;
Evaluator::Evaluator(Evaluator&&) noexcept = default;
Evaluator& Evaluator::operator=(Evaluator&&) noexcept = default;
const EvaluatorConfig& Evaluator::config() const { return impl_->cfg; }

int Evaluator::content_index(const std::string& name) const {
  for (size_t i = 0; i < impl_->cfg.contents.size(); ++i) {
    if (impl_->cfg.contents[i] == name) return static_cast<int>(i);
  }
  return -1;
}
int Evaluator::style_index(const std::string& name) const {
  for (size_t i = 0; i < impl_->cfg.styles.size(); ++i) {
    if (impl_->cfg.styles[i] == name) return static_cast<int>(i);
  }
  return -1;
}

namespace {
Json config_json(const EvaluatorConfig& c) {
  auto v = Json::object();
  v["format"] = "anim-evaluator-v1";
  v["feature_dim"] = c.feature_dim;
  v["conv_channels"] = c.conv_channels;
  v["gru_hidden"] = c.gru_hidden;
  v["embed_dim"] = c.embed_dim;
  v["dataset_layout"] = c.dataset_layout;
  auto a = Json::array();
  for (const auto& s : c.contents) a.push_back(s);
  v["contents"] = a;
  auto b = Json::array();
  for (const auto& s : c.styles) b.push_back(s);
  v["styles"] = b;
  return v;
}
Result<int> get_int(const Json& v, const std::string& key, const std::string& src) {
  const auto* x = find(v, key);
  if (!x || !x->is_number() || x->get<double>() < 1 || x->get<double>() > 100000) {
    return error(Errc::kParseError, src + ": key '" + key + "' missing or not a positive integer");
  }
  return static_cast<int>(x->get<double>());
}
Result<std::vector<std::string>> get_strings(const Json& v, const std::string& key,
                                             const std::string& src) {
  const auto* x = find(v, key);
  if (!x || !x->is_array() || x->size() == 0)
    return error(Errc::kParseError, src + ": key '" + key + "' missing or empty");
  std::vector<std::string> out;
  for (const auto& s : *x) {
    if (!s.is_string()) return error(Errc::kParseError, src + ": '" + key + "' must hold strings");
    out.push_back(s.get<std::string>());
  }
  return out;
}
}  // namespace

Status Evaluator::save(const std::string& dir) const {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (auto st = write_json_file(dir + "/evaluator.json", config_json(impl_->cfg)); !st) return st;
  const std::vector<int64_t> shp{static_cast<int64_t>(impl_->cfg.mean.size())};
  if (auto st = npy::write(dir + "/mean.npy", shp, impl_->cfg.mean); !st) return st;
  if (auto st = npy::write(dir + "/std.npy", shp, impl_->cfg.std); !st) return st;
  try {
    torch::serialize::OutputArchive ar;
    impl_->net->save(ar);
    ar.save_to(dir + "/evaluator.pt");
  } catch (const std::exception& e) {
    return error(Errc::kIoError, dir + "/evaluator.pt: " + e.what());
  }
  return Status::ok();
}

Result<Evaluator> Evaluator::load(const std::string& dir) {
  const std::string cfg_path = dir + "/evaluator.json";
  auto v = read_json_file(cfg_path);
  if (!v) return v.status();
  const auto* fmt = find(*v, "format");
  if (!fmt || !fmt->is_string() || fmt->get<std::string>() != "anim-evaluator-v1") {
    return error(Errc::kParseError, cfg_path + ": format must be \"anim-evaluator-v1\"");
  }
  EvaluatorConfig c;
  for (auto [key, dst] :
       {std::pair{"feature_dim", &c.feature_dim}, std::pair{"conv_channels", &c.conv_channels},
        std::pair{"gru_hidden", &c.gru_hidden}, std::pair{"embed_dim", &c.embed_dim}}) {
    auto x = get_int(*v, key, cfg_path);
    if (!x) return x.status();
    *dst = *x;
  }
  auto cs = get_strings(*v, "contents", cfg_path);
  if (!cs) return cs.status();
  auto ss = get_strings(*v, "styles", cfg_path);
  if (!ss) return ss.status();
  c.contents = *cs;
  c.styles = *ss;
  if (const auto* l = find(*v, "dataset_layout"); l && l->is_string())
    c.dataset_layout = l->get<std::string>();
  for (auto [name, dst] : {std::pair{"mean.npy", &c.mean}, std::pair{"std.npy", &c.std}}) {
    auto a = npy::read(dir + "/" + name);
    if (!a) return a.status();
    if (a->numel() != c.feature_dim) {
      return error(Errc::kParseError,
                   dir + "/" + name + ": expected " + std::to_string(c.feature_dim) + " values");
    }
    *dst = a->to_float();
  }
  Evaluator ev;
  ev.impl_->cfg = c;
  try {
    ev.impl_->net = Net(c);
    torch::serialize::InputArchive ar;
    ar.load_from(dir + "/evaluator.pt");
    ev.impl_->net->load(ar);
    ev.impl_->net->eval();
  } catch (const std::exception& e) {
    return error(Errc::kParseError, dir + "/evaluator.pt: cannot load weights for the config in " +
                                        cfg_path + ": " + std::string(e.what()).substr(0, 300));
  }
  return ev;
}

Result<std::vector<Recognition>> Evaluator::run(const std::vector<FeatureView>& motions) const {
  std::vector<Recognition> out;
  out.reserve(motions.size());
  const int64_t F = impl_->cfg.feature_dim;
  try {
    torch::NoGradGuard ng;
    for (size_t i = 0; i < motions.size(); ++i) {
      const auto& m = motions[i];
      if (m.data == nullptr || m.frames < 8) {
        return error(Errc::kInvalidArgument, "evaluator: motion " + std::to_string(i) + " has " +
                                                 std::to_string(m.frames) + " frames (need >= 8)");
      }
      auto x = torch::from_blob(const_cast<float*>(m.data), {1, m.frames, F}, torch::kFloat32);
      auto e = impl_->net->embed(x);
      auto lc = impl_->net->head_c->forward(e);
      auto ls = impl_->net->head_s->forward(e);
      Recognition r;
      auto ec = e.contiguous();
      r.embedding.assign(ec.data_ptr<float>(), ec.data_ptr<float>() + ec.numel());
      r.content = static_cast<int>(lc.argmax(-1).item<int64_t>());
      r.style = static_cast<int>(ls.argmax(-1).item<int64_t>());
      out.push_back(std::move(r));
    }
  } catch (const std::exception& e) {
    return error(Errc::kInternal,
                 std::string("evaluator: ") + std::string(e.what()).substr(0, 300));
  }
  return out;
}

std::vector<float> Evaluator::normalise(const float* raw, int64_t frames) const {
  const auto& c = impl_->cfg;
  const size_t F = c.mean.size();
  std::vector<float> out(raw, raw + frames * static_cast<int64_t>(F));
  for (size_t i = 0; i < out.size(); ++i) out[i] = (out[i] - c.mean[i % F]) / c.std[i % F];
  return out;
}

struct EvaluatorTrainer {
  static Evaluator make(const EvaluatorConfig& c) {
    Evaluator ev;
    ev.impl_->cfg = c;
    ev.impl_->net = Net(c);
    return ev;
  }
  static Net& net(Evaluator& ev) { return ev.impl_->net; }
};

Result<EvaluatorReport> evaluate_on_split(const Evaluator& ev, const data::MotionDataset& ds,
                                          const std::string& split) {
  EvaluatorReport r;
  const auto idx = ds.clips_in_split(split);
  if (idx.empty()) return error(Errc::kNotFound, "evaluator: split '" + split + "' is empty");
  if (ds.feature_dim() != ev.config().feature_dim) {
    return error(Errc::kInvalidArgument,
                 "evaluator: dataset features are " + std::to_string(ds.feature_dim()) +
                     "-D, evaluator expects " + std::to_string(ev.config().feature_dim));
  }
  std::mt19937_64 rng(7);
  std::vector<FeatureView> whole, crops;
  std::vector<int> yc, ys;
  for (size_t i : idx) {
    const auto& c = ds.clips()[i];
    if (c.length < 30) continue;
    whole.push_back({ds.features(i), c.length});
    const int64_t start = std::uniform_int_distribution<int64_t>(0, c.length - 30)(rng);
    crops.push_back({ds.features(i) + start * ds.feature_dim(), 30});
    yc.push_back(ev.content_index(c.content));
    ys.push_back(ev.style_index(c.style));
  }
  auto a = ev.run(whole);
  if (!a) return a.status();
  auto b = ev.run(crops);
  if (!b) return b.status();
  for (size_t k = 0; k < yc.size(); ++k) {
    r.content_acc_test += (*a)[k].content == yc[k];
    r.style_acc_test += (*a)[k].style == ys[k];
    r.content_acc_test_crop30 += (*b)[k].content == yc[k];
    r.style_acc_test_crop30 += (*b)[k].style == ys[k];
  }
  const double n = std::max<double>(1.0, static_cast<double>(yc.size()));
  r.content_acc_test /= n;
  r.style_acc_test /= n;
  r.content_acc_test_crop30 /= n;
  r.style_acc_test_crop30 /= n;
  r.test_clips = static_cast<int64_t>(yc.size());
  r.chance_content = 1.0 / static_cast<double>(ev.config().contents.size());
  r.chance_style = 1.0 / static_cast<double>(ev.config().styles.size());
  return r;
}

Result<EvaluatorReport> train_evaluator(const data::MotionDataset& ds,
                                        const TrainEvaluatorOptions& opt,
                                        const std::string& out_dir, std::ostream& log) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto train = ds.clips_in_split("train");
  if (train.empty())
    return error(Errc::kNotFound, "train-evaluator: the dataset has no train clips");
  EvaluatorConfig c;
  c.feature_dim = static_cast<int>(ds.feature_dim());
  c.dataset_layout = ds.layout().name;
  c.mean = ds.mean();
  c.std = ds.std();
  // Classes = every label of the dataset (sorted), so held-out combos of seen labels are scorable.
  for (const auto& clip : ds.clips()) {
    if (std::find(c.contents.begin(), c.contents.end(), clip.content) == c.contents.end())
      c.contents.push_back(clip.content);
    if (std::find(c.styles.begin(), c.styles.end(), clip.style) == c.styles.end())
      c.styles.push_back(clip.style);
  }
  std::sort(c.contents.begin(), c.contents.end());
  std::sort(c.styles.begin(), c.styles.end());
  torch::manual_seed(static_cast<uint64_t>(opt.seed));
  torch::set_num_threads(std::max(1, opt.threads));
  Evaluator ev = EvaluatorTrainer::make(c);
  Net& net = EvaluatorTrainer::net(ev);
  net->train();
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(opt.lr));
  std::mt19937_64 rng(opt.seed);
  const int64_t F = c.feature_dim;
  int64_t longest = 0;
  for (size_t i : train) longest = std::max(longest, ds.clips()[i].length);
  const int max_len = static_cast<int>(std::min<int64_t>(opt.max_len, longest));
  if (max_len < opt.min_len)
    return error(Errc::kInvalidArgument, "train-evaluator: train clips are too short");
  try {
    std::vector<float> buf;
    for (int step = 0; step < opt.steps; ++step) {
      const int L = std::uniform_int_distribution<int>(opt.min_len, max_len)(rng);
      std::vector<size_t> pool;
      for (size_t i : train) {
        if (ds.clips()[i].length >= L) pool.push_back(i);
      }
      if (pool.empty()) continue;
      buf.assign(static_cast<size_t>(opt.batch * L * F), 0.f);
      std::vector<int64_t> yc(static_cast<size_t>(opt.batch)), ys(static_cast<size_t>(opt.batch));
      for (int b = 0; b < opt.batch; ++b) {
        const size_t ci = pool[std::uniform_int_distribution<size_t>(0, pool.size() - 1)(rng)];
        const auto& clip = ds.clips()[ci];
        const int64_t s = std::uniform_int_distribution<int64_t>(0, clip.length - L)(rng);
        std::copy_n(ds.features(ci) + s * F, L * F, buf.begin() + static_cast<int64_t>(b) * L * F);
        yc[static_cast<size_t>(b)] = ev.content_index(clip.content);
        ys[static_cast<size_t>(b)] = ev.style_index(clip.style);
      }
      auto x = torch::from_blob(buf.data(), {opt.batch, L, F}, torch::kFloat32);
      // Small feature noise: the evaluator must not key on exact real-data values.
      x = x + 0.05 * torch::randn_like(x);
      auto e = net->embed(x);
      auto loss = torch::cross_entropy_loss(net->head_c->forward(e), torch::tensor(yc)) +
                  torch::cross_entropy_loss(net->head_s->forward(e), torch::tensor(ys));
      adam.zero_grad();
      loss.backward();
      torch::nn::utils::clip_grad_norm_(net->parameters(), 1.0);
      adam.step();
      if (step % 100 == 0 || step + 1 == opt.steps) {
        log << "train-evaluator: step " << step << " len " << L << " loss " << loss.item<float>()
            << std::endl;
      }
    }
  } catch (const std::exception& e) {
    return error(Errc::kInternal,
                 std::string("train-evaluator: ") + std::string(e.what()).substr(0, 300));
  }
  net->eval();
  if (auto st = ev.save(out_dir); !st) return st;
  auto rep = evaluate_on_split(ev, ds, "test");
  if (!rep) return rep;
  auto tr = evaluate_on_split(ev, ds, "train");
  if (tr) {
    rep->content_acc_train = tr->content_acc_test;
    rep->style_acc_train = tr->style_acc_test;
    rep->train_clips = tr->test_clips;
  }
  rep->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace anim::eval
