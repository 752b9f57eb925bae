#include "runtime/text/learned_encoder.hpp"

#include <algorithm>

namespace anim::text {

namespace {

// Pre-norm self-attention block over the (few) tokens of a phrase.
class TokenBlockImpl : public torch::nn::Module {
 public:
  TokenBlockImpl(int64_t d, int64_t heads)
      : n1_(register_module("norm1", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})))),
        attn_(register_module(
            "attn", torch::nn::MultiheadAttention(torch::nn::MultiheadAttentionOptions(d, heads)))),
        n2_(register_module("norm2", torch::nn::LayerNorm(torch::nn::LayerNormOptions({d})))),
        ff_(register_module("ff",
                            torch::nn::Sequential(torch::nn::Linear(d, 2 * d), torch::nn::GELU(),
                                                  torch::nn::Linear(2 * d, d)))) {}

  // x [N, L, d], pad [N, L] true = padding
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& pad) {
    auto h = n1_(x).transpose(0, 1);  // MultiheadAttention wants [L, N, d]
    auto a = std::get<0>(attn_(h, h, h, pad)).transpose(0, 1);
    x = x + a;
    return x + ff_->forward(n2_(x));
  }

 private:
  torch::nn::LayerNorm n1_;
  torch::nn::MultiheadAttention attn_;
  torch::nn::LayerNorm n2_;
  torch::nn::Sequential ff_;
};
TORCH_MODULE(TokenBlock);

}  // namespace

LearnedEncoderNetImpl::LearnedEncoderNetImpl(const LearnedEncoderConfig& cfg, int64_t vocab_size)
    : cfg_(cfg) {
  tok_ = register_module("tok", torch::nn::Embedding(vocab_size, cfg.embed_dim));
  pos_ = register_module("pos", torch::nn::Embedding(cfg.max_tokens, cfg.embed_dim));
  blocks_ = register_module("blocks", torch::nn::ModuleList());
  for (int64_t i = 0; i < cfg.layers; ++i) blocks_->push_back(TokenBlock(cfg.embed_dim, cfg.heads));
  pool_score_ = register_module("pool_score", torch::nn::Linear(cfg.embed_dim, 1));
  mlp_ = register_module(
      "mlp",
      torch::nn::Sequential(torch::nn::Linear(2 * cfg.embed_dim, cfg.hidden_dim), torch::nn::GELU(),
                            torch::nn::Linear(cfg.hidden_dim, cfg.out_dim)));
  out_norm_ =
      register_module("out_norm", torch::nn::LayerNorm(torch::nn::LayerNormOptions({cfg.out_dim})));
  torch::NoGradGuard ng;
  tok_->weight.normal_(0.0, 0.5);
  pos_->weight.normal_(0.0, 0.05);
}

torch::Tensor LearnedEncoderNetImpl::forward(const torch::Tensor& ids, const torch::Tensor& valid) {
  const int64_t L = ids.size(1);
  auto positions = torch::arange(L, ids.options().dtype(torch::kLong)).unsqueeze(0);
  auto x = tok_(ids) + pos_(positions);
  const auto pad = valid.logical_not();
  for (const auto& b : *blocks_) x = b->as<TokenBlockImpl>()->forward(x, pad);
  auto validf = valid.to(torch::kFloat).unsqueeze(-1);  // [N, L, 1]
  auto mean = (x * validf).sum(1) / validf.sum(1).clamp_min(1.0);
  auto score = pool_score_(x).masked_fill(pad.unsqueeze(-1), -1e9);
  auto attn = torch::softmax(score, 1);
  auto pooled = (attn * x).sum(1);
  return out_norm_(mlp_->forward(torch::cat({pooled, mean}, -1)));
}

LearnedTextEncoder::LearnedTextEncoder(Vocabulary vocab, const LearnedEncoderConfig& cfg)
    : vocab_(std::move(vocab)), cfg_(cfg), net_(LearnedEncoderNet(cfg_, vocab_.size())) {}

torch::Device LearnedTextEncoder::device() const { return net_->device(); }

Understanding LearnedTextEncoder::understand(const std::string& text) const {
  return text::understand(vocab_, text);
}

torch::Tensor LearnedTextEncoder::encode(const std::vector<std::string>& texts) {
  const int64_t n = static_cast<int64_t>(texts.size());
  std::vector<std::vector<int64_t>> all;
  int64_t longest = 1;
  for (const auto& t : texts) {
    auto ids = understand(t).token_ids;
    if (ids.empty()) ids.push_back(Vocabulary::kEmptyId);
    if (static_cast<int64_t>(ids.size()) > cfg_.max_tokens) ids.resize(cfg_.max_tokens);
    longest = std::max<int64_t>(longest, static_cast<int64_t>(ids.size()));
    all.push_back(std::move(ids));
  }
  auto ids = torch::zeros({n, longest}, torch::kLong);
  auto valid = torch::zeros({n, longest}, torch::kBool);
  auto ia = ids.accessor<int64_t, 2>();
  auto va = valid.accessor<bool, 2>();
  for (int64_t i = 0; i < n; ++i) {
    for (size_t j = 0; j < all[i].size(); ++j) {
      ia[i][static_cast<int64_t>(j)] = all[i][j];
      va[i][static_cast<int64_t>(j)] = true;
    }
  }
  const auto dev = device();
  if (n == 0) return torch::zeros({0, cfg_.out_dim}, torch::TensorOptions().device(dev));
  // Token ids are written on the CPU, then moved (a no-op there).
  return net_->forward(ids.to(dev), valid.to(dev));
}

Status LearnedTextEncoder::save_weights(const std::string& path) const {
  try {
    // Flat "a.b.c" names, so load can check each tensor's shape before copying.
    torch::serialize::OutputArchive ar;
    // CPU tensors on disk whatever the device, so a file written on a GPU loads anywhere.
    for (const auto& p : net_->named_parameters()) ar.write(p.key(), p.value().to(torch::kCPU));
    ar.save_to(path);
  } catch (const std::exception& e) {
    return error(Errc::kIoError, "cannot save text encoder weights to " + path + ": " + e.what());
  }
  return Status::ok();
}

Status LearnedTextEncoder::load_weights(const std::string& path) {
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(path, torch::Device(torch::kCPU));  // then copied onto the network's device
    // Module::load silently resizes tensors; check every shape first so a weights file of
    // another configuration is refused instead of producing a broken encoder.
    torch::NoGradGuard ng;
    for (auto& p : net_->named_parameters()) {
      torch::Tensor t;
      if (!ar.try_read(p.key(), t)) {
        return error(Errc::kParseError, path + ": text encoder weights lack '" + p.key() + "'");
      }
      if (t.sizes() != p.value().sizes()) {
        return error(Errc::kParseError, path + ": text encoder tensor '" + p.key() +
                                            "' has shape " + c10::str(t.sizes()) +
                                            ", config expects " + c10::str(p.value().sizes()));
      }
      p.value().copy_(t);
    }
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    return error(Errc::kParseError, "cannot load text encoder weights " + path + ": " + msg);
  }
  return Status::ok();
}

}  // namespace anim::text
