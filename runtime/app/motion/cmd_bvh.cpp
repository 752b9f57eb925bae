// `motion bvh ...`: BVH inspection and conversion.
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/fk.hpp"

namespace {

constexpr anim::cli::Fail fail{"motion bvh"};

void reg(CLI::App& app) {
  auto* sub = app.add_subcommand("bvh", "BVH tools (read, forward kinematics, inspect)");
  sub->require_subcommand(1);

  auto* j = sub->add_subcommand(
      "joints",
      "World positions of every ROOT/JOINT (file order, End Sites excluded) as float32 "
      "[T, J, 3] .npy, metres, y up");
  static std::string in, out;
  static double scale = 0.01;
  j->add_option("IN", in, "input .bvh")->required();
  j->add_option("OUT", out, "output .npy")->required();
  j->add_option("--scale", scale, "multiplies file units (0.01: centimetres -> metres)")
      ->capture_default_str();
  j->callback([] {
    auto m = anim::skeleton::read_bvh(in, scale);
    if (!m) fail("joints", m.message());
    const auto pos = anim::skeleton::world_positions(*m);
    if (auto s = anim::npy::write(out, {m->frames, m->num_joints(), 3}, pos); !s) {
      fail("joints", s.message());
    }
    std::cout << "wrote " << out << " [" << m->frames << ", " << m->num_joints() << ", 3] ("
              << m->fps() << " fps)\n";
  });

  auto* info = sub->add_subcommand("info", "Print joints, channels, frames and frame rate");
  static std::string info_in;
  info->add_option("IN", info_in, "input .bvh")->required();
  info->callback([] {
    auto m = anim::skeleton::read_bvh(info_in, 0.01);
    if (!m) fail("info", m.message());
    std::cout << info_in << ": " << m->num_joints() << " joints, " << m->frames << " frames, "
              << m->fps() << " fps\n";
    for (int i = 0; i < m->num_joints(); ++i) {
      const auto& s = m->skeleton;
      std::cout << "  " << i << " " << s.names[static_cast<size_t>(i)] << " parent "
                << s.parents[static_cast<size_t>(i)] << " channels "
                << m->channels[static_cast<size_t>(i)].size() << "\n";
    }
  });

  auto* rt = sub->add_subcommand("roundtrip", "Read IN, write OUT (re-exported BVH)");
  static std::string rt_in, rt_out;
  rt->add_option("IN", rt_in, "input .bvh")->required();
  rt->add_option("OUT", rt_out, "output .bvh")->required();
  rt->callback([] {
    auto m = anim::skeleton::read_bvh(rt_in, 0.01);
    if (!m) fail("roundtrip", m.message());
    if (auto s = anim::skeleton::write_bvh(rt_out, *m); !s) fail("roundtrip", s.message());
    std::cout << "wrote " << rt_out << "\n";
  });
}

}  // namespace

ANIM_REGISTER_COMMAND("bvh", reg);
