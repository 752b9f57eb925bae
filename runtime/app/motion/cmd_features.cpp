// `motion features ...`: feature <-> joint position conversion.
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/data/bandai.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/decode.hpp"
#include "runtime/skeleton/features.hpp"

namespace {

constexpr anim::cli::Fail fail{"motion features"};

void reg(CLI::App& app) {
  auto* sub = app.add_subcommand("features", "Motion features (HumanML3D-style representation)");
  sub->require_subcommand(1);

  auto* rec = sub->add_subcommand(
      "recover", "Features [T, F] (.npy, unnormalised) -> joint positions float32 [T, J, 3]");
  static std::string layout = "humanml3d", in, out;
  static bool sanitize = false;
  static std::string decode = "ric";
  static double velocity_weight = anim::skeleton::kDefaultFusedVelocityWeight;
  rec->add_option("--layout", layout, "humanml3d (263-D, 22 joints) or bandai (251-D, 21 joints)")
      ->capture_default_str();
  rec->add_option("IN", in, "features .npy (float32 or float64)")->required();
  rec->add_option("OUT", out, "positions .npy")->required();
  rec->add_flag("--sanitize", sanitize, "replace NaN/Inf by 0 instead of failing");
  rec->add_option("--decode", decode,
                  "ric (recover_from_ric), fk (rot6d on the layout bones) or fused (ric and "
                  "local_vel least squares; runtime/skeleton/decode.hpp)")
      ->capture_default_str();
  rec->add_option("--velocity-weight", velocity_weight, "fused decode: weight of local_vel")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1000.0));
  rec->callback([] {
    auto L = anim::skeleton::layout_by_name(layout);
    if (!L) fail("recover", L.message());
    auto a = anim::npy::read(in);
    if (!a) fail("recover", a.message());
    if (a->shape.size() != 2 || a->shape[1] != L->dim) {
      fail("recover", in + ": expected shape [T, " + std::to_string(L->dim) + "] for layout " +
                          layout + ", found " + anim::npy::shape_to_string(a->shape));
    }
    auto method = anim::skeleton::parse_decode(decode);
    if (!method) fail("recover", "--decode: " + method.message());
    const auto f = a->to_float();
    auto pos =
        anim::skeleton::decode_positions(*L, f.data(), a->shape[0], {*method, velocity_weight},
                                         sanitize ? anim::skeleton::NonFinitePolicy::kSanitize
                                                  : anim::skeleton::NonFinitePolicy::kError);
    if (!pos) fail("recover", in + ": " + pos.message());
    if (auto s = anim::npy::write(out, {a->shape[0], L->num_joints, 3}, *pos); !s) {
      fail("recover", s.message());
    }
    std::cout << "wrote " << out << " [" << a->shape[0] << ", " << L->num_joints << ", 3]\n";
  });

  auto* enc = sub->add_subcommand(
      "encode", "Bandai BVH -> unnormalised features [T-1, 251] (layout bandai) .npy");
  static std::string enc_in, enc_out;
  enc->add_option("IN", enc_in, "Bandai .bvh")->required();
  enc->add_option("OUT", enc_out, "features .npy")->required();
  enc->callback([] {
    int64_t n = 0;
    auto f = anim::data::bandai_clip_features(enc_in, &n, nullptr);
    if (!f) fail("encode", f.message());
    const int64_t F = anim::skeleton::bandai_layout().dim;
    if (auto s = anim::npy::write(enc_out, {n, F}, *f); !s) fail("encode", s.message());
    std::cout << "wrote " << enc_out << " [" << n << ", " << F << "]\n";
  });

  auto* bvh = sub->add_subcommand(
      "to-bvh", "Joint positions [T, J, 3] .npy on a layout's skeleton -> BVH (for Blender)");
  static std::string b_layout = "bandai", b_in, b_out;
  static double b_fps = 30;
  bvh->add_option("--layout", b_layout, "skeleton: humanml3d or bandai")->capture_default_str();
  bvh->add_option("--fps", b_fps, "frame rate")->capture_default_str();
  bvh->add_option("IN", b_in, "positions .npy")->required();
  bvh->add_option("OUT", b_out, "output .bvh")->required();
  bvh->callback([] {
    auto L = anim::skeleton::layout_by_name(b_layout);
    if (!L) fail("to-bvh", L.message());
    auto a = anim::npy::read(b_in);
    if (!a) fail("to-bvh", a.message());
    if (a->shape.size() != 3 || a->shape[1] != L->num_joints || a->shape[2] != 3) {
      fail("to-bvh", b_in + ": expected [T, " + std::to_string(L->num_joints) + ", 3], found " +
                         anim::npy::shape_to_string(a->shape));
    }
    const auto p = a->to_float();
    if (auto s = anim::skeleton::write_bvh(b_out, L->skeleton, p.data(), a->shape[0], b_fps); !s) {
      fail("to-bvh", s.message());
    }
    std::cout << "wrote " << b_out << "\n";
  });
}

}  // namespace

ANIM_REGISTER_COMMAND("features", reg);
