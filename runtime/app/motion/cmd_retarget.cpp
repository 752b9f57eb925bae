// `motion retarget`: human joint positions [T,J,3] (.npy, or a .bvh) -> robot joint positions
// [T,DoF] in URDF joint order, with optional root pose, velocities, robot link positions for the
// renderer, and a quality report (position error, jerk comparison).
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>

#include "retarget/robot/quality.hpp"
#include "retarget/robot/retargeter.hpp"
#include "retarget/robot/stick_figure.hpp"
#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/skeleton/bvh.hpp"
#include "runtime/skeleton/features.hpp"
#include "runtime/skeleton/fk.hpp"

namespace {

struct Args {
  std::string robot, in, out, root_out, vel_out, links_out, links_parents_out, names, urdf;
  bool report = false;
};

constexpr anim::cli::Fail fail{"motion retarget"};

// Joint names by joint count when the .npy does not say: our Bandai-style skeleton with (22) or
// without (21) its static joint_Root.
std::vector<std::string> default_names(int64_t J) {
  std::vector<std::string> n = anim::skeleton::bandai_layout().skeleton.names;
  if (J == static_cast<int64_t>(n.size())) return n;
  if (J == static_cast<int64_t>(n.size()) + 1) {
    n.insert(n.begin(), "joint_Root");
    return n;
  }
  return {};
}

void run(const Args& a) {
  std::vector<float> joints;
  std::vector<std::string> names;
  int64_t T = 0, J = 0;
  double fps_in = 0.0;
  if (a.in.size() > 4 && a.in.substr(a.in.size() - 4) == ".bvh") {
    auto m = anim::skeleton::read_bvh(a.in, 0.01);
    if (!m) fail(m.message());
    joints = anim::skeleton::world_positions(*m);
    names = m->skeleton.names;
    T = m->frames;
    J = m->num_joints();
    fps_in = m->fps();
  } else {
    auto arr = anim::npy::read(a.in);
    if (!arr) fail(arr.message());
    if (arr->shape.size() != 3 || arr->shape[2] != 3)
      fail(a.in + ": expected joints [T,J,3], got " + anim::npy::shape_to_string(arr->shape));
    T = arr->shape[0];
    J = arr->shape[1];
    joints = arr->to_float();
    if (!a.names.empty()) {
      std::stringstream ss(a.names);
      for (std::string s; std::getline(ss, s, ',');) names.push_back(s);
      if (static_cast<int64_t>(names.size()) != J)
        fail("--names lists " + std::to_string(names.size()) + " joints, the input has " +
             std::to_string(J));
    } else {
      names = default_names(J);
      if (names.empty())
        fail(a.in + ": " + std::to_string(J) +
             " joints; pass --names (comma-separated) for skeletons other than Bandai 21/22");
    }
  }
  if (T < 1) fail(a.in + ": no frames");
  auto r = anim::retarget::Retargeter::from_config_file(a.robot, names, a.urdf);
  if (!r) fail(r.message());
  anim::retarget::Retargeter& rt = **r;
  if (fps_in > 0 && std::abs(fps_in - rt.config().fps) > 1e-3)
    std::cerr << "motion retarget: note: input is " << fps_in << " fps, config says "
              << rt.config().fps << " fps (velocities use the config's)\n";

  anim::retarget::QualityAccumulator acc;
  std::vector<anim::retarget::RobotState> states;
  states.reserve(static_cast<size_t>(T));
  const auto t0 = std::chrono::steady_clock::now();
  for (int64_t f = 0; f < T; ++f) {
    auto s = rt.step(joints.data() + static_cast<size_t>(f * J * 3));
    if (!s) fail(a.in + ": frame " + std::to_string(f) + ": " + s.message());
    if (a.report) acc.add(rt, *s);
    states.push_back(std::move(*s));
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const int n = rt.model().dof();
  const double fps = rt.config().fps;
  std::vector<float> q(static_cast<size_t>(T) * n), qd(static_cast<size_t>(T) * n);
  std::vector<float> root(static_cast<size_t>(T) * 7);
  for (int64_t f = 0; f < T; ++f) {
    const auto& s = states[static_cast<size_t>(f)];
    for (int j = 0; j < n; ++j) {
      q[static_cast<size_t>(f * n + j)] = static_cast<float>(s.q[j]);
      const auto& a0 = states[static_cast<size_t>(std::max<int64_t>(0, f - 1))];
      const auto& a1 = states[static_cast<size_t>(std::min<int64_t>(T - 1, f + 1))];
      const double dt = (std::min<int64_t>(T - 1, f + 1) - std::max<int64_t>(0, f - 1)) / fps;
      qd[static_cast<size_t>(f * n + j)] =
          dt > 0 ? static_cast<float>((a1.q[j] - a0.q[j]) / dt) : 0.f;
    }
    for (int k = 0; k < 3; ++k)
      root[static_cast<size_t>(f * 7 + k)] = static_cast<float>(s.root_position[k]);
    for (int k = 0; k < 4; ++k)
      root[static_cast<size_t>(f * 7 + 3 + k)] = static_cast<float>(s.root_orientation.coeffs()[k]);
  }
  if (auto st = anim::npy::write(a.out, {T, n}, q); !st) fail(st.message());
  if (!a.vel_out.empty())
    if (auto st = anim::npy::write(a.vel_out, {T, n}, qd); !st) fail(st.message());
  if (!a.root_out.empty())
    if (auto st = anim::npy::write(a.root_out, {T, 7}, root); !st) fail(st.message());
  if (!a.links_out.empty()) {
    const auto sf =
        anim::retarget::robot_stick_figure(rt.model(), states, true, rt.config().human_up);
    const int64_t L = static_cast<int64_t>(sf.names.size());
    if (auto st = anim::npy::write(a.links_out, {T, L, 3}, sf.positions); !st) fail(st.message());
    if (!a.links_parents_out.empty()) {
      std::ofstream o(a.links_parents_out);
      o << "[";
      for (size_t i = 0; i < sf.parents.size(); ++i) o << (i ? "," : "") << sf.parents[i];
      o << "]\n";
      o.close();
      if (!o) fail("cannot write " + a.links_parents_out);
    }
  }
  std::cout << "robot " << rt.model().name() << " (" << n << " DoF), " << T << " frames, scale "
            << rt.scale() << ", " << static_cast<double>(T) / secs << " frames/s\n";
  std::cout << "joints:";
  for (const auto& j : rt.model().joints()) std::cout << " " << j.name;
  std::cout << "\n";
  if (a.report) std::cout << anim::retarget::format_report(acc.finish(fps));
}

void reg(CLI::App& app) {
  static Args a;
  auto* c = app.add_subcommand("retarget", "Retarget human joints [T,J,3] to a robot [T,DoF]");
  c->add_option("--robot", a.robot, "mapping config, e.g. config/robots/g1.toml")->required();
  c->add_option("IN", a.in, "human joints .npy [T,J,3] (metres, y up) or a .bvh")->required();
  c->add_option("OUT", a.out, "robot joint positions .npy [T,DoF], URDF joint order")->required();
  c->add_option("--names", a.names,
                "comma-separated joint names of IN (default: Bandai 21, or 22 with joint_Root)");
  c->add_option("--urdf", a.urdf, "override the config's URDF path");
  c->add_option("--root-out", a.root_out, "root pose .npy [T,7]: x y z qx qy qz qw (robot frame)");
  c->add_option("--velocity-out", a.vel_out, "joint velocities .npy [T,DoF] (central differences)");
  c->add_option(
      "--links-out", a.links_out,
      "robot link positions .npy [T,L,3] in the human frame, for `motion render --robot`");
  c->add_option("--links-parents-out", a.links_parents_out, "JSON parent list of those links");
  c->add_flag("--report", a.report, "print position error and jerk comparison");
  c->callback([] { run(a); });
}

}  // namespace

ANIM_REGISTER_COMMAND("retarget", reg);
