#include "runtime/generate/generator.hpp"

#include <chrono>
#include <cmath>
#include <cstdlib>

namespace anim::generate {

Result<SegmentRequest> parse_segment_arg(const std::string& arg, int fps) {
  const auto colon = arg.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == arg.size())
    return error(Errc::kInvalidArgument,
                 "segment '" + arg + "': expected TEXT:SECONDS, e.g. \"walk:4\"");
  const std::string secs = arg.substr(colon + 1);
  char* end = nullptr;
  const double s = std::strtod(secs.c_str(), &end);
  if (end == secs.c_str() || *end != '\0' || !std::isfinite(s) || s <= 0 || s > 600)
    return error(Errc::kInvalidArgument,
                 "segment '" + arg + "': seconds '" + secs + "' must be a number in (0, 600]");
  SegmentRequest r;
  r.text = arg.substr(0, colon);
  r.frames = static_cast<int64_t>(std::llround(s * fps));
  if (r.frames < 2)
    return error(Errc::kInvalidArgument, "segment '" + arg + "': shorter than 2 frames");
  return r;
}

diffusion::SampleOptions Generator::default_options() const {
  diffusion::SampleOptions o;
  o.steps = bundle_->sampling.steps;
  o.guidance = bundle_->sampling.guidance;
  o.eta = bundle_->sampling.eta;
  o.bpe_denoising_step = bundle_->sampling.bpe_denoising_step;
  o.attention_window = bundle_->sampling.attention_window;
  o.attention_window_min_t = bundle_->sampling.attention_window_min_t;
  o.attention_full_zone = bundle_->sampling.attention_full_zone;
  o.pe_mode = diffusion::PeMode::kBpe;
  return o;
}

Result<std::vector<float>> joints_from_normalised(const Bundle& b, const float* feats,
                                                  int64_t frames) {
  const int64_t F = b.feature_dim();
  std::vector<float> raw(feats, feats + frames * F);
  skeleton::denormalize(raw, b.mean, b.std);
  return skeleton::decode_positions(b.layout, raw.data(), frames, b.sampling.decode);
}

Result<Composition> Generator::compose(const std::vector<SegmentRequest>& segments,
                                       const diffusion::SampleOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  if (segments.empty()) return error(Errc::kInvalidArgument, "no segments to generate");
  Composition out;
  std::vector<int64_t> lengths;
  std::vector<std::string> texts;
  int64_t total = 0;
  for (size_t i = 0; i < segments.size(); ++i) {
    const auto& s = segments[i];
    auto u = bundle_->encoder->understand(s.text);
    if (!u.accepted)
      return error(Errc::kInvalidArgument, "segment " + std::to_string(i + 1) + ": " + u.error);
    if (s.frames < 2 || s.frames > 100000)
      return error(Errc::kInvalidArgument,
                   "segment " + std::to_string(i + 1) + ": frames must be in [2, 100000]");
    out.understood.push_back(std::move(u));
    out.segment_starts.push_back(total);
    lengths.push_back(s.frames);
    texts.push_back(s.text);
    total += s.frames;
  }
  out.segment_starts.push_back(total);
  const int64_t F = bundle_->feature_dim();
  torch::Tensor x0;
  try {
    torch::NoGradGuard ng;
    auto emb = bundle_->encoder->encode(texts);
    auto cond = model::make_composition_conditions(lengths, emb);
    model::blend_segment_boundaries(cond, lengths, condition_blend_);
    auto r = diffusion::sample(bundle_->model, cond, total, F, options);
    if (!r) return r.status();
    x0 = r->contiguous().to(torch::kFloat);
  } catch (const std::exception& e) {
    std::string msg = e.what();
    if (auto nl = msg.find('\n'); nl != std::string::npos) msg.resize(nl);
    return error(Errc::kInternal, "generation failed: " + msg);
  }
  if (!torch::isfinite(x0).all().item<bool>())
    return error(Errc::kInternal, "model produced non-finite values");
  out.frames = total;
  out.feature_dim = F;
  out.features.assign(x0.data_ptr<float>(), x0.data_ptr<float>() + total * F);
  skeleton::denormalize(out.features, bundle_->mean, bundle_->std);
  JumpGuardOptions jg;
  jg.max_joint_speed = jump_guard_speed_;
  jg.max_joint_deviation = jump_guard_deviation_;
  jg.fps = bundle_->fps;
  jg.decode = bundle_->sampling.decode;
  auto guard = smooth_jumps(bundle_->layout, out.features, total, 0, jg, out.joints);
  if (!guard) return error(guard.status().code(), "joint recovery: " + guard.message());
  out.jump_guard = *guard;
  // The normalised copy follows the guard, so both describe the same motion; untouched, it is
  // the model's output bit for bit (a round trip through denormalise would round).
  if (!guard->changed()) {
    out.features_normalised.assign(x0.data_ptr<float>(), x0.data_ptr<float>() + total * F);
  } else {
    out.features_normalised = out.features;
    skeleton::normalize(out.features_normalised, bundle_->mean, bundle_->std);
  }
  out.num_joints = bundle_->layout.num_joints;
  out.seconds_taken = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace anim::generate
