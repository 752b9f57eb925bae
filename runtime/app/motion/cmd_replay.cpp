// `motion replay`: candump log -> (decode -> safety -> encode) -> SocketCAN or simulated bus,
// with canplayer-like timing options.
#include <atomic>
#include <csignal>
#include <iostream>

#include "runtime/app/motion/command_registry.hpp"
#include "runtime/robot/can_replay.hpp"
#include "runtime/robot/pose_replay.hpp"
#include "runtime/safety/joint_limits.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "runtime/safety/safety_params.hpp"

namespace {

struct Args {
  std::string file, to, robot, safety, urdf, retarget, record;
  std::vector<std::string> maps;
  double speed = 1.0, gap_ms = 1.0;
  int loops = 1;
  bool ignore_ts = false, raw = false, pass_other = false, realtime = false;
};

constexpr anim::cli::Fail fail{"motion replay"};

// A motionctl recording (BASE.npy + BASE.json): retarget -> safety -> CAN Sink.
void run_poses(const Args& a) {
  namespace can = anim::transports::can;
  if (a.robot.empty() || a.safety.empty())
    fail("pose replay needs --robot CAN.toml, --safety SAFETY.toml and --retarget ROBOT.toml");
  auto robot = can::load_robot_can_config(a.robot);
  if (!robot) fail(robot.message());
  anim::robot::PoseReplayOptions o;
  o.base = a.file;
  o.retarget_config = a.retarget;
  o.safety_config = a.safety;
  o.bus = a.to;
  o.record_path = a.record;
  o.speed = a.speed;
  o.loops = a.loops;
  o.stop = &anim::cli::stop_requested();
  anim::cli::install_stop_signals();
  auto rep = anim::robot::replay_pose_recording(o, *robot);
  if (!rep) fail(rep.message());
  std::cout << "replayed " << rep->frames << " pose frames at " << rep->fps << " fps x" << a.speed
            << ": " << rep->mapped_joints << "/" << rep->robot_joints
            << " URDF joints in the CAN map, " << rep->can_frames << " CAN frames, "
            << rep->frames_limited << " frames limited by safety, " << rep->retarget_failures
            << " retarget failures, start pose from feedback for " << rep->joints_from_feedback
            << " joints; safety state " << rep->safety_state << "\n";
}

void run(const Args& a) {
  namespace can = anim::transports::can;
  if (!a.retarget.empty()) return run_poses(a);
  auto log = can::read_candump_file(a.file);
  if (!log) fail(log.message());
  anim::robot::ReplayOptions o;
  o.to = a.to;
  for (const auto& m : a.maps) {
    const auto eq = m.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == m.size())
      fail("mapping '" + m + "' must be DST=SRC (bus spec = interface in the log)");
    o.map.emplace_back(m.substr(0, eq), m.substr(eq + 1));
  }
  o.speed = a.speed;
  o.loops = a.loops;
  o.ignore_timestamps = a.ignore_ts;
  o.gap_ms = a.gap_ms;
  o.raw = a.raw;
  o.pass_other = a.pass_other;
  o.realtime = a.realtime;
  o.stop = &anim::cli::stop_requested();

  anim::Result<can::RobotCanConfig> robot = anim::error(anim::Errc::kNotFound, "");
  anim::safety::SafetyLayer safety;
  if (!a.raw) {
    if (a.robot.empty() || a.safety.empty())
      fail(
          "replaying robot commands needs --robot CAN.toml and --safety SAFETY.toml (limits); "
          "use --raw only for traffic that does not drive motors");
    robot = can::load_robot_can_config(a.robot);
    if (!robot) fail(robot.message());
    std::vector<anim::safety::JointLimits> urdf;
    if (!a.urdf.empty()) {
      std::vector<std::string> names;
      for (const auto& j : robot->joints) names.push_back(j.name);
      auto l = anim::safety::limits_from_urdf_file(a.urdf, names);
      if (!l) fail(l.message());
      urdf = std::move(*l);
    }
    auto params = anim::safety::load_safety_config(a.safety, urdf);
    if (!params) fail(params.message());
    if (a.ignore_ts && !(a.gap_ms > 0))
      fail("-t through the safety layer needs --gap > 0 (the gap is the time between cycles)");
    // One limiter step per sent command cycle, and a step must be the real time between two
    // cycles: the log's cycle rate x --speed, or one cycle per -g ms with -t. (The log's own
    // rate at --speed 4 would let the motors move 4x, 16x, 64x the velocity, acceleration and
    // jerk limits; replay_log refuses a layer at any other rate.)
    const double rate = anim::robot::replay_cycle_rate_hz(*log, *robot, o);
    if (rate > 0) params->rate_hz = rate;
    if (auto st = safety.configure(*params); !st)
      fail(st.message() + " (limiter rate " + std::to_string(params->rate_hz) + " Hz)");
    o.robot = &*robot;
    o.safety = &safety;
  } else {
    std::cerr << "motion replay: --raw: frames are replayed unchanged, without safety limits\n";
  }
  anim::cli::install_stop_signals();
  auto rep = anim::robot::replay_log(*log, o);
  if (!rep) fail(rep.message());
  std::cout << "replayed " << rep->frames_sent << " frames (" << rep->frames_in << " in log, "
            << rep->frames_filtered << " filtered, " << rep->frames_not_sent
            << " not accepted by the bus)";
  if (!a.raw)
    std::cout << "; " << rep->cycles << " command cycles sent at " << rep->cycle_rate_hz
              << " Hz (log " << rep->rate_hz << " Hz) through safety, " << rep->cycles_limited
              << " limited, " << rep->damping_frames << " damping frames, start pose from "
              << "feedback for " << rep->joints_from_feedback << " joints; safety state "
              << rep->safety_state;
  std::cout << "; timing: max lateness " << rep->max_late_us << " us, mean " << rep->mean_late_us
            << " us" << (rep->realtime ? " (SCHED_FIFO)" : "") << "\n";
  if (rep->frames_not_sent > 0 && rep->frames_sent == 0)
    fail("no frame was accepted (is anything attached to the bus?)");
}

void reg(CLI::App& app) {
  static Args a;
  auto* sub = app.add_subcommand("replay",
                                 "Replay a candump log onto a CAN bus (through the safety layer)");
  sub->add_option("FILE", a.file, "candump log (ours or `candump -l`)")->required();
  sub->add_option("--to", a.to,
                  "destination bus: sim:NAME[?loss=..&latency_us=..] or socketcan:IFACE");
  sub->add_option("--map,-I", a.maps,
                  "canplayer-style DST=SRC: frames logged on SRC go to bus DST (repeatable)");
  sub->add_option("--speed", a.speed, "speed factor (2 = twice as fast)")
      ->check(CLI::PositiveNumber);
  sub->add_option("--loop,-l", a.loops, "play N times (0 = until Ctrl-C)");
  sub->add_flag("--ignore-timestamps,-t", a.ignore_ts,
                "ignore timestamps, send every --gap ms (through safety: one command cycle)");
  sub->add_option("--gap,-g", a.gap_ms, "gap in ms for -t and between loops (loops: --raw only)");
  sub->add_option("--robot", a.robot, "robot CAN config (config/robots/*_can.toml)");
  sub->add_option("--safety", a.safety, "safety config with a [safety] section");
  sub->add_option("--urdf", a.urdf, "URDF for default joint limits / joint order");
  sub->add_flag("--raw", a.raw, "replay bytes unchanged, WITHOUT safety (not for motor commands)");
  sub->add_flag("--pass-other", a.pass_other, "also replay frames the robot map does not know");
  sub->add_flag("--realtime", a.realtime, "try SCHED_FIFO for accurate timing");
  sub->add_option("--retarget", a.retarget,
                  "FILE is a motionctl recording (BASE.npy/.json): retarget with this robot config "
                  "(e.g. config/robots/g1.toml), then safety, then the CAN map");
  sub->add_option("--record", a.record,
                  "pose replay: also write the CAN frames to this candump log");
  sub->callback([] { run(a); });
}

}  // namespace

ANIM_REGISTER_COMMAND("replay", reg);
