// `motion generate "walk:4" "wave right hand:3" ...`: one seamless composition offline (BPE by
// default) with a model bundle; writes BVH and/or joints [T, J, 3] float32 metres.
#include <torch/torch.h>

#include <chrono>
#include <iomanip>
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/generate/generator.hpp"
#include "runtime/model/device.hpp"
#include "runtime/skeleton/bvh.hpp"

namespace {

struct GenArgs {
  std::vector<std::string> segments;
  std::string out_bvh, joints, features, model;
  uint64_t seed = 0;
  int steps = -1;
  double guidance = -1;
  double eta = -1;
  std::string pe = "bpe";
  int threads = 2;
  std::string device = "cpu";
  int condition_blend = -1;
  int attention_window = -1;
  int attention_window_min_t = -1;
  int attention_full_zone = -1;
  double jump_guard = -1;
  double jump_guard_deviation = -1;
  std::string decode;  // empty: the bundle's [sampling] decode
  double decode_velocity_weight = -1;
};

constexpr anim::cli::Fail fail{"motion generate"};

void run(const GenArgs& a) {
  if (a.out_bvh.empty() && a.joints.empty() && a.features.empty())
    fail("nothing to write: give --out FILE.bvh and/or --joints FILE.npy", 2);
  auto device = anim::model::parse_device(a.device);
  if (!device) fail("--device: " + device.message(), 2);
  torch::set_num_threads(a.threads);
  const std::string dir =
      a.model.empty() ? anim::generate::default_bundle_dir(ANIM_SOURCE_DIR) : a.model;
  auto bundle = anim::generate::load_bundle(dir, *device);
  if (!bundle)
    fail("cannot load model bundle: " + bundle.message() +
         (a.model.empty() ? " (the default model lives in models/default; pass --model DIR)" : ""));
  // Decode overrides go into the loaded bundle before the generator reads it.
  if (!a.decode.empty()) {
    auto d = anim::skeleton::parse_decode(a.decode);
    if (!d) fail("--decode: " + d.message(), 2);
    (*bundle)->sampling.decode.method = *d;
  }
  if (a.decode_velocity_weight >= 0)
    (*bundle)->sampling.decode.velocity_weight = a.decode_velocity_weight;
  anim::generate::Generator gen(*bundle);
  std::vector<anim::generate::SegmentRequest> segs;
  for (const auto& s : a.segments) {
    auto r = anim::generate::parse_segment_arg(s, (*bundle)->fps);
    if (!r) fail(r.message(), 2);
    segs.push_back(*r);
  }
  if (a.condition_blend >= 0) gen.set_condition_blend(a.condition_blend);
  if (a.jump_guard >= 0) gen.set_jump_guard_speed(a.jump_guard);
  if (a.jump_guard_deviation >= 0) gen.set_jump_guard_deviation(a.jump_guard_deviation);
  auto opt = gen.default_options();
  opt.seed = a.seed;
  if (a.steps > 0) opt.steps = a.steps;
  if (a.guidance >= 0) opt.guidance = a.guidance;
  if (a.eta >= 0) opt.eta = a.eta;
  if (a.attention_window >= 0) {
    const auto h = (*bundle)->model->config().rpe_horizon;
    if (a.attention_window > h)
      fail("--attention-window " + std::to_string(a.attention_window) +
               " exceeds the model's rpe_horizon " + std::to_string(h),
           2);
    opt.attention_window = a.attention_window;
  }
  if (a.attention_window_min_t >= 0) opt.attention_window_min_t = a.attention_window_min_t;
  if (a.attention_full_zone >= 0) opt.attention_full_zone = a.attention_full_zone;
  if (a.pe == "bpe")
    opt.pe_mode = anim::diffusion::PeMode::kBpe;
  else if (a.pe == "ape")
    opt.pe_mode = anim::diffusion::PeMode::kApe;
  else if (a.pe == "rpe")
    opt.pe_mode = anim::diffusion::PeMode::kRpe;
  else
    fail("--pe must be bpe, ape or rpe", 2);
  // Report what was understood before spending time on sampling.
  for (size_t i = 0; i < segs.size(); ++i) {
    auto u = (*bundle)->encoder->understand(segs[i].text);
    std::cout << "segment " << i + 1 << " \"" << segs[i].text << "\" (" << segs[i].frames
              << " frames): " << u.summary() << "\n";
    if (!u.accepted) fail("segment " + std::to_string(i + 1) + ": " + u.error);
  }
  auto comp = gen.compose(segs, opt);
  if (!comp) fail(comp.message());
  const auto& c = *comp;
  if (!a.joints.empty()) {
    if (auto st = anim::npy::write(a.joints, {c.frames, c.num_joints, 3}, c.joints); !st)
      fail(st.message());
  }
  if (!a.features.empty()) {
    if (auto st = anim::npy::write(a.features, {c.frames, c.feature_dim}, c.features); !st)
      fail(st.message());
  }
  if (!a.out_bvh.empty()) {
    if (auto st = anim::skeleton::write_bvh(a.out_bvh, (*bundle)->layout.skeleton, c.joints.data(),
                                            c.frames, (*bundle)->fps);
        !st)
      fail(st.message());
  }
  const double secs = static_cast<double>(c.frames) / (*bundle)->fps;
  std::cout << std::fixed << std::setprecision(2) << "generated " << c.frames << " frames (" << secs
            << " s of motion) in " << c.seconds_taken << " s, real-time factor "
            << secs / c.seconds_taken << "x (" << opt.steps << " steps, guidance " << opt.guidance
            << ", pe " << a.pe << ", condition blend " << gen.condition_blend()
            << ", attention window "
            << (opt.attention_window > 0
                    ? std::to_string(opt.attention_window) + " for t >= " +
                          std::to_string(opt.attention_window_min_t) + ", full within " +
                          std::to_string(opt.attention_full_zone) + " of boundaries"
                    : std::string("full"))
            << ", model " << dir << ")\n";
  if (gen.jump_guard_speed() > 0) {
    std::cout << std::setprecision(2) << "jump guard (" << gen.jump_guard_speed()
              << " m/s): " << c.jump_guard.jumps_found << " one-frame steps spread, "
              << c.jump_guard.jumps_left << " left; largest joint step "
              << c.jump_guard.max_step_before << " -> " << c.jump_guard.max_step_after << " m";
    if (gen.jump_guard_deviation() > 0)
      std::cout << "; deviation limit " << gen.jump_guard_deviation()
                << " m: " << c.jump_guard.flickers_found << " flickering frames smoothed, "
                << c.jump_guard.flickers_left << " left";
    std::cout << "\n";
  }
  std::cout << "segments start at frames:";
  for (auto s : c.segment_starts) std::cout << " " << s;
  std::cout << "\n";
}

void reg(CLI::App& app) {
  static GenArgs a;
  auto* sub = app.add_subcommand("generate", "Generate one composition from TEXT:SECONDS pairs");
  sub->add_option("SEGMENTS", a.segments, "e.g. \"walk:4\" \"wave right hand:3\" \"bow:2\"")
      ->required();
  sub->add_option("--out", a.out_bvh, "BVH file to write");
  sub->add_option("--joints", a.joints, "joints .npy to write (float32 [T, J, 3], metres)");
  sub->add_option("--features", a.features, "denormalised features .npy to write [T, F]");
  sub->add_option("--model", a.model, "model bundle folder (default: models/default)");
  sub->add_option("--seed", a.seed, "noise seed");
  sub->add_option("--steps", a.steps,
                  "denoising steps (default: the bundle's; the model's diffusion_steps, "
                  "usually 1000, = DDPM)");
  sub->add_option("--guidance", a.guidance, "classifier-free guidance scale");
  sub->add_option("--eta", a.eta,
                  "stochasticity of the fast sampler: 0 = deterministic DDIM, 1 = ancestral "
                  "(default: the bundle's)")
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--pe", a.pe, "positional encoding schedule: bpe, ape or rpe");
  sub->add_option("--threads", a.threads, "LibTorch intra-op threads");
  sub->add_option("--device", a.device,
                  "where the model runs: cpu, cuda or cuda:N (cuda needs a CUDA build of "
                  "LibTorch; docs/training.md \"Devices\")")
      ->capture_default_str();
  sub->add_option("--condition-blend", a.condition_blend,
                  "mix the two texts over the 2K frames after each segment boundary "
                  "(0 = the reference's hard switch; default: the bundle's)")
      ->check(CLI::Range(0, 100));
  sub->add_option("--attention-window", a.attention_window,
                  "queries attend to keys within this many frames, except near segment "
                  "boundaries (0 = the model's horizon; default: the bundle's)")
      ->check(CLI::Range(0, 100000));
  sub->add_option("--attention-window-min-t", a.attention_window_min_t,
                  "the narrowed window applies to steps with t >= this (0-999; default: the "
                  "bundle's)")
      ->check(CLI::Range(0, 999));
  sub->add_option("--attention-full-zone", a.attention_full_zone,
                  "queries this many frames either side of a segment boundary keep the full "
                  "horizon (default: the bundle's)")
      ->check(CLI::Range(0, 1000));
  sub->add_option("--jump-guard", a.jump_guard,
                  "spread one-frame joint steps faster than this many m/s over a short ramp "
                  "(0 = off; default: the bundle's)")
      ->check(CLI::Range(0.0, 1000.0));
  sub->add_option("--jump-guard-deviation", a.jump_guard_deviation,
                  "while the jump guard is on, smooth frames where a joint is farther than this "
                  "many m from its two neighbours' mean (0 = off; default: the bundle's)")
      ->check(CLI::Range(0.0, 10.0));
  sub->add_option("--decode", a.decode,
                  "features -> joints: ric (frame by frame), fk (rot6d on the bones) or fused "
                  "(ric and local_vel least squares); default: the bundle's [sampling] decode");
  sub->add_option("--decode-velocity-weight", a.decode_velocity_weight,
                  "fused decode: weight of the local_vel term (default: the bundle's, else 4)")
      ->check(CLI::Range(0.0, 1000.0));
  sub->callback([] { run(a); });
}

}  // namespace

ANIM_REGISTER_COMMAND("generate", reg);
