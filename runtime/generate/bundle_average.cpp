#include "runtime/generate/bundle_average.hpp"

#include <torch/torch.h>

#include <sstream>

#include "runtime/generate/bundle.hpp"

namespace anim::generate {
namespace {

std::string model_config_text(const Bundle& b) {
  std::ostringstream s;
  s << model::to_toml(b.model->config());
  return s.str();
}

std::string encoder_config_text(const Bundle& b) {
  const auto& c = b.encoder->config();
  std::ostringstream s;
  s << c.embed_dim << ' ' << c.hidden_dim << ' ' << c.out_dim << ' ' << c.layers << ' ' << c.heads
    << ' ' << c.max_tokens;
  return s.str();
}

// Sums `src` into `acc` by parameter name; the names and shapes must match (checked).
Status add_weights(torch::nn::Module& acc, const torch::nn::Module& src, const std::string& what,
                   const std::string& src_dir) {
  auto a = acc.named_parameters(true);
  auto s = src.named_parameters(true);
  auto ab = acc.named_buffers(true);
  auto sb = src.named_buffers(true);
  if (a.size() != s.size() || ab.size() != sb.size()) {
    return error(Errc::kInvalidArgument, src_dir + ": " + what + " has a different layout");
  }
  auto add = [&](torch::Tensor& to, const torch::Tensor& from, const std::string& name) -> Status {
    if (!from.defined() || to.sizes() != from.sizes()) {
      return error(Errc::kInvalidArgument,
                   src_dir + ": " + what + " tensor '" + name + "' differs in shape");
    }
    if (to.is_floating_point()) {
      to.add_(from);
    } else if (!torch::equal(to, from)) {
      return error(Errc::kInvalidArgument,
                   src_dir + ": " + what + " integer tensor '" + name + "' differs");
    }
    return Status::ok();
  };
  // Parameters and buffers are matched by name the same way.
  for (const auto& [to_dict, from_dict] : {std::pair{&a, &s}, std::pair{&ab, &sb}}) {
    for (auto& p : *to_dict) {
      const torch::Tensor* f = from_dict->find(p.key());
      if (!f) return error(Errc::kInvalidArgument, src_dir + ": no " + what + " '" + p.key() + "'");
      if (auto st = add(p.value(), *f, p.key()); !st) return st;
    }
  }
  return Status::ok();
}

void divide(torch::nn::Module& m, double n) {
  for (auto& p : m.named_parameters(true)) p.value().div_(n);
  for (auto& p : m.named_buffers(true)) {
    if (p.value().is_floating_point()) p.value().div_(n);
  }
}

}  // namespace

Status average_bundles(const std::vector<std::string>& dirs, const std::string& out_dir) {
  if (dirs.size() < 2) {
    return error(Errc::kInvalidArgument,
                 "averaging needs at least two bundles, got " + std::to_string(dirs.size()));
  }
  std::vector<std::shared_ptr<Bundle>> in;
  for (const auto& d : dirs) {
    auto b = load_bundle(d);
    if (!b) return b.status();
    in.push_back(*b);
  }
  Bundle& first = *in.front();
  torch::NoGradGuard ng;
  std::string steps;
  for (size_t i = 0; i < in.size(); ++i) {
    const Bundle& b = *in[i];
    auto it = b.training.find("steps");
    steps += (i ? "," : "") + (it == b.training.end() ? std::string("?") : it->second);
    if (i == 0) continue;
    const std::string& d = dirs[i];
    if (model_config_text(b) != model_config_text(first)) {
      return error(Errc::kInvalidArgument, d + ": model configuration differs from " + dirs[0]);
    }
    if (encoder_config_text(b) != encoder_config_text(first) ||
        b.encoder->vocabulary().serialize() != first.encoder->vocabulary().serialize()) {
      return error(Errc::kInvalidArgument,
                   d + ": text encoder or vocabulary differs from " + dirs[0]);
    }
    if (b.layout_name != first.layout_name || b.fps != first.fps || b.mean != first.mean ||
        b.std != first.std) {
      return error(Errc::kInvalidArgument,
                   d + ": feature layout, fps or normalisation differs from " + dirs[0]);
    }
    if (auto st = add_weights(*first.model, *b.model, "denoiser", d); !st) return st;
    if (auto st = add_weights(*first.encoder->net(), *b.encoder->net(), "text encoder", d); !st) {
      return st;
    }
  }
  const double n = static_cast<double>(in.size());
  divide(*first.model, n);
  divide(*first.encoder->net(), n);

  BundleContents c;
  c.name = first.name;
  c.fps = first.fps;
  c.layout_name = first.layout_name;
  c.skeleton = &first.skeleton;
  c.mean = &first.mean;
  c.std = &first.std;
  c.model = &first.model;
  c.encoder = first.encoder.get();
  c.sampling = first.sampling;
  c.training = first.training;
  std::string from;
  for (size_t i = 0; i < dirs.size(); ++i) from += (i ? "," : "") + dirs[i];
  c.training["averaged_from"] = from;
  c.training["averaged_steps"] = steps;
  return write_bundle(out_dir, c);
}

}  // namespace anim::generate
