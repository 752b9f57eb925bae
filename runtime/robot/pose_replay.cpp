#include "runtime/robot/pose_replay.hpp"

#include <time.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>

#include "retarget/robot/retargeter.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/robot/bringup.hpp"
#include "runtime/safety/gpio_io.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "transports/can/bus.hpp"
#include "transports/can/can_sink.hpp"

namespace anim::robot {
// The moved replay code speaks the CAN transport's types unqualified, as it did inside it.
using namespace transports;
using namespace transports::can;
namespace {

// The sidecar is written by motionctl record (mpk::to_json); only "fps" and "joint_names" are
// needed here.
Status read_sidecar(const std::string& path, double* fps, std::vector<std::string>* names) {
  std::ifstream in(path);
  if (!in) return error(Errc::kNotFound, "pose replay: cannot open '" + path + "'");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    return error(Errc::kParseError, path + ": " + e.what());
  }
  if (!j.is_object()) return error(Errc::kParseError, path + ": top level must be an object");
  const auto f = j.find("fps");
  if (f == j.end()) return error(Errc::kParseError, path + ": no \"fps\" key");
  *fps = f->is_number() ? f->get<double>() : 0.0;
  if (!(*fps > 0.0 && *fps < 10000.0)) return error(Errc::kParseError, path + ": bad \"fps\"");
  const auto jn = j.find("joint_names");
  if (jn == j.end())
    return error(Errc::kParseError, path + ": no \"joint_names\" (record with a meta message)");
  if (!jn->is_array()) return error(Errc::kParseError, path + ": \"joint_names\" is not an array");
  for (const auto& n : *jn) {
    if (!n.is_string()) return error(Errc::kParseError, path + ": joint names must be strings");
    names->push_back(n.get<std::string>());
  }
  if (names->empty()) return error(Errc::kParseError, path + ": empty \"joint_names\"");
  return Status::ok();
}

void sleep_until_mono(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

// The recording: BASE.json's joint names and fps, BASE.npy's positions.
struct Recording {
  std::vector<std::string> human_names;
  std::vector<float> human;  // [n_frames, joints, 3]
  std::size_t n_frames = 0;
};

Status read_recording(const PoseReplayOptions& o, Recording& r, PoseReplayReport& rep) {
  std::string base = o.base;
  for (const char* ext : {".npy", ".json"})
    if (base.size() > std::strlen(ext) &&
        base.compare(base.size() - std::strlen(ext), std::string::npos, ext) == 0)
      base.resize(base.size() - std::strlen(ext));
  if (auto st = read_sidecar(base + ".json", &rep.fps, &r.human_names); !st) return st;
  auto arr = npy::read(base + ".npy");
  if (!arr) return arr.status();
  if (arr->shape.size() != 3 || arr->shape[2] != 3 ||
      arr->shape[1] != static_cast<std::int64_t>(r.human_names.size()))
    return error(Errc::kParseError, base + ".npy: expected [N, " +
                                        std::to_string(r.human_names.size()) +
                                        ", 3] (joint_names in the .json)");
  r.n_frames = static_cast<std::size_t>(arr->shape[0]);
  r.human = arr->to_float();
  return Status::ok();
}

// The safety layer for the URDF's joints in the URDF's order, one update per replayed frame.
Status configure_safety(const PoseReplayOptions& o, const retarget::Retargeter& rt,
                        const std::vector<std::string>& names, double fps,
                        safety::SafetyLayer& safety) {
  auto limits = safety::limits_from_urdf_file(rt.config().urdf_path, names);
  if (!limits) return limits.status();
  auto params = safety::load_safety_config(o.safety_config, *limits);
  if (!params) return params.status();
  params->rate_hz = fps * o.speed;  // one safety update per replayed pose frame
  if (auto st = safety.configure(*params); !st)
    return error(st.code(), "pose replay: " + st.message());
  // Output j of the layer goes to URDF joint j, so the layer must hold the URDF's joints in the
  // URDF's order: a reordered safety.joint_order would apply one joint's limits to another.
  const auto& sj = safety.params().joints;
  if (sj.size() != names.size())
    return error(Errc::kInvalidArgument,
                 "pose replay: " + o.safety_config + " limits " + std::to_string(sj.size()) +
                     " joints but the URDF of " + o.retarget_config + " has " +
                     std::to_string(names.size()) +
                     " (safety.joint_order must list all of them in URDF order, or be omitted)");
  for (std::size_t j = 0; j < names.size(); ++j)
    if (sj[j].name != names[j])
      return error(Errc::kInvalidArgument,
                   "pose replay: joint " + std::to_string(j) + " of " + o.safety_config + " is '" +
                       sj[j].name + "' but the URDF's joint " + std::to_string(j) + " is '" +
                       names[j] +
                       "' (safety.joint_order must follow the URDF order, or be omitted)");
  return Status::ok();
}

// Where is the robot? The enable frames sent by open() are answered with the motors' state;
// wait briefly for those replies so the limiter starts from the measured pose. A motor that
// never answered is at an unknown position: starting it from the first retargeted pose would
// command a step. Joints without a motor are not on the bus.
Status wait_for_motors(CanSink& sink, const CanSinkFeedback& motor_fb,
                       const std::vector<std::string>& names) {
  (void)wait_for_feedback(
      motor_fb, [&] { sink.poll(); }, 200, 2000, nullptr);
  std::string silent;
  double unused = 0.0;
  for (std::size_t j = 0; j < names.size(); ++j)
    if (motor_fb.has_motor(j) && !motor_fb.position(j, &unused))
      silent += (silent.empty() ? "" : ", ") + names[j];
  if (!silent.empty())
    return error(Errc::kUnavailable,
                 "pose replay: no feedback within 200 ms from the motors of " + silent +
                     "; their positions are unknown, so no motion was commanded (check the bus, "
                     "the motor ids and reply ids in the robot's CAN config)");
  return Status::ok();
}

// One pose frame at a time: retarget, start the limiter on the first good frame, limit, send.
class FramePlayer {
 public:
  FramePlayer(retarget::Retargeter& rt, safety::SafetyLayer& safety, CanSink& sink,
              const CanSinkFeedback& motor_fb, const std::vector<std::string>& names,
              PoseReplayReport& rep)
      : rt_(rt),
        safety_(safety),
        sink_(sink),
        motor_fb_(motor_fb),
        names_(names),
        rep_(rep),
        pos_(names.size()),
        vel_(names.size()),
        q_(names.size()) {
    bringup_.configure(names.size(), -1);
  }

  // Frame `human` (one pose of the recording) at the replay's time t.
  Status play(const float* human, double t) {
    auto s = rt_.step(human);
    const double* targets = nullptr;
    if (s) {
      for (std::size_t j = 0; j < names_.size(); ++j) q_[j] = s->q[static_cast<Eigen::Index>(j)];
      targets = q_.data();
      if (!bringup_.started()) {
        // Start the limiter at the measured motor positions (joints without a motor: at the
        // first retargeted pose); the layer settles, then limits the move to the targets.
        Status st;
        if (bringup_.try_start(safety_, motor_fb_, q_.data(), now_mono_ns(), true, &st) !=
            BringUp::Phase::kStarted)
          return st.is_ok() ? error(Errc::kUnavailable, "pose replay: motor feedback lost") : st;
        rep_.joints_from_feedback = bringup_.from_feedback();
      }
    } else {
      ++rep_.retarget_failures;  // the layer's watchdog sees a missing frame
    }
    const auto out = safety_.update(targets, names_.size(), t);
    bool changed = false;
    for (std::size_t j = 0; j < names_.size(); ++j) {
      pos_[j] = static_cast<float>(out.positions[j]);
      vel_[j] = static_cast<float>(out.velocities[j]);
      if (targets != nullptr && std::abs(out.positions[j] - q_[j]) > 1e-6) changed = true;
    }
    rep_.frames_limited += changed ? 1 : 0;
    OutputFrame f;
    f.seq = rep_.frames;
    f.t_mono_ns = now_mono_ns();
    f.t_wall_ns = now_wall_ns();
    f.flags = out.motors_enabled() ? std::uint32_t{0} : std::uint32_t{kFlagEstop};
    f.robot_joint_names = names_;
    f.robot_position = pos_;
    f.robot_velocity = vel_;
    sink_.send(f);
    sink_.poll();
    ++rep_.frames;
    return Status::ok();
  }

 private:
  retarget::Retargeter& rt_;
  safety::SafetyLayer& safety_;
  CanSink& sink_;
  const CanSinkFeedback& motor_fb_;
  const std::vector<std::string>& names_;
  PoseReplayReport& rep_;
  BringUp bringup_;
  std::vector<float> pos_, vel_;
  std::vector<double> q_;
};

}  // namespace

Result<PoseReplayReport> replay_pose_recording(const PoseReplayOptions& o,
                                               const RobotCanConfig& robot) {
  PoseReplayReport rep;
  if (!(o.speed > 0.0)) return error(Errc::kInvalidArgument, "pose replay: speed must be > 0");
  Recording rec;
  if (auto st = read_recording(o, rec, rep); !st) return st;
  const std::size_t hj = rec.human_names.size();

  auto rt = retarget::Retargeter::from_config_file(o.retarget_config, rec.human_names);
  if (!rt) return error(rt.status().code(), "pose replay: " + rt.status().message());
  const std::vector<std::string> names = (*rt)->model().joint_names();
  rep.robot_joints = names.size();
  for (const auto& n : names) rep.mapped_joints += robot.joint_index(n) >= 0 ? 1 : 0;
  if (rep.mapped_joints == 0)
    return error(Errc::kInvalidArgument, "pose replay: no joint of " + o.retarget_config +
                                             "'s URDF is in the CAN map " + robot.source);

  safety::SafetyLayer safety;
  if (auto st = configure_safety(o, **rt, names, rep.fps, safety); !st) return st;
  // The e-stop before anything is sent (the sink's enable frames included), as the daemon does.
  if (auto st = attach_estop(safety, o.estop, o.enable, "pose replay", " in " + o.safety_config);
      !st)
    return st;

  CanSinkOptions so;
  so.config = robot;
  if (!o.bus.empty()) so.bus_overrides.emplace_back("", o.bus);
  so.record_path = o.record_path;
  CanSink sink(std::move(so));
  if (auto st = sink.open(); !st) return st;

  std::vector<int> cfg_index(names.size(), -1);
  for (std::size_t j = 0; j < names.size(); ++j) cfg_index[j] = robot.joint_index(names[j]);
  const CanSinkFeedback motor_fb(&sink, cfg_index);
  if (auto st = wait_for_motors(sink, motor_fb, names); !st) return st;
  FramePlayer player(**rt, safety, sink, motor_fb, names, rep);
  const double dt = 1.0 / (rep.fps * o.speed);
  double t = 0.0;
  for (int loop = 0; o.loops <= 0 || loop < o.loops; ++loop) {
    const std::int64_t start = now_mono_ns();
    for (std::size_t k = 0; k < rec.n_frames; ++k) {
      if (o.stop != nullptr && o.stop->load()) break;
      sleep_until_mono(start + static_cast<std::int64_t>(static_cast<double>(k) * dt * 1e9));
      t += dt;
      if (auto st = player.play(rec.human.data() + k * hj * 3, t); !st) return st;
    }
    if (o.stop != nullptr && o.stop->load()) break;
  }
  rep.can_frames = sink.stats().messages_sent;
  rep.safety_state = safety::to_string(safety.state());
  sink.close();
  return rep;
}

}  // namespace anim::robot
