// The FlowMDM bundle behind the WindowGenerator interface. All LibTorch work of the daemon
// happens here, on the generator thread.
#include "runtime/engine/model_generator.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <sstream>
#include <unordered_map>

#include "runtime/diffusion/sampler.hpp"
#include "runtime/generate/bundle.hpp"
#include "runtime/generate/jump_guard.hpp"
#include "runtime/model/device.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/stream/align.hpp"

namespace anim::engine {
namespace {

constexpr int64_t kMaxApePosition = 250;  // ~8 s at 30 fps

// Thrown from the sampler's progress hook to abandon a cancelled window; caught in generate().
struct Cancelled {};

class ModelGenerator final : public stream::WindowGenerator {
 public:
  ModelGenerator(std::shared_ptr<generate::Bundle> b, const ModelParams& p,
                 skeleton::DecodeOptions decode)
      : b_(std::move(b)), p_(p), decode_(decode) {
    const auto& sk = b_->layout.skeleton;
    skel_.joint_names = sk.names;
    skel_.parents = sk.parents;
    skel_.hip_left = b_->layout.hip_left;
    skel_.hip_right = b_->layout.hip_right;
    skel_.shoulder_left = b_->layout.shoulder_left;
    skel_.shoulder_right = b_->layout.shoulder_right;
    std::ostringstream d;
    d << "FlowMDM bundle " << b_->dir << " (" << b_->name << ", layout " << b_->layout_name
      << ", F=" << b_->feature_dim() << ")";
    describe_ = d.str();
  }
  int feature_dim() const override { return static_cast<int>(b_->feature_dim()); }
  double fps() const override { return b_->fps; }
  const stream::SkeletonInfo& skeleton() const override { return skel_; }
  std::string describe() const override { return describe_; }
  bool is_fake() const override { return false; }
  int max_steps() const override { return b_->model->config().diffusion_steps; }
  std::vector<std::string> known_actions() const override {
    return b_->encoder->vocabulary().action_words();
  }

  // understand() only reads the vocabulary (no torch), so it is safe next to generate().
  Result<stream::Understanding> understand(const std::string& text) override {
    const text::Understanding u = b_->encoder->understand(text);
    if (!u.accepted) {
      std::ostringstream m;
      m << (u.error.empty() ? "no known action" : u.error);
      if (u.error.find("known") == std::string::npos) {
        m << "; known actions:";
        for (const auto& a : known_actions()) m << ' ' << a;
      }
      return error(Errc::kInvalidArgument, m.str());
    }
    stream::Understanding o;
    o.action = u.action_label.empty() ? u.action : u.action_label;
    o.known_words = u.known_words;
    o.unknown_words = u.unknown_words;
    return o;
  }

  Status generate(const stream::WindowRequest& req, stream::WindowResult& out) override {
    out.jump_guard = {};
    try {
      std::call_once(threads_once_, [this] { at::set_num_threads(std::max(1, p_.torch_threads)); });
      c10::InferenceMode guard;
      const int64_t T = req.total_frames, F = b_->feature_dim(), C = req.context_frames;
      const int64_t S = static_cast<int64_t>(req.segments.size());
      std::vector<std::string> texts;
      std::vector<int64_t> lengths;
      for (const auto& s : req.segments) {
        texts.push_back(s.text);
        lengths.push_back(s.length);
      }
      torch::Tensor emb = embeddings(texts);  // [S, clip]
      model::Conditions c = model::make_composition_conditions(lengths, emb);
      model::blend_segment_boundaries(c, lengths, b_->sampling.condition_blend);
      // The first segment usually began before the window: its APE positions continue, capped
      // so a long-running segment stays within the lengths the model was trained on.
      if (S > 0 && req.segments[0].offset > 0 && c.pos_pe_abs.defined()) {
        const int64_t len = req.segments[0].length;
        const int64_t off =
            std::min<int64_t>(req.segments[0].offset, std::max<int64_t>(0, kMaxApePosition - len));
        c.pos_pe_abs.narrow(1, 0, len).add_(static_cast<double>(off));
      }
      diffusion::SampleOptions o;
      o.steps = req.steps;
      o.guidance = req.guidance >= 0 ? req.guidance : p_.guidance;
      o.eta = p_.eta >= 0 ? p_.eta : b_->sampling.eta;
      o.pe_mode =
          req.pe_mode == stream::PeMode::kBpe ? diffusion::PeMode::kBpe : diffusion::PeMode::kRpe;
      o.bpe_denoising_step = p_.bpe_denoising_step;
      o.attention_window =
          p_.attention_window >= 0 ? p_.attention_window : b_->sampling.attention_window;
      o.attention_window_min_t = p_.attention_window_min_t >= 0
                                     ? p_.attention_window_min_t
                                     : b_->sampling.attention_window_min_t;
      o.attention_full_zone =
          p_.attention_full_zone >= 0 ? p_.attention_full_zone : b_->sampling.attention_full_zone;
      o.seed = req.seed;
      // A newer command made this window obsolete: stop between steps (see Cancelled below).
      if (req.cancel)
        o.progress = [c = req.cancel](int, int) {
          if (c->load()) throw Cancelled{};
        };
      diffusion::Inpainting inp;
      const diffusion::Inpainting* inp_ptr = nullptr;
      if (C > 0) {
        inp.known = torch::zeros({T, F});
        inp.known.narrow(0, 0, C).copy_(
            torch::from_blob(const_cast<float*>(req.known.data()), {C, F}, torch::kFloat32));
        inp.known_mask = torch::zeros({T}, torch::kBool);
        inp.known_mask.narrow(0, 0, C).fill_(true);
        inp_ptr = &inp;
      }
      auto x = diffusion::sample(b_->model, c, T, F, o, inp_ptr);
      if (!x) return x.status();
      torch::Tensor x0 = x->contiguous().to(torch::kFloat32);
      out.features.assign(x0.data_ptr<float>(), x0.data_ptr<float>() + T * F);
      // Bit-identical context is what the committed guarantee rests on; enforce it even if a
      // sampler change ever relaxed it.
      std::copy(req.known.begin(), req.known.end(), out.features.begin());
      std::vector<float> denorm = out.features;
      skeleton::denormalize(denorm, b_->mean, b_->std);
      const std::vector<float> shown = shown_context(req, denorm);
      const double guard_speed =
          p_.jump_guard_speed >= 0 ? p_.jump_guard_speed : b_->sampling.jump_guard_speed;
      // Only output the sanitiser below would leave as it is (finite, within +-1e4).
      const bool sane = std::all_of(denorm.begin(), denorm.end(), [](float v) {
        return std::isfinite(v) && std::abs(v) <= 1e4f;
      });
      if (guard_speed > 0 && sane) {
        // The context rows are history and stay as they are; a step into the new frames is
        // spread over the new frames alone.
        generate::JumpGuardOptions jg;
        jg.max_joint_speed = guard_speed;
        jg.max_joint_deviation = b_->sampling.jump_guard_deviation;
        jg.fps = b_->fps;
        jg.decode = decode_options(C, shown);
        auto g = generate::smooth_jumps(b_->layout, denorm, T, C, jg, out.joints);
        if (!g) return g.status();
        out.jump_guard = {.ran = true,
                          .jumps_found = g->jumps_found,
                          .jumps_left = g->jumps_left,
                          .max_step_m = g->max_step_before,
                          .flickers_found = g->flickers_found,
                          .flickers_left = g->flickers_left};
        if (g->changed()) {
          std::vector<float> tail(denorm.begin() + C * F, denorm.end());
          skeleton::normalize(tail, b_->mean, b_->std);
          std::copy(tail.begin(), tail.end(), out.features.begin() + C * F);
        }
        return Status::ok();
      }
      // Non-finite output (the stream core rejects such windows) still gets finite joints.
      auto pos = skeleton::decode_positions(b_->layout, denorm.data(), T, decode_options(C, shown),
                                            skeleton::NonFinitePolicy::kSanitize);
      if (!pos) return pos.status();
      out.joints = std::move(*pos);
      return Status::ok();
    } catch (const Cancelled&) {
      return error(Errc::kUnavailable, "model: window cancelled");
    } catch (const c10::Error& e) {
      return error(Errc::kInternal, std::string("model: ") + e.what_without_backtrace());
    } catch (const std::exception& e) {
      return error(Errc::kInternal, std::string("model: ") + e.what());
    }
  }

 private:
  // The decode with the window's context rows pinned: they were shown already, and the stream
  // aligns the window on them (runtime/stream/align.hpp). Pinned to the joints that were shown
  // (`shown`, in this window's frame) when the stream sent them, else to their ric positions.
  // Pinning to ric made every fused window start from the context's own per-frame decode, so
  // whatever ric's jitter put in the last context row became a step into the new frames.
  skeleton::DecodeOptions decode_options(int64_t context, const std::vector<float>& shown) const {
    skeleton::DecodeOptions d = decode_;
    d.pinned_frames = context;
    d.pinned_positions = shown.empty() ? nullptr : shown.data();
    return d;
  }

  // The published joints of the context rows moved into this window's frame: the inverse of the
  // ground transform that maps the context's ric decode onto them (the stream's own fit, done
  // here first). Empty when the decode does not pin positions (ric, fk), the stream sent no
  // joints, or the context is too short to fit.
  std::vector<float> shown_context(const stream::WindowRequest& req,
                                   const std::vector<float>& denorm) const {
    const int64_t C = req.context_frames;
    const int64_t J = static_cast<int64_t>(skel_.joint_names.size());
    if (decode_.method != skeleton::Decode::kFused || C < 2 ||
        req.known_joints.size() != static_cast<size_t>(C * J * 3))
      return {};
    auto local = skeleton::decode_positions(b_->layout, denorm.data(), C, skeleton::DecodeOptions{},
                                            skeleton::NonFinitePolicy::kSanitize);
    if (!local || local->size() != req.known_joints.size()) return {};
    const stream::GroundTransform g = stream::fit_ground_transform(
        local->data(), req.known_joints.data(), static_cast<int>(C * J));
    const float c = std::cos(g.yaw), s = std::sin(g.yaw);
    std::vector<float> out(req.known_joints.size());
    for (size_t i = 0; i < out.size(); i += 3) {
      const float dx = req.known_joints[i] - g.t[0], dz = req.known_joints[i + 2] - g.t[1];
      out[i] = c * dx - s * dz;
      out[i + 1] = req.known_joints[i + 1];
      out[i + 2] = s * dx + c * dz;
    }
    return out;
  }

  // The encoder is deterministic in inference, and a stream re-encodes the same one or two
  // texts every cycle: caching saves a transformer pass per cycle, which an interrupt cycle
  // (what a new command waits for) feels most.
  torch::Tensor embeddings(const std::vector<std::string>& texts) {
    std::vector<torch::Tensor> rows;
    rows.reserve(texts.size());
    for (const auto& t : texts) {
      auto it = emb_cache_.find(t);
      if (it == emb_cache_.end()) {
        if (emb_cache_.size() >= kEmbCacheSize) emb_cache_.clear();
        it = emb_cache_.emplace(t, b_->encoder->encode({t}).detach().clone()).first;
      }
      rows.push_back(it->second);
    }
    return torch::cat(rows, 0);
  }

  static constexpr size_t kEmbCacheSize = 256;
  std::unordered_map<std::string, torch::Tensor> emb_cache_;
  std::shared_ptr<generate::Bundle> b_;
  ModelParams p_;
  skeleton::DecodeOptions decode_;  // the bundle's [sampling] decode, or [model] decode
  stream::SkeletonInfo skel_;
  std::string describe_;
  std::once_flag threads_once_;
};

}  // namespace

bool model_generator_available() { return true; }

Result<std::unique_ptr<stream::WindowGenerator>> make_model_generator(const ModelParams& p) {
  try {
    at::set_num_interop_threads(1);
  } catch (...) {
    // Already set (a second runtime in the same process): keep the first setting.
  }
  auto device = model::parse_device(p.device);
  if (!device) return error(device.status().code(), "[model] device: " + device.message());
  auto b = generate::load_bundle(p.bundle, *device);
  if (!b) return error(b.status().code(), "model bundle " + p.bundle + ": " + b.message());
  if (const int64_t h = (*b)->model->config().rpe_horizon; p.attention_window > h)
    return error(Errc::kInvalidArgument,
                 "[model] attention_window " + std::to_string(p.attention_window) +
                     " exceeds the model's rpe_horizon " + std::to_string(h));
  skeleton::DecodeOptions decode = (*b)->sampling.decode;
  if (!p.decode.empty()) {
    auto d = skeleton::parse_decode(p.decode);
    if (!d) return error(Errc::kInvalidArgument, "[model] decode: " + d.message());
    decode.method = *d;
  }
  return std::unique_ptr<stream::WindowGenerator>(new ModelGenerator(std::move(*b), p, decode));
}

}  // namespace anim::engine
