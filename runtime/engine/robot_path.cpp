#include "runtime/engine/robot_path.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>

#include "retarget/avatar/avatar.hpp"
#include "retarget/robot/retargeter.hpp"
#include "runtime/robot/bringup.hpp"
#include "runtime/safety/fake_gpio.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "transports/can/can_sink.hpp"
#include "transports/msgpack/joints_codec.hpp"
#include "transports/vmc/vmc_sink.hpp"

namespace anim::engine {

namespace {

// Start-up state of the motor feedback the layer's start positions come from.
enum Feedback : int { kFeedbackNotNeeded, kFeedbackWaiting, kFeedbackComplete, kFeedbackTimedOut };

// How long the first good frames wait for every mapped motor to reply before
// the motors are blocked for the run. Replies to the enable and damping frames
// take milliseconds; seconds of silence mean a dead bus, unpowered motors or
// wrong reply ids, none of which fix themselves.
constexpr int64_t kFeedbackWaitNs = 3'000'000'000;

// Replies are looked at once a frame: a shorter timeout would fault a healthy
// robot whenever a reply arrives a frame late.
constexpr double kMinFeedbackTimeoutFrames = 3.0;

// Why the CAN watchdog faulted the layer (stored last, after the details it
// describes).
enum CanFault : int { kCanFaultNone, kCanFaultFeedback, kCanFaultLink, kCanFaultMotor };

}  // namespace

struct RobotPath::Impl {
  std::unique_ptr<retarget::Retargeter> rt;
  retarget::RobotState rt_state;  // reused every frame: step(human, state) does not allocate
  safety::SafetyLayer safety;
  safety::FakeEStopInput fake_estop;
  safety::FakeEnableOutput fake_enable;
  std::vector<std::string> names;  // URDF joint order; OutputFrame points here for the whole run
  std::vector<int> can_index;      // CAN config joint per URDF joint (-1 = not on the bus)
  std::vector<double> q;
  std::vector<float> pos, vel;
  transports::can::CanSink* can = nullptr;  // owned by the Runtime's sink list
  std::vector<std::unique_ptr<transports::Sink>> sinks;
  bool check_only = false;          // created by Mode::kCheckOnly: process() does nothing
  std::string enable_blocked;       // why motors must never be enabled (e-stop
                                    // backend failed)
  robot::BringUp bringup;           // wait for feedback, start there, enable (runtime/robot)
  robot::CanSinkFeedback motor_fb;  // the CAN sink's replies, in URDF order
  std::atomic<int> feedback{kFeedbackNotNeeded};
  std::atomic<int> missing_feedback{0};  // mapped joints that have not replied yet
  std::atomic<int> first_missing{-1};    // URDF index of the first of them

  // CAN watchdog while the motors are enabled (check_can()); `watch` is filled
  // in create().
  struct Watch {
    size_t joint = 0;            // URDF index
    size_t cfg = 0;              // CAN config index
    int64_t last_reply = 0;      // the joint's feedback t_mono_ns when last looked at
    int64_t since = 0;           // frame time that reply was first seen (or the motors enabled)
    uint64_t fault_replies = 0;  // the joint's feedback fault_replies when last looked at
  };
  std::vector<Watch> watch;
  int feedback_timeout_ms = 0;  // [can] feedback_timeout_ms, 0 = off
  std::atomic<int> can_fault{kCanFaultNone};
  std::atomic<int> can_fault_joint{-1};  // URDF index of the first silent / faulting joint
  std::atomic<int> can_fault_silent{0};  // how many joints were silent
  std::atomic<int64_t> can_fault_age_ms{0};
  std::atomic<int> can_fault_errno{0};
  std::atomic<int> can_fault_code{0};      // kCanFaultMotor: the error field the motor sent
  std::atomic<int> can_fault_faulting{0};  // kCanFaultMotor: how many joints reported a fault
  transports::can::MitVariant can_protocol = transports::can::MitVariant::kCubeMars;
  // The parts of create(), in order: [robot] (retargeter, safety, e-stop), [can], [vmc].
  Status setup_robot(const RobotPathParams& p, const stream::SkeletonInfo& human, double rate_hz,
                     bool run);
  Status setup_can(const RobotPathParams& p, double rate_hz, bool run);
  Status setup_vmc(const RobotPathParams& p, const stream::SkeletonInfo& human, bool run);
  void check_can(int64_t now, bool enabled) noexcept;
  std::string can_fault_text() const;
  // The stages of process(), in order (publisher thread; none allocates).
  void avatar_step(transports::OutputFrame& o) noexcept;
  const double* retarget_step(const transports::OutputFrame& o) noexcept;  // nullptr: no target
  void bring_up(const double* targets, int64_t now_ns) noexcept;
  bool fill_output(const safety::SafetyOutput& out, transports::OutputFrame& o) noexcept;
  void count_frame(const safety::SafetyOutput& out, bool fresh_frame, uint32_t flags) noexcept;
  void pack_joints(const transports::OutputFrame& o, safety::SafetyState st, bool on) noexcept;
  std::array<float, 3> root_pos{0.f, 0.f, 0.f};
  std::array<float, 4> root_quat{0.f, 0.f, 0.f, 1.f};
  msgpack::sbuffer joints_buf{4096};  // reused (clear() keeps capacity): no steady-state allocation

  std::optional<avatar::AvatarRetargeter> avatar;
  avatar::AvatarPose avatar_pose;
  std::vector<float> avatar_rot;

  std::atomic<uint64_t> frames{0}, fresh{0}, retarget_failures{0}, limited{0};
  std::atomic<int> state{0}, reason{0};
  std::atomic<bool> disable_req{false};
  std::string safety_path, retarget_path, robot_name;
};

namespace {

// Our skeleton may lack joints of the Bandai bone map (the fake has no toes):
// keep the bones whose joints exist, drop their dangling references.
std::vector<avatar::BoneSpec> bones_for(const skeleton::Skeleton& sk) {
  std::vector<avatar::BoneSpec> out;
  std::set<std::string> kept;
  for (auto b : avatar::bandai_bone_map()) {
    if (sk.index_of(b.joint) < 0) continue;
    if (!b.parent.empty() && !kept.count(b.parent)) continue;
    if (!b.child.empty() && sk.index_of(b.child) < 0) b.child.clear();
    if (sk.index_of(b.left_from) < 0 || sk.index_of(b.left_to) < 0)
      b.left_from.clear(), b.left_to.clear();
    kept.insert(b.name);
    out.push_back(std::move(b));
  }
  return out;
}

bool all_finite(std::span<const float> v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

const char* feedback_name(int f) {
  switch (f) {
    case kFeedbackWaiting:
      return "waiting";
    case kFeedbackComplete:
      return "complete";
    case kFeedbackTimedOut:
      return "timed_out";
    default:
      return "not_needed";
  }
}

Status check_joint_order(const std::vector<safety::JointLimits>& safety_joints,
                         const std::vector<std::string>& names, const std::string& safety_path) {
  const size_t n = std::max(safety_joints.size(), names.size());
  for (size_t i = 0; i < n; ++i) {
    const std::string s = i < safety_joints.size() ? "'" + safety_joints[i].name + "'" : "nothing";
    const std::string r = i < names.size() ? "'" + names[i] + "'" : "nothing";
    if (s == r) continue;
    return error(Errc::kInvalidArgument,
                 "[safety] " + safety_path +
                     ": joint order differs from the [robot] URDF/retarget "
                     "joint order at index " +
                     std::to_string(i) + ": " + s + " in the safety config, " + r +
                     " in the robot (" + std::to_string(safety_joints.size()) + " vs " +
                     std::to_string(names.size()) +
                     " joints); list safety.joint_order in the robot's order "
                     "or drop it");
  }
  return Status::ok();
}

}  // namespace

RobotPath::~RobotPath() = default;

Status RobotPath::Impl::setup_robot(const RobotPathParams& p, const stream::SkeletonInfo& human,
                                    double rate_hz, bool run) {
  auto r = retarget::Retargeter::from_config_file(p.retarget, human.joint_names, p.urdf);
  if (!r) return error(r.status().code(), "[robot] retarget: " + r.status().message());
  rt = std::move(*r);
  names = rt->model().joint_names();
  retarget_path = p.retarget;
  robot_name = rt->config().robot_name;
  auto limits = safety::limits_from_urdf_file(rt->config().urdf_path, names);
  if (!limits) return error(limits.status().code(), "[robot] URDF limits: " + limits.message());
  auto sp = safety::load_safety_config(p.safety, *limits);
  if (!sp) return error(sp.status().code(), "[safety] config: " + sp.message());
  sp->rate_hz = rate_hz;  // one update per published frame
  if (p.estop == "gpio") sp->gpio.enabled = true;
  const bool gpio = sp->gpio.enabled;
  if (p.estop != "gpio" && gpio)
    return error(Errc::kInvalidArgument, p.safety +
                                             ": [safety.gpio] enabled = true needs [safety] "
                                             "estop = \"gpio\" in the daemon config");
  // safety.joint_order may reorder the joints; the layer indexes limits by
  // position, so any difference from the retargeter's order would limit each
  // target with another joint's limits.
  if (Status st = check_joint_order(sp->joints, names, p.safety); !st) return st;
  if (Status st = safety.configure(*sp); !st)
    return error(st.code(), "[safety] " + p.safety + ": " + st.message());
  safety_path = p.safety;
  if (p.estop == "fake") {
    (void)fake_estop.open();
    (void)fake_enable.open();
    safety.attach_io(&fake_estop, &fake_enable);
  } else if (gpio && run) {
    // A missing/broken e-stop must not crash the daemon, but motors then stay
    // disabled.
    if (Status st = safety.open_gpio(); !st) enable_blocked = "e-stop GPIO: " + st.message();
  }
  const size_t n = names.size();
  // Sized here so that the first frame on the publisher thread does not allocate either.
  rt_state.q.setZero(static_cast<Eigen::Index>(n));
  rt_state.qd.setZero(static_cast<Eigen::Index>(n));
  q.assign(n, 0.0);
  pos.assign(n, 0.f);
  vel.assign(n, 0.f);
  can_index.assign(n, -1);
  bringup.configure(n, kFeedbackWaitNs);
  // The `joints` message needs ~200 bytes plus 10 per joint: sized so packing never grows it.
  if (const size_t need = mpk::joints_message_capacity(n); need > 4096)
    joints_buf = msgpack::sbuffer(need);
  return Status::ok();
}

Status RobotPath::Impl::setup_can(const RobotPathParams& p, double rate_hz, bool run) {
  auto cfg = transports::can::load_robot_can_config(p.can_robot);
  if (!cfg) return error(cfg.status().code(), "[can] robot: " + cfg.message());
  size_t mapped = 0;
  for (size_t j = 0; j < names.size(); ++j) {
    can_index[j] = cfg->joint_index(names[j]);
    mapped += can_index[j] >= 0 ? 1 : 0;
  }
  if (mapped == 0)
    return error(Errc::kInvalidArgument,
                 "[can] robot " + p.can_robot + ": no joint of the [robot] URDF is in the CAN map");
  for (size_t j = 0; j < names.size(); ++j)
    if (can_index[j] >= 0) watch.push_back({j, static_cast<size_t>(can_index[j]), 0, 0});
  const double min_timeout_ms = kMinFeedbackTimeoutFrames * 1000.0 / rate_hz;
  // The default follows the rate, so a slow robot that never set the key still starts.
  feedback_timeout_ms = p.can_feedback_timeout_ms >= 0
                            ? p.can_feedback_timeout_ms
                            : std::max(200, static_cast<int>(std::ceil(min_timeout_ms)));
  if (feedback_timeout_ms > 0 && feedback_timeout_ms < min_timeout_ms)
    return error(Errc::kOutOfRange,
                 "[can] feedback_timeout_ms = " + std::to_string(feedback_timeout_ms) +
                     " is shorter than 3 frames at [publish] rate_hz = " + std::to_string(rate_hz) +
                     " (" + std::to_string(static_cast<int>(std::ceil(min_timeout_ms))) +
                     " ms): replies are read once a frame, so one late reply would "
                     "fault a "
                     "healthy robot; raise it, or set 0 to turn the watchdog off");
  feedback = kFeedbackWaiting;
  can_protocol = cfg->protocol;
  transports::can::CanSinkOptions so;
  so.config = std::move(*cfg);
  if (!p.can_bus.empty()) so.bus_overrides.emplace_back("", p.can_bus);
  so.record_path = p.can_record;
  so.record_max_bytes = static_cast<std::uint64_t>(p.can_record_max_mb) << 20;
  if (run) {  // the sink opens the record log
    auto s = transports::can::make_can_sink(std::move(so));
    if (!s) return error(s.status().code(), "[can] " + s.status().message());
    can = s->get();
    sinks.push_back(std::move(*s));
  }
  return Status::ok();
}

Status RobotPath::Impl::setup_vmc(const RobotPathParams& p, const stream::SkeletonInfo& human,
                                  bool run) {
  skeleton::Skeleton sk;
  sk.names = human.joint_names;
  sk.parents = human.parents;
  sk.offsets.assign(sk.names.size(), Eigen::Vector3d::Zero());
  sk.end_sites.assign(sk.names.size(), Eigen::Vector3d::Zero());
  sk.has_end_site.assign(sk.names.size(), false);
  auto av = avatar::AvatarRetargeter::create(sk, bones_for(sk));
  if (!av) return error(av.status().code(), "[vmc] avatar bones: " + av.message());
  avatar.emplace(std::move(*av));
  avatar->prepare(avatar_pose);  // sized here, so the first RT tick does not allocate
  avatar_rot.assign(static_cast<size_t>(avatar->num_bones()) * 4, 0.f);
  transports::vmc::VmcSinkConfig vc;
  vc.host = p.vmc_host;
  vc.port = p.vmc_port;
  if (run) {
    auto s = transports::vmc::make_vmc_sink(vc);
    if (!s) return error(s.status().code(), "[vmc] " + s.status().message());
    sinks.push_back(std::move(*s));
  }
  return Status::ok();
}

Result<std::unique_ptr<RobotPath>> RobotPath::create(const RobotPathParams& p,
                                                     const stream::SkeletonInfo& human,
                                                     double rate_hz, Mode mode) {
  const bool run = mode == Mode::kRun;
  std::unique_ptr<RobotPath> r(new RobotPath());
  r->impl_ = std::make_unique<Impl>();
  Impl& m = *r->impl_;
  // A checked path has no e-stop, motor feedback or CAN watchdog attached: it must never drive.
  m.check_only = !run;
  if (m.check_only) m.enable_blocked = "check-only robot path (motiond --check-config)";
  if (!p.retarget.empty())
    if (Status st = m.setup_robot(p, human, rate_hz, run); !st) return st;
  if (p.can)
    if (Status st = m.setup_can(p, rate_hz, run); !st) return st;
  if (p.vmc)
    if (Status st = m.setup_vmc(p, human, run); !st) return st;
  m.motor_fb = robot::CanSinkFeedback(m.can, m.can_index);
  return r;
}

std::vector<std::unique_ptr<transports::Sink>> RobotPath::take_sinks() {
  return std::move(impl_->sinks);
}

bool RobotPath::has_robot() const noexcept { return impl_->rt != nullptr; }

const std::array<float, 3>& RobotPath::root_position() const noexcept { return impl_->root_pos; }

const std::array<float, 4>& RobotPath::root_orientation_xyzw() const noexcept {
  return impl_->root_quat;
}

const retarget::RobotModel* RobotPath::robot_model() const noexcept {
  return impl_->rt ? &impl_->rt->model() : nullptr;
}

const char* RobotPath::safety_state_name() const noexcept {
  return safety::to_string(static_cast<safety::SafetyState>(impl_->state.load()));
}

void RobotPath::reopen_logs() noexcept {
  if (impl_->can) impl_->can->request_record_reopen();
}

void RobotPath::Impl::check_can(int64_t now, bool enabled) noexcept {
  // Once is enough: the layer latches the fault, and the first cause is the one
  // to report.
  if (can_fault.load(std::memory_order_relaxed) != kCanFaultNone) return;
  if (enabled) {
    if (const int e = can->link_error(); e != 0) {
      can_fault_errno.store(e, std::memory_order_relaxed);
      can_fault.store(kCanFaultLink, std::memory_order_release);
      safety.report_fault();
      return;
    }
  }
  // Faults the motors themselves report (mit_codec motor_error(): over-current, over-voltage,
  // ...), whatever feedback_timeout_ms says. One reply is enough: a motor that says it is
  // faulting is believed. The frame is CRC-checked, so the code is not line noise; the
  // conditions it names (over-current, over-voltage, overheating) are ones where driving on
  // risks the hardware, and the motor may already have cut its torque, so waiting for a second
  // reply would only add a frame of commanding a joint that may no longer follow. Only
  // replies that arrived while the motors were on count: the baseline follows the sink's count
  // every frame they are off, so a fault reported (and cleared) before enabling, or a code left
  // in the stored feedback from then, does not trip a fresh run; a fault that persists is
  // reported again in the motor's next reply and trips then (in `enabling`, before any motion).
  int faulting = 0, faulted_joint = -1, code = 0;
  for (Watch& w : watch) {
    const auto& fb = can->feedback(w.cfg);
    const uint64_t n = fb.fault_replies.load(std::memory_order_acquire);
    if (!enabled || n == w.fault_replies) {
      w.fault_replies = n;
      continue;
    }
    if (faulting++ == 0) {
      faulted_joint = static_cast<int>(w.joint);
      code = fb.fault_code.load(std::memory_order_relaxed);
    }
  }
  if (faulting > 0) {
    can_fault_joint.store(faulted_joint, std::memory_order_relaxed);
    can_fault_code.store(code, std::memory_order_relaxed);
    can_fault_faulting.store(faulting, std::memory_order_relaxed);
    can_fault.store(kCanFaultMotor, std::memory_order_release);
    safety.report_fault();
    return;
  }
  if (feedback_timeout_ms <= 0) return;
  // Staleness runs on the frame clock the layer uses, from the frame a new
  // reply was first seen: it does not rely on the buses' reception stamps
  // sharing that clock. While the motors are off the clock restarts every
  // frame, so enabling gives every motor a full timeout to answer (with estop =
  // "disable" nothing is sent, so nothing answers, while they are off).
  const int64_t timeout_ns = static_cast<int64_t>(feedback_timeout_ms) * 1'000'000;
  int first = -1, silent = 0;
  int64_t first_age = 0;
  for (Watch& w : watch) {
    const int64_t t = can->feedback(w.cfg).t_mono_ns.load(std::memory_order_relaxed);
    if (!enabled || t != w.last_reply) {
      w.last_reply = t;
      w.since = now;
      continue;
    }
    const int64_t age = now - w.since;
    if (age <= timeout_ns) continue;
    if (silent++ == 0) {
      first = static_cast<int>(w.joint);
      first_age = age;
    }
  }
  if (silent == 0) return;
  can_fault_joint.store(first, std::memory_order_relaxed);
  can_fault_silent.store(silent, std::memory_order_relaxed);
  can_fault_age_ms.store(first_age / 1'000'000, std::memory_order_relaxed);
  can_fault.store(kCanFaultFeedback, std::memory_order_release);
  safety.report_fault();
}

std::string RobotPath::Impl::can_fault_text() const {
  const int kind = can_fault.load(std::memory_order_acquire);
  if (kind == kCanFaultLink)
    return "CAN link lost while the motors were enabled: writes fail with " +
           transports::can::describe_link_error(can_fault_errno.load()) +
           " (interface gone or down), so the layer faulted; motors stay off "
           "until motiond is "
           "restarted";
  const int j = can_fault_joint.load();
  const std::string who =
      j >= 0 && static_cast<size_t>(j) < names.size() ? names[static_cast<size_t>(j)] : "?";
  if (kind == kCanFaultMotor) {
    const int more = can_fault_faulting.load() - 1;
    return "motor of " + who + " reports a fault: " +
           transports::can::motor_error_text(can_protocol,
                                             static_cast<uint8_t>(can_fault_code.load())) +
           (more > 0 ? " (and " + std::to_string(more) + " more joint(s))" : "") +
           " while the motors were enabled, so the layer faulted: check that motor (supply "
           "voltage, temperature, load, wiring) and clear its fault; motors stay off until "
           "motiond is restarted";
  }
  if (kind != kCanFaultFeedback) return "";
  const int silent = can_fault_silent.load();
  return "no CAN motor feedback from " + who +
         (silent > 1 ? " (and " + std::to_string(silent - 1) + " more joint(s))" : "") + " for " +
         std::to_string(can_fault_age_ms.load()) +
         " ms while the motors were enabled ([can] feedback_timeout_ms = " +
         std::to_string(feedback_timeout_ms) +
         "), so the layer faulted: check motor power, the bus and the adapter; "
         "motors stay off "
         "until motiond is restarted";
}

void RobotPath::request_disable() noexcept {
  impl_->disable_req = true;
  impl_->safety.request_disable();
}

void RobotPath::Impl::avatar_step(transports::OutputFrame& o) noexcept {
  // A frame of another skeleton (joint count) would be read past its end.
  if (!avatar || !all_finite(o.human_joints) ||
      static_cast<int>(o.human_joint_count()) != avatar->num_joints())
    return;
  // No allocation (avatar_pose prepared at create; tests/retarget/avatar/test_avatar_alloc).
  if (!avatar->from_positions(o.human_joints.data(), avatar_pose).is_ok()) return;
  for (size_t b = 0; b < avatar_pose.local_rotations.size(); ++b) {
    // The VMC sink mirrors to Unity itself; AvatarPose is already Unity, so undo it.
    const Eigen::Quaterniond q = avatar::to_unity(avatar_pose.local_rotations[b]);
    avatar_rot[b * 4 + 0] = static_cast<float>(q.x());
    avatar_rot[b * 4 + 1] = static_cast<float>(q.y());
    avatar_rot[b * 4 + 2] = static_cast<float>(q.z());
    avatar_rot[b * 4 + 3] = static_cast<float>(q.w());
  }
  o.avatar_bone_names = avatar->bone_names();
  o.avatar_bone_rotations_xyzw = avatar_rot;
}

const double* RobotPath::Impl::retarget_step(const transports::OutputFrame& o) noexcept {
  if (!all_finite(o.human_joints) ||
      static_cast<int>(o.human_joint_count()) != rt->num_human_joints())
    return nullptr;
  const size_t n = names.size();
  // No allocation, first frame included (rt_state sized at create;
  // tests/retarget/robot/test_retarget_alloc).
  const retarget::RobotState* s =
      rt->step(o.human_joints.data(), rt_state).is_ok() ? &rt_state : nullptr;
  bool ok = static_cast<bool>(s) && static_cast<size_t>(s->q.size()) == n;
  for (size_t j = 0; ok && j < n; ++j) {
    q[j] = s->q[static_cast<Eigen::Index>(j)];
    ok = std::isfinite(q[j]);
  }
  if (!ok) return nullptr;
  for (int k = 0; k < 3; ++k) root_pos[k] = static_cast<float>(s->root_position[k]);
  const auto& rq = s->root_orientation;
  root_quat = {static_cast<float>(rq.x()), static_cast<float>(rq.y()), static_cast<float>(rq.z()),
               static_cast<float>(rq.w())};
  return q.data();
}

void RobotPath::Impl::bring_up(const double* targets, int64_t now_ns) noexcept {
  const auto phase = bringup.try_start(safety, motor_fb, targets, now_ns, enable_blocked.empty());
  const robot::Missing miss = bringup.missing();
  missing_feedback = miss.count;
  first_missing = miss.first;
  // Stored last, after the count and index it describes (blocked_reason() reads them).
  if (phase == robot::BringUp::Phase::kTimedOut) {
    feedback = kFeedbackTimedOut;
  } else if (phase == robot::BringUp::Phase::kStarted && can) {
    feedback = kFeedbackComplete;
  }
}

bool RobotPath::Impl::fill_output(const safety::SafetyOutput& out,
                                  transports::OutputFrame& o) noexcept {
  for (size_t j = 0; j < names.size(); ++j) {
    pos[j] = static_cast<float>(out.positions[j]);
    vel[j] = static_cast<float>(out.velocities[j]);
  }
  o.robot_joint_names = names;
  o.robot_position = pos;
  o.robot_velocity = vel;
  const bool on = out.motors_enabled();
  if (!on) o.flags |= transports::kFlagEstop;
  if (out.flags &
      (safety::flags::kLimiting | safety::flags::kTargetClamped | safety::flags::kNonFiniteTarget))
    o.flags |= transports::kFlagLimited;
  return on;
}

void RobotPath::Impl::count_frame(const safety::SafetyOutput& out, bool fresh_frame,
                                  uint32_t flags) noexcept {
  frames.fetch_add(1, std::memory_order_relaxed);
  if (fresh_frame) fresh.fetch_add(1, std::memory_order_relaxed);
  if (flags & transports::kFlagLimited) limited.fetch_add(1, std::memory_order_relaxed);
  state = static_cast<int>(out.state);
  reason = static_cast<int>(out.reason);
}

void RobotPath::Impl::pack_joints(const transports::OutputFrame& o, safety::SafetyState st,
                                  bool on) noexcept {
  // `joints` topic (docs/protocol.md): targets exactly as the robot transports got them. The
  // buffer is sized at create for this many joints, so packing neither allocates nor throws.
  mpk::JointsView jv;
  jv.seq = o.seq;
  jv.t_mono_ns = o.t_mono_ns;
  jv.t_wall_ns = o.t_wall_ns;
  jv.state = safety::to_string(st);
  jv.motors_enabled = on;
  jv.flags = o.flags;
  jv.position = pos;
  jv.velocity = vel;
  jv.root_pos = root_pos.data();
  jv.root_quat = root_quat.data();
  mpk::encode_joints(jv, joints_buf);
}

// One output frame, by stage: avatar bones; robot targets; the bring-up until the motors may
// start; the CAN watchdog; the safety layer (always the last stage before the robot's
// transports); the frame's robot fields and counters; the `joints` message.
void RobotPath::process(transports::OutputFrame& o) noexcept {
  Impl& m = *impl_;
  if (m.check_only) return;
  m.avatar_step(o);
  if (!m.rt) return;
  const double* targets = m.retarget_step(o);
  if (!targets) m.retarget_failures.fetch_add(1, std::memory_order_relaxed);
  if (targets && !m.bringup.started() && !m.disable_req && m.feedback != kFeedbackTimedOut)
    m.bring_up(targets, o.t_mono_ns);
  // Before update(), so a fault found here already shapes this frame.
  if (m.can && m.bringup.started())
    m.check_can(o.t_mono_ns, motors_enabled_.load(std::memory_order_relaxed));
  const auto out =
      m.safety.update(targets, m.names.size(), static_cast<double>(o.t_mono_ns) * 1e-9);
  const bool on = m.fill_output(out, o);
  motors_enabled_ = on;
  m.count_frame(out, targets != nullptr, o.flags);
  m.pack_joints(o, out.state, on);
}

std::string_view RobotPath::joints_payload() const noexcept {
  return {impl_->joints_buf.data(), impl_->joints_buf.size()};
}

mpk::Value RobotPath::meta_value() const {
  const Impl& m = *impl_;
  mpk::Map r;
  r.emplace_back("name", mpk::Value(m.robot_name));
  mpk::Array a;
  for (const auto& s : m.names) a.emplace_back(s);
  r.emplace_back("joint_names", mpk::Value(std::move(a)));
  r.emplace_back("units", mpk::Value("rad, rad/s (m, m/s for prismatic joints)"));
  r.emplace_back("root_frame",
                 mpk::Value("robot world: right-handed, +z up, +x forward (REP-103)"));
  return mpk::Value(std::move(r));
}

mpk::Value RobotPath::status_value() const {
  const Impl& m = *impl_;
  mpk::Map r;
  r.emplace_back("robot", mpk::Value(m.robot_name));
  r.emplace_back("retarget_config", mpk::Value(m.retarget_path));
  r.emplace_back("safety_config", mpk::Value(m.safety_path));
  r.emplace_back(
      "safety_state",
      mpk::Value(std::string(safety::to_string(static_cast<safety::SafetyState>(m.state.load())))));
  r.emplace_back("fault_reason", mpk::Value(std::string(safety::to_string(
                                     static_cast<safety::FaultReason>(m.reason.load())))));
  r.emplace_back("motors_enabled", mpk::Value(motors_enabled_.load()));
  r.emplace_back("enable_blocked", mpk::Value(blocked_reason()));
  r.emplace_back("motor_feedback", mpk::Value(std::string(feedback_name(m.feedback.load()))));
  r.emplace_back("joints_without_feedback", mpk::Value(m.missing_feedback.load()));
  if (m.can) {
    r.emplace_back("feedback_timeout_ms", mpk::Value(m.feedback_timeout_ms));
    r.emplace_back("can_fault", mpk::Value(m.can_fault_text()));
    r.emplace_back("can_link", mpk::Value(m.can->link_detail()));
    r.emplace_back("can_record", mpk::Value(m.can->record_detail()));
  }
  r.emplace_back("frames", mpk::Value(m.frames.load()));
  r.emplace_back("fresh_frames", mpk::Value(m.fresh.load()));
  r.emplace_back("retarget_failures", mpk::Value(m.retarget_failures.load()));
  r.emplace_back("limited_frames", mpk::Value(m.limited.load()));
  return mpk::Value(std::move(r));
}

std::string RobotPath::summary() const {
  const Impl& m = *impl_;
  if (!m.rt) return "avatar only";
  std::string s = "robot " + m.robot_name + " safety " +
                  safety::to_string(static_cast<safety::SafetyState>(m.state.load())) +
                  (motors_enabled_.load() ? ", motors on" : ", motors off");
  if (const std::string b = blocked_reason(); !b.empty()) {
    s += ", MOTORS BLOCKED: " + b;
  } else if (m.feedback.load() == kFeedbackWaiting && m.missing_feedback.load() > 0) {
    s += ", waiting for motor feedback";
  }
  if (m.can && m.can->link_error() != 0 && m.can_fault.load() == kCanFaultNone)
    s += ", CAN link lost (" + transports::can::describe_link_error(m.can->link_error()) + ")";
  return s;
}

std::string RobotPath::blocked_reason() const {
  const Impl& m = *impl_;
  std::string s = m.enable_blocked;
  if (m.feedback.load() == kFeedbackTimedOut) {
    // The publisher thread stores feedback last, after the count and index it
    // describes.
    const int first = m.first_missing.load();
    const std::string who = first >= 0 && static_cast<size_t>(first) < m.names.size()
                                ? m.names[static_cast<size_t>(first)]
                                : "?";
    if (!s.empty()) s += "; ";
    s += "no CAN motor feedback from " + std::to_string(m.missing_feedback.load()) +
         " mapped joint(s) (first: " + who + ") within " +
         std::to_string(kFeedbackWaitNs / 1'000'000'000) +
         " s: start positions unknown, so motors stay disabled (check power, "
         "bus and reply ids, "
         "then restart)";
  }
  if (const std::string c = m.can_fault_text(); !c.empty()) {
    if (!s.empty()) s += "; ";
    s += c;
  }
  return s;
}

}  // namespace anim::engine
