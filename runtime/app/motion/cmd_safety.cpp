// `motion safety check CONFIG [--urdf URDF]`: resolve and print the joint limits a config gives.
// `motion safety filter IN.npy OUT.npy --config CONFIG [--urdf URDF] [--fps F]`: run a [T, J]
// joint trajectory through the online limiter (as the daemon would) and report what it did.
#include <cstdio>
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/safety/joint_limits.hpp"
#include "runtime/safety/offline_filter.hpp"
#include "runtime/safety/safety_params.hpp"

namespace {

constexpr anim::cli::Fail fail{"motion safety"};

anim::safety::SafetyParams load(const std::string& sub, const std::string& config,
                                const std::string& urdf) {
  std::vector<anim::safety::JointLimits> defaults;
  if (!urdf.empty()) {
    auto l = anim::safety::limits_from_urdf_file(urdf);
    if (!l) fail(sub, l.message());
    defaults = std::move(l.value());
  }
  auto p = anim::safety::load_safety_config(config, defaults);
  if (!p) fail(sub, p.message());
  return std::move(p.value());
}

void reg(CLI::App& app) {
  auto* sub = app.add_subcommand("safety", "Safety layer: check configs, filter trajectories");
  sub->require_subcommand(1);

  auto* check =
      sub->add_subcommand("check", "Resolve a [safety] config (+ URDF) and print the limits");
  static std::string c_config, c_urdf;
  check->add_option("CONFIG", c_config, "TOML file with a [safety] section")->required();
  check->add_option("--urdf", c_urdf, "URDF giving joint order and position/velocity limits");
  check->callback([] {
    const auto p = load("check", c_config, c_urdf);
    std::printf("rate %.6g Hz, watchdog %.3g s, settle %.3g s, max stop %.3g s, gpio %s\n",
                p.rate_hz, p.watchdog_timeout_s, p.enable_settle_s, p.max_stop_time_s,
                p.gpio.enabled ? (p.gpio.chip + " e-stop " + std::to_string(p.gpio.estop_line) +
                                  " enable " + std::to_string(p.gpio.enable_line))
                                     .c_str()
                               : "off");
    std::printf("%-28s %10s %10s %9s %9s %9s\n", "joint", "min_pos", "max_pos", "max_vel",
                "max_acc", "max_jerk");
    for (const auto& j : p.joints) {
      if (j.has_position_limits) {
        std::printf("%-28s %10.4f %10.4f", j.name.c_str(), j.min_position, j.max_position);
      } else {
        std::printf("%-28s %10s %10s", j.name.c_str(), "-", "-");
      }
      std::printf(" %9.3g %9.3g %9.3g\n", j.max_velocity, j.max_acceleration, j.max_jerk);
    }
    std::printf("%zu joints OK\n", p.joints.size());
  });

  auto* filt =
      sub->add_subcommand("filter", "Run a [T, J] joint trajectory (.npy) through the limiter");
  static std::string f_in, f_out, f_config, f_urdf;
  static double f_fps = 0.0;
  filt->add_option("IN", f_in, "input .npy, [T, J] joint positions in the config's joint order")
      ->required();
  filt->add_option("OUT", f_out, "output .npy (float32, same shape)")->required();
  filt->add_option("--config", f_config, "TOML file with a [safety] section")->required();
  filt->add_option("--urdf", f_urdf, "URDF giving joint order and position/velocity limits");
  filt->add_option("--fps", f_fps, "frame rate of IN (default: the config's rate_hz)");
  filt->callback([] {
    auto p = load("filter", f_config, f_urdf);
    if (f_fps > 0) p.rate_hz = f_fps;
    auto arr = anim::npy::read(f_in);
    if (!arr) fail("filter", arr.message());
    if (arr->shape.size() != 2 || arr->shape[1] != static_cast<int64_t>(p.joints.size())) {
      fail("filter", f_in + ": expected shape [T, " + std::to_string(p.joints.size()) + "], got " +
                         anim::npy::shape_to_string(arr->shape));
    }
    const auto in = arr->to_float();
    std::vector<float> out;
    auto rep = anim::safety::filter_trajectory(p, in.data(), arr->shape[0], out);
    if (!rep) fail("filter", rep.message());
    if (auto st = anim::npy::write(f_out, arr->shape, out); !st) fail("filter", st.message());
    const auto& r = *rep;
    std::printf(
        "frames %lld at %.6g Hz: clamped %llu, non-finite %llu, limited %llu, max deviation %.4g "
        "rad\n",
        static_cast<long long>(r.frames), p.rate_hz,
        static_cast<unsigned long long>(r.clamped_targets),
        static_cast<unsigned long long>(r.nonfinite_targets),
        static_cast<unsigned long long>(r.interventions), r.max_abs_deviation);
    std::printf(
        "in : max|v| %.4g rad/s  max|a| %.4g rad/s^2  max|j| %.4g rad/s^3  PJ %.4g  mean jerk %.4g "
        "rad/frame^3\n",
        r.in.max_abs_v, r.in.max_abs_a, r.in.max_abs_j, r.in.pj, r.in.mean_jerk);
    std::printf(
        "out: max|v| %.4g rad/s  max|a| %.4g rad/s^2  max|j| %.4g rad/s^3  PJ %.4g  mean jerk %.4g "
        "rad/frame^3\n",
        r.out.max_abs_v, r.out.max_abs_a, r.out.max_abs_j, r.out.pj, r.out.mean_jerk);
  });
}

}  // namespace

ANIM_REGISTER_COMMAND("safety", reg);
