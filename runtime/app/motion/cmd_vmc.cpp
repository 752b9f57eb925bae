// `motion vmc`: plays human joints [T,J,3] (.npy) or a .bvh to a VMC receiver (VSeeFace, Warudo,
// VNyan, EVMC4U, ...) in real time: avatar bone rotations + hips position over OSC/UDP.
#include <chrono>
#include <iostream>
#include <thread>

#include "retarget/avatar/avatar.hpp"
#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/skeleton/fk.hpp"
#include "transports/vmc/vmc_sink.hpp"

namespace {

struct Args {
  std::string in, host = "127.0.0.1";
  int port = 39539;
  double fps = 30.0;
  bool no_bundle = false;
  int loops = 1;
};

constexpr anim::cli::Fail fail{"motion vmc"};

void run(const Args& a) {
  anim::skeleton::Skeleton skel;
  std::vector<float> joints;
  int64_t T = 0;
  double fps = a.fps;
  if (a.in.size() > 4 && a.in.substr(a.in.size() - 4) == ".bvh") {
    auto m = anim::skeleton::read_bvh(a.in, 0.01);
    if (!m) fail(m.message());
    skel = m->skeleton;
    joints = anim::skeleton::world_positions(*m);
    T = m->frames;
    fps = m->fps();
  } else {
    auto arr = anim::npy::read(a.in);
    if (!arr) fail(arr.message());
    if (arr->shape.size() != 3 || arr->shape[2] != 3)
      fail(a.in + ": expected joints [T,J,3], got " + anim::npy::shape_to_string(arr->shape));
    skel = anim::skeleton::bandai_layout().skeleton;
    if (arr->shape[1] == skel.num_joints() + 1) {
      // 21 joints: the static joint_Root first.
      anim::skeleton::Skeleton s;
      s.add_joint("joint_Root", -1, Eigen::Vector3d::Zero());
      for (int j = 0; j < skel.num_joints(); ++j)
        s.add_joint(
            skel.names[static_cast<size_t>(j)],
            skel.parents[static_cast<size_t>(j)] < 0 ? 0 : skel.parents[static_cast<size_t>(j)] + 1,
            skel.offsets[static_cast<size_t>(j)]);
      skel = s;
    } else if (arr->shape[1] != skel.num_joints()) {
      fail(a.in + ": expected the 20/21-joint Bandai skeleton, got " +
           std::to_string(arr->shape[1]) + " joints");
    }
    joints = arr->to_float();
    T = arr->shape[0];
  }
  auto av = anim::avatar::AvatarRetargeter::create(skel);
  if (!av) fail(av.message());
  anim::transports::vmc::VmcSinkConfig cfg;
  cfg.host = a.host;
  cfg.port = a.port;
  cfg.bundle = !a.no_bundle;
  anim::transports::vmc::VmcSink sink(cfg);
  if (auto st = sink.open(); !st) fail(st.message());
  std::vector<anim::transports::vmc::VmcBone> bones(static_cast<size_t>(av->num_bones()));
  anim::avatar::AvatarPose pose;
  const auto period = std::chrono::duration<double>(1.0 / fps);
  auto next = std::chrono::steady_clock::now();
  const size_t J = static_cast<size_t>(skel.num_joints());
  for (int loop = 0; loop < a.loops; ++loop) {
    for (int64_t f = 0; f < T; ++f) {
      if (auto st = av->from_positions(joints.data() + static_cast<size_t>(f) * J * 3, pose); !st)
        fail("frame " + std::to_string(f) + ": " + st.message());
      for (size_t b = 0; b < bones.size(); ++b) {
        bones[b].name = av->bone_names()[b];
        const Eigen::Vector3d p = b == 0 ? pose.hips_position : pose.local_positions[b];
        const Eigen::Quaterniond& q = pose.local_rotations[b];
        bones[b].position = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                             static_cast<float>(p.z())};
        bones[b].rotation_xyzw = {static_cast<float>(q.x()), static_cast<float>(q.y()),
                                  static_cast<float>(q.z()), static_cast<float>(q.w())};
      }
      (void)sink.send_unity(bones);
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
  }
  const auto s = sink.stats();
  std::cout << "sent " << s.frames_sent << " frames (" << s.messages_sent << " datagrams, "
            << s.bytes_sent << " bytes) to " << sink.name() << ", errors " << s.errors << "\n";
}

void reg(CLI::App& app) {
  static Args a;
  auto* c = app.add_subcommand(
      "vmc", "Play joints (.npy [T,J,3] Bandai skeleton, 21/22 joints, or .bvh) to a VMC receiver");
  c->add_option("IN", a.in, "joints .npy or .bvh")->required();
  c->add_option("--host", a.host, "receiver address")->capture_default_str();
  c->add_option("--port", a.port, "receiver UDP port (Marionette default 39539)")
      ->capture_default_str();
  c->add_option("--fps", a.fps, "playback rate for .npy input")->capture_default_str();
  c->add_option("--loops", a.loops, "play the clip this many times")->capture_default_str();
  c->add_flag("--no-bundle", a.no_bundle,
              "one datagram per OSC message (for receivers without bundle support)");
  c->callback([] { run(a); });
}

}  // namespace

ANIM_REGISTER_COMMAND("vmc", reg);
