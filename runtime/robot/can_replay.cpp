#include "runtime/robot/can_replay.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/prctl.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>

#include "runtime/robot/bringup.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "transports/can/bus.hpp"

namespace anim::robot {
// The moved replay code speaks the CAN transport's types unqualified, as it did inside it.
using namespace transports;
using namespace transports::can;
namespace {

void sleep_until_mono(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

// Waits until `due` on CLOCK_MONOTONIC. A plain clock_nanosleep to the due time wakes late:
// timer slack (50 us by default for SCHED_OTHER threads) plus the scheduler / VM wake-up
// latency, measured on the shared CI VM at p50 0.1 ms, p99 4 ms, max 12 ms, which alone breaks
// the 1 ms inter-frame budget. So sleep only until `spin_ns` before the due time and busy-wait
// the rest on the clock. The spin is bounded: at most spin_ns of CPU per frame, and none when
// the sleep already overshot; spin_ns = 0 (the choice without real-time priority, see
// ReplayOptions::spin_us) only sleeps. Long gaps are slept in chunks so a stop request is seen
// within ~50 ms. Also measures how much CPU time the thread demonstrably lost to the OS /
// hypervisor around the due time (woken after it, or a clock jump while spinning), see
// ReplayReport.
struct WaitResult {
  bool stopped = false;
  std::int64_t lost_ns = 0;
  std::int64_t woke_ns = 0;  // when the wait returned
};

WaitResult wait_until_mono(std::int64_t due, std::int64_t spin_ns, const std::atomic<bool>* stop) {
  constexpr std::int64_t kChunkNs = 50'000'000;
  WaitResult r;
  std::int64_t now = now_mono_ns();
  for (;;) {
    if (stop != nullptr && stop->load(std::memory_order_relaxed)) {
      r.stopped = true;
      return r;
    }
    const std::int64_t wake = due - spin_ns;
    if (now >= wake) break;
    sleep_until_mono(std::min(wake, now + kChunkNs));
    now = now_mono_ns();
  }
  r.lost_ns = std::max<std::int64_t>(0, now - due);
  std::int64_t prev = now;
  while (now < due) {
    cpu_relax();
    now = now_mono_ns();
    r.lost_ns = std::max(r.lost_ns, now - prev);  // a gap between two reads: descheduled
    prev = now;
  }
  r.woke_ns = now;
  return r;
}

// Minimal timer slack for the replay thread (restored afterwards): with the default 50 us the
// kernel may coalesce our wake-up that much later, eating into the spin window. SCHED_FIFO
// threads ignore slack, but the SCHED_OTHER fallback does not.
struct TimerSlackScope {
  int old = -1;
  TimerSlackScope() {
    old = ::prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
    if (old >= 0) ::prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
  }
  ~TimerSlackScope() {
    if (old > 0) ::prctl(PR_SET_TIMERSLACK, static_cast<unsigned long>(old), 0, 0, 0);
  }
  TimerSlackScope(const TimerSlackScope&) = delete;
  TimerSlackScope& operator=(const TimerSlackScope&) = delete;
};

// Per log entry: which bus it goes to and what it is for the robot.
struct Plan {
  int bus = -1;    // index into buses, -1 = not replayed
  int joint = -1;  // robot joint (config index) for MIT commands
  int cycle = -1;  // command cycle index (safety update), -1 if none
  bool special = false;
  MitCommand cmd;  // decoded command (joint targets converted later)
};

// Which bus of the robot config a log interface belongs to: the only bus, or the one whose name
// or interface part ("sim:legs?.." -> legs, "socketcan:can0" -> can0) equals the log's iface.
int config_bus_for_iface(const RobotCanConfig& r, const std::string& iface) {
  if (r.buses.size() == 1) return 0;
  for (std::size_t b = 0; b < r.buses.size(); ++b) {
    std::string_view spec = r.buses[b].second;
    if (const auto c = spec.find(':'); c != std::string_view::npos) spec = spec.substr(c + 1);
    spec = spec.substr(0, spec.find('?'));
    if (r.buses[b].first == iface || spec == iface) return static_cast<int>(b);
  }
  return -1;
}

std::string hz(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// The candump replay's own motor feedback: it sends frames itself (no CAN Sink), so it asks
// every motor the log drives for its state on the raw buses and reads the replies, so the
// limiter can start where the robot is instead of at the file's first pose. The probe is what
// the CAN Sink sends when it opens: enter-motor-mode with enable_on_open (the firmware then
// holds zero gains: nothing moves), else a damping command; MIT firmware answers both. poll()
// repeats it every 50 ms because a single frame or reply may be lost. `on[j][d]`: joint j (robot
// config order) is commanded on destination bus d. Indexed in the safety layer's order for the
// bring-up (safety_to_joint: robot config joint of each safety joint, -1 = none).
class ProbeFeedback final : public MotorFeedback {
 public:
  ProbeFeedback(const std::vector<std::unique_ptr<CanBus>>& buses, const RobotCanConfig& r,
                const std::vector<std::vector<char>>& on, const std::vector<int>& safety_to_joint)
      : buses_(buses), r_(r), on_(on), safety_to_joint_(safety_to_joint) {
    const std::size_t nj = r.joints.size();
    have_.assign(nj, 0);
    driven_.assign(nj, 0);
    q_.assign(nj, 0.f);
    cbs_.resize(buses.size());
    for (std::size_t j = 0; j < nj; ++j) {
      for (std::size_t d = 0; d < buses.size(); ++d) {
        if (!on[j][d]) continue;
        driven_[j] = 1;
        auto& v = cbs_[d];
        if (std::find(v.begin(), v.end(), r.joints[j].bus) == v.end()) v.push_back(r.joints[j].bus);
      }
    }
  }
  std::size_t size() const noexcept override { return safety_to_joint_.size(); }
  bool has_motor(std::size_t k) const noexcept override {
    const int j = safety_to_joint_[k];
    return j >= 0 && driven_[static_cast<std::size_t>(j)] != 0;
  }
  bool position(std::size_t k, double* q) const noexcept override {
    if (!has_motor(k)) return false;
    const auto j = static_cast<std::size_t>(safety_to_joint_[k]);
    if (!have_[j]) return false;
    *q = q_[j];
    return true;
  }
  // Robot config joint j is driven by the log and has not answered.
  bool silent(std::size_t j) const { return driven_[j] && !have_[j]; }

  void poll() {
    constexpr std::int64_t kReprobeNs = 50'000'000;
    const std::size_t nj = r_.joints.size();
    if (const std::int64_t now = now_mono_ns(); now >= next_probe_) {
      for (std::size_t d = 0; d < buses_.size(); ++d) {
        batch_.clear();
        for (std::size_t j = 0; j < nj; ++j) {
          if (!on_[j][d] || have_[j]) continue;
          const CanJointConfig& jc = r_.joints[j];
          batch_.push_back(
              r_.enable_on_open
                  ? special_frame(jc.can_id, MitSpecial::kEnter)
                  : encode_command(jc.can_id, {0.f, 0.f, 0.f, r_.damping_kd, 0.f}, jc.ranges)
                        .frame);
        }
        if (!batch_.empty()) buses_[d]->send(batch_);
      }
      next_probe_ = now + kReprobeNs;
    }
    for (std::size_t d = 0; d < buses_.size(); ++d) {
      buses_[d]->wait(std::chrono::microseconds(1000 / static_cast<int>(buses_.size()) + 1));
      CanFrame f;
      while (buses_[d]->receive(f, nullptr)) {
        if (f.error()) continue;
        for (const std::size_t cb : cbs_[d]) {
          const int ji = r_.joint_for_reply(cb, f);
          if (ji < 0 || !on_[static_cast<std::size_t>(ji)][d]) continue;
          const auto ju = static_cast<std::size_t>(ji);
          const auto rep = parse_reply(f, r_.protocol, r_.joints[ju].ranges);
          if (!rep) continue;
          motor_to_joint(r_.joints[ju], rep->p, 0.f, 0.f, &q_[ju], nullptr, nullptr);
          have_[ju] = 1;
          break;
        }
      }
    }
  }

 private:
  const std::vector<std::unique_ptr<CanBus>>& buses_;
  const RobotCanConfig& r_;
  const std::vector<std::vector<char>>& on_;
  const std::vector<int>& safety_to_joint_;
  std::vector<char> have_, driven_;
  std::vector<float> q_;
  std::vector<std::vector<std::size_t>> cbs_;  // config buses driven on each bus
  std::vector<CanFrame> batch_;
  std::int64_t next_probe_ = 0;
};

// Names the driven joints that never answered, for the error.
Status silent_error(const ProbeFeedback& fb, const std::vector<std::string>& specs,
                    const RobotCanConfig& r, const std::vector<std::vector<char>>& on,
                    int timeout_ms) {
  std::string silent;
  for (std::size_t j = 0; j < r.joints.size(); ++j) {
    if (!fb.silent(j)) continue;
    std::string where;
    for (std::size_t d = 0; d < specs.size(); ++d)
      if (on[j][d]) where = specs[d];
    silent += (silent.empty() ? "'" : ", '") + r.joints[j].name + "' (" + where + ")";
  }
  return error(Errc::kUnavailable,
               "replay: no feedback within " + std::to_string(timeout_ms) + " ms from joint(s) " +
                   silent +
                   "; the limiter must start where the robot is, so nothing was replayed (are the "
                   "motors powered and on that bus?)");
}

}  // namespace

double command_rate_hz(const std::vector<LogEntry>& log, const RobotCanConfig& robot) {
  std::vector<std::int64_t> starts;
  std::vector<bool> seen(robot.joints.size(), false);
  for (const auto& e : log) {
    if (e.frame.fd || e.frame.error() || as_special(e.frame)) continue;
    const int cb = config_bus_for_iface(robot, e.iface);
    if (cb < 0) continue;
    const int j = robot.joint_for_command(static_cast<std::size_t>(cb), e.frame.arbitration_id());
    if (j < 0 || e.frame.len != 8) continue;
    if (starts.empty() || seen[static_cast<std::size_t>(j)]) {
      std::fill(seen.begin(), seen.end(), false);
      starts.push_back(e.t_ns);
    }
    seen[static_cast<std::size_t>(j)] = true;
  }
  if (starts.size() < 2) return 0.0;
  std::vector<std::int64_t> d;
  for (std::size_t i = 1; i < starts.size(); ++i) d.push_back(starts[i] - starts[i - 1]);
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  const std::int64_t med = d[d.size() / 2];
  return med > 0 ? 1e9 / static_cast<double>(med) : 0.0;
}

double replay_cycle_rate_hz(const std::vector<LogEntry>& log, const RobotCanConfig& robot,
                            const ReplayOptions& o) {
  if (o.ignore_timestamps) return o.gap_ms > 0 ? 1000.0 / o.gap_ms : 0.0;
  return command_rate_hz(log, robot) * o.speed;
}

namespace {
// Raises the calling thread to SCHED_FIFO for the replay if allowed; restores on destruction.
struct RealtimeScope {
  bool active = false;
  int old_policy = SCHED_OTHER;
  sched_param old_param{};
  explicit RealtimeScope(bool want) {
    if (!want) return;
    if (pthread_getschedparam(pthread_self(), &old_policy, &old_param) != 0) return;
    sched_param p{};
    p.sched_priority = 50;
    active = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p) == 0;
  }
  ~RealtimeScope() {
    if (active) pthread_setschedparam(pthread_self(), old_policy, &old_param);
  }
};
}  // namespace

namespace {

// Refuses what the replay cannot honour, before anything is opened.
Status check_options(const std::vector<LogEntry>& log, const ReplayOptions& o) {
  if (!(o.speed > 0.0)) return error(Errc::kInvalidArgument, "replay: speed must be > 0");
  if (o.spin_us < -1) return error(Errc::kInvalidArgument, "replay: spin_us must be >= -1");
  if (o.to.empty() && o.map.empty())
    return error(Errc::kInvalidArgument,
                 "replay: no destination (give --to BUS or a DST=SRC mapping)");
  if (!o.raw && (o.robot == nullptr || o.safety == nullptr))
    return error(Errc::kInvalidArgument,
                 "replay: robot CAN config and safety layer required (or raw replay explicitly)");
  if (!o.raw) {
    if (o.ignore_timestamps && !(o.gap_ms > 0.0))
      return error(Errc::kInvalidArgument,
                   "replay: -t through the safety layer needs a gap > 0 ms: the gap is the time "
                   "between command cycles and so the limiter's step");
    // The limits hold per limiter step; they hold on the motors only if a step is the real
    // time between two sent cycles. A layer at another rate scales the velocity, acceleration
    // and jerk the motors see by the rate ratio, its square and its cube.
    const double want = replay_cycle_rate_hz(log, *o.robot, o);
    const double have = o.safety->params().rate_hz;
    if (want > 0.0 && std::abs(have - want) > 1e-9 * want) {
      const std::string how = o.ignore_timestamps ? "one cycle per -g " + hz(o.gap_ms) + " ms"
                                                  : "log " + hz(command_rate_hz(log, *o.robot)) +
                                                        " Hz x speed " + hz(o.speed);
      return error(Errc::kInvalidArgument,
                   "replay: the safety layer runs at " + hz(have) +
                       " Hz but command cycles go out at " + hz(want) + " Hz (" + how +
                       "); configure it with rate_hz = " + hz(want) +
                       " (replay_cycle_rate_hz) so that each limiter step is the real time "
                       "between two cycles");
    }
  }
  return Status::ok();
}

// Which destination bus each log entry goes to (-1: not replayed); `specs` gets the buses.
std::vector<Plan> route(const std::vector<LogEntry>& log, const ReplayOptions& o,
                        std::vector<std::string>& specs) {
  auto spec_index = [&](const std::string& s) {
    auto it = std::find(specs.begin(), specs.end(), s);
    if (it != specs.end()) return static_cast<int>(it - specs.begin());
    specs.push_back(s);
    return static_cast<int>(specs.size() - 1);
  };
  std::vector<Plan> plan(log.size());
  for (std::size_t i = 0; i < log.size(); ++i) {
    const auto& e = log[i];
    int b = -1;
    if (o.map.empty()) {
      b = spec_index(o.to);
    } else {
      for (const auto& [dst, src] : o.map)
        if (src == e.iface) b = spec_index(dst);
    }
    plan[i].bus = b;
  }
  return plan;
}

// What the robot makes of the log: every MIT command decoded into a joint target and grouped
// into command cycles (a cycle ends when a joint id repeats), one safety update each, and the
// robot config's joints matched to the safety layer's by name.
struct Cycles {
  std::vector<std::vector<float>> targets;  // joint-space positions per cycle
  std::vector<std::int64_t> t;              // log time of each cycle's first command
  std::size_t nj = 0;                       // joints of the robot CAN config
  std::vector<int> safety_to_joint, joint_to_safety;
};

Status plan_cycles(const std::vector<LogEntry>& log, const ReplayOptions& o,
                   std::vector<Plan>& plan, Cycles& cy) {
  const RobotCanConfig& r = *o.robot;
  const std::size_t nj = cy.nj = r.joints.size();
  const auto& sj = o.safety->params().joints;
  cy.safety_to_joint.assign(sj.size(), -1);
  cy.joint_to_safety.assign(nj, -1);
  for (std::size_t k = 0; k < sj.size(); ++k) {
    const int j = r.joint_index(sj[k].name);
    cy.safety_to_joint[k] = j;
    if (j >= 0) cy.joint_to_safety[static_cast<std::size_t>(j)] = static_cast<int>(k);
  }
  for (std::size_t j = 0; j < nj; ++j)
    if (cy.joint_to_safety[j] < 0)
      return error(Errc::kInvalidArgument, "replay: joint '" + r.joints[j].name + "' of " +
                                               r.source + " has no safety limits");
  std::vector<float> current(nj, NAN);
  std::vector<bool> seen(nj, false);
  for (std::size_t i = 0; i < log.size(); ++i) {
    Plan& p = plan[i];
    if (p.bus < 0) continue;
    const CanFrame& f = log[i].frame;
    const int cb = config_bus_for_iface(r, log[i].iface);
    const int j = (cb < 0 || f.fd || f.error() || f.rtr())
                      ? -1
                      : r.joint_for_command(static_cast<std::size_t>(cb), f.arbitration_id());
    if (j < 0) {
      if (!o.pass_other) p.bus = -1;
      continue;
    }
    if (auto s = as_special(f)) {
      p.special = true;
      if (*s == MitSpecial::kSetZero) p.bus = -1;  // never re-zero a robot from a file
      continue;
    }
    auto c = decode_command(f, r.joints[static_cast<std::size_t>(j)].ranges);
    if (!c) {
      p.bus = -1;
      continue;
    }
    p.joint = j;
    p.cmd = *c;
    if (cy.targets.empty() || seen[static_cast<std::size_t>(j)]) {
      std::fill(seen.begin(), seen.end(), false);
      cy.targets.push_back(current);
      cy.t.push_back(log[i].t_ns);
    }
    seen[static_cast<std::size_t>(j)] = true;
    float q = 0;
    motor_to_joint(r.joints[static_cast<std::size_t>(j)], c->p, 0, 0, &q, nullptr, nullptr);
    current[static_cast<std::size_t>(j)] = q;
    cy.targets.back()[static_cast<std::size_t>(j)] = q;
    p.cycle = static_cast<int>(cy.targets.size() - 1);
  }
  // Joints not yet commanded in early cycles take their first commanded value.
  for (std::size_t j = 0; j < nj; ++j) {
    float first = NAN;
    for (const auto& ct : cy.targets)
      if (std::isfinite(ct[j])) {
        first = ct[j];
        break;
      }
    for (auto& ct : cy.targets) {
      if (std::isfinite(ct[j])) break;
      ct[j] = std::isfinite(first) ? first : 0.f;
    }
  }
  return Status::ok();
}

// Send times relative to the loop start. Raw: canplayer's (log time / speed, backward jumps
// re-sync; or one frame per gap with -t). Through safety, cycle c goes out at exactly
// c / rate after the first one, whatever the log's spacing (uneven gaps would otherwise move
// the motors faster than the limiter allows); the other frames keep their offset from the
// cycle before them, but never later than the next cycle's slot (order is kept).
std::vector<std::int64_t> send_offsets(const std::vector<LogEntry>& log, const ReplayOptions& o,
                                       const std::vector<Plan>& plan, const Cycles& cy, bool grid,
                                       double grid_ns, std::size_t* first_cycle_entry) {
  std::vector<std::int64_t> off(log.size(), 0);
  {
    std::int64_t acc = 0;
    const auto gap_ns = static_cast<std::int64_t>(o.gap_ms * 1e6);
    for (std::size_t i = 1; i < log.size(); ++i) {
      if (o.ignore_timestamps) {
        acc += gap_ns;
      } else {
        const std::int64_t d = std::max<std::int64_t>(0, log[i].t_ns - log[i - 1].t_ns);
        acc += static_cast<std::int64_t>(static_cast<double>(d) / o.speed);
      }
      off[i] = acc;
    }
  }
  if (grid) {
    int seg = -1;
    std::int64_t base = 0, seg_off = 0, prev = 0;
    auto slot = [&](int c) {
      return base + static_cast<std::int64_t>(std::llround(static_cast<double>(c) * grid_ns));
    };
    for (std::size_t i = 0; i < log.size(); ++i) {
      const int c = plan[i].cycle;
      std::int64_t v = off[i];
      if (c >= 0 && c != seg) {
        if (seg < 0) {
          base = off[i];
          *first_cycle_entry = i;
        }
        seg = c;
        v = seg_off = slot(c);
      } else if (seg >= 0) {
        const std::int64_t in_seg =
            o.ignore_timestamps
                ? 0
                : static_cast<std::int64_t>(
                      static_cast<double>(std::max<std::int64_t>(0, log[i].t_ns - cy.t[seg])) /
                      o.speed);
        v = std::min(seg_off + in_seg, slot(seg + 1));
      }
      v = std::max(v, prev);
      off[i] = prev = v;
    }
  }
  return off;
}

Result<std::vector<std::unique_ptr<CanBus>>> open_buses(const std::vector<std::string>& specs) {
  std::vector<std::unique_ptr<CanBus>> buses;
  for (const auto& s : specs) {
    auto b = open_bus(s);
    if (!b) return error(b.status().code(), "replay: " + b.status().message());
    buses.push_back(std::move(*b));
  }
  return buses;
}

// Start the limiter where the motors are: starting at the recorded first pose would command
// a step from wherever the robot stands to it. Joints the log never commands are never
// sent a frame; they start at their first (or zero) target. `stopped`: the stop flag ended the
// wait (nothing was started).
Status start_at_feedback(const std::vector<std::unique_ptr<CanBus>>& buses,
                         const std::vector<std::string>& specs, const ReplayOptions& o,
                         const std::vector<Plan>& plan, const Cycles& cy,
                         std::vector<double>& safety_targets, ReplayReport& rep, bool* stopped) {
  *stopped = false;
  const RobotCanConfig& r = *o.robot;
  std::vector<std::vector<char>> on(cy.nj, std::vector<char>(buses.size(), 0));
  for (const Plan& p : plan)
    if (p.joint >= 0 && p.bus >= 0)
      on[static_cast<std::size_t>(p.joint)][static_cast<std::size_t>(p.bus)] = 1;
  ProbeFeedback fb(buses, r, on, cy.safety_to_joint);
  const bool heard = wait_for_feedback(
      fb, [&] { fb.poll(); }, o.feedback_timeout_ms, 0, o.stop);
  if (!heard) {
    *stopped = o.stop != nullptr && o.stop->load();
    if (*stopped) return Status::ok();
    return silent_error(fb, specs, r, on, o.feedback_timeout_ms);
  }
  // Joints the log never commands start at their first (or zero) target.
  for (std::size_t k = 0; k < safety_targets.size(); ++k) {
    const int j = cy.safety_to_joint[k];
    safety_targets[k] = j >= 0 ? cy.targets.front()[static_cast<std::size_t>(j)] : 0.0;
  }
  BringUp bringup;
  bringup.configure(safety_targets.size(), -1);
  Status st;
  if (bringup.try_start(*o.safety, fb, safety_targets.data(), now_mono_ns(), true, &st) !=
      BringUp::Phase::kStarted)
    return error(st.code(), "replay: safety layer: " + st.message());
  rep.joints_from_feedback = bringup.from_feedback();
  return Status::ok();
}

// The limited output of the current command cycle, in robot config joint order.
struct CycleOutput {
  std::vector<float> pos, vel;
  bool motors_enabled = false;
};

// New robot frame: one safety update per command cycle (t: the replay's own clock).
void update_cycle(const ReplayOptions& o, const Cycles& cy, int cycle, double t,
                  std::vector<double>& safety_targets, CycleOutput& cur, ReplayReport& rep) {
  const auto& tg = cy.targets[static_cast<std::size_t>(cycle)];
  for (std::size_t k = 0; k < safety_targets.size(); ++k) {
    const int j = cy.safety_to_joint[k];
    safety_targets[k] = j >= 0 ? tg[static_cast<std::size_t>(j)] : NAN;
  }
  const auto out = o.safety->update(safety_targets.data(), safety_targets.size(), t);
  cur.motors_enabled = out.motors_enabled();
  bool changed = false;
  for (std::size_t j = 0; j < cy.nj; ++j) {
    const auto k = static_cast<std::size_t>(cy.joint_to_safety[j]);
    cur.pos[j] = static_cast<float>(out.positions[k]);
    cur.vel[j] = static_cast<float>(out.velocities[k]);
    if (std::abs(out.positions[k] - safety_targets[k]) > 1e-6) changed = true;
  }
  ++rep.cycles;
  if (changed) ++rep.cycles_limited;
}

// What goes out for one MIT command of the cycle: the limited target while the layer enables
// the motors, a damping command otherwise.
CanFrame command_frame(const ReplayOptions& o, const Cycles& cy, const Plan& p,
                       const CycleOutput& cur, ReplayReport& rep) {
  const auto ju = static_cast<std::size_t>(p.joint);
  const CanJointConfig& jc = o.robot->joints[ju];
  MitCommand c;
  if (cur.motors_enabled) {
    c = joint_to_motor(jc, cur.pos[ju], cur.vel[ju], 0.f, p.cmd.kp, p.cmd.kd);
    // Feed-forward torque from the file is bounded by the joint's effort limit. Without
    // one it is dropped rather than passed on: nothing then bounds it below the motor's
    // full range, and it was recorded for the unlimited trajectory at the recording's
    // timing, not for the one going out. Position tracking works without it.
    float tff = 0.f;
    const auto& lim = o.safety->params().joints[static_cast<std::size_t>(cy.joint_to_safety[ju])];
    if (lim.has_effort_limits) {
      const auto e = static_cast<float>(lim.max_effort);
      tff = std::clamp(p.cmd.t_ff, -e, e);
    }
    c.t_ff = tff;
  } else {
    c = MitCommand{0.f, 0.f, 0.f, o.robot->damping_kd, 0.f};
    ++rep.damping_frames;
  }
  return encode_command(jc.can_id, c, jc.ranges).frame;
}

// Everything the replay works out from the log and the options before a bus is opened.
struct Schedule {
  std::vector<std::string> specs;  // destination bus of each Plan::bus
  std::vector<Plan> plan;
  Cycles cy;
  bool grid = false;  // through safety: command cycles on the limiter's grid
  double rate = 0.0;  // the limiter's rate in Hz (0: raw)
  double grid_ns = 0.0;
  std::size_t first_cycle_entry = 0;
  std::vector<std::int64_t> off;  // send times relative to the loop start
};

Status make_schedule(const std::vector<LogEntry>& log, const ReplayOptions& o, Schedule& s,
                     ReplayReport& rep) {
  if (Status st = check_options(log, o); !st) return st;
  s.plan = route(log, o, s.specs);
  if (!o.raw) {
    if (Status st = plan_cycles(log, o, s.plan, s.cy); !st) return st;
    rep.rate_hz = command_rate_hz(log, *o.robot);
  }
  s.grid = !o.raw && !s.cy.targets.empty();
  s.rate = s.grid ? o.safety->params().rate_hz : 0.0;
  s.grid_ns = s.grid ? 1e9 / s.rate : 0.0;
  rep.cycle_rate_hz = s.rate;
  s.off = send_offsets(log, o, s.plan, s.cy, s.grid, s.grid_ns, &s.first_cycle_entry);
  return Status::ok();
}

// The send loop: every log entry at its time, each command cycle through the safety layer,
// with the timing measured into the report.
class Player {
 public:
  Player(const std::vector<LogEntry>& log, const ReplayOptions& o, const Schedule& s,
         const std::vector<std::unique_ptr<CanBus>>& buses, std::vector<double>& safety_targets,
         ReplayReport& rep, std::int64_t spin_ns)
      : log_(log),
        o_(o),
        s_(s),
        buses_(buses),
        safety_targets_(safety_targets),
        rep_(rep),
        spin_ns_(spin_ns),
        dt_cycle_(s.grid ? 1.0 / s.rate : 0.0) {
    cur_.pos.assign(s.cy.nj, 0.f);
    cur_.vel.assign(s.cy.nj, 0.f);
  }

  // Plays the log once; false when the stop flag ended it.
  bool play(int loop) {
    // Through safety the next loop's first cycle takes the slot after the previous loop's last.
    const std::int64_t start =
        s_.grid && loop > 0 ? next_cycle_min_ - s_.off[s_.first_cycle_entry] : now_mono_ns();
    std::int64_t shift = 0;
    last_cycle_ = -1;
    for (std::size_t i = 0; i < log_.size(); ++i) {
      if (o_.stop != nullptr && o_.stop->load()) return false;
      if (loop == 0) ++rep_.frames_in;
      if (!send_entry(i, loop, start, shift)) return false;
    }
    return true;
  }

  double mean_late_us() const { return late_n_ ? late_sum_ / static_cast<double>(late_n_) : 0.0; }

 private:
  // Entry i at its scheduled time (false: the stop flag ended the wait).
  bool send_entry(std::size_t i, int loop, std::int64_t start, std::int64_t& shift) {
    std::int64_t sched = std::max(start + s_.off[i] + shift, prev_sched_);
    const Plan& p = s_.plan[i];
    if (p.bus < 0) {
      ++rep_.frames_filtered;
      return true;
    }
    CanFrame f = log_[i].frame;
    bool cycle_start = false;
    if (!o_.raw && p.cycle >= 0) {
      if (p.cycle != last_cycle_) {
        // New robot frame: one safety update per command cycle.
        cycle_start = true;
        if (sched < next_cycle_min_) {
          shift += next_cycle_min_ - sched;
          sched = next_cycle_min_;
        }
        last_cycle_ = p.cycle;
        t_safety_ += dt_cycle_;
        update_cycle(o_, s_.cy, p.cycle, t_safety_, safety_targets_, cur_, rep_);
      }
      f = command_frame(o_, s_.cy, p, cur_, rep_);
    }
    prev_sched_ = sched;
    const WaitResult w = wait_until_mono(sched, spin_ns_, o_.stop);
    if (w.stopped) return false;
    send_timed(p, f, w, sched, cycle_start, loop);
    return true;
  }

  // Sends f now (the wait woke at w.woke_ns) and counts its lateness and stalls.
  void send_timed(const Plan& p, const CanFrame& f, const WaitResult& w, std::int64_t sched,
                  bool cycle_start, int loop) {
    const std::int64_t now = w.woke_ns;
    if (cycle_start) next_cycle_min_ = now + static_cast<std::int64_t>(std::llround(s_.grid_ns));
    const double late_us = static_cast<double>(now - sched) / 1000.0;
    rep_.max_late_us = std::max(rep_.max_late_us, late_us);
    late_sum_ += late_us;
    ++late_n_;
    if (loop == 0) {
      rep_.send_mono_ns.push_back(now);
      rep_.sched_mono_ns.push_back(sched);
    }
    if (buses_[static_cast<std::size_t>(p.bus)]->send(f) == 1)
      ++rep_.frames_sent;
    else
      ++rep_.frames_not_sent;
    // A send that took this long was descheduled too (a sendto() takes a few microseconds).
    const std::int64_t lost = std::max(w.lost_ns, now_mono_ns() - now);
    if (lost > kStallNs) ++rep_.frames_stalled;
    rep_.max_stall_us = std::max(rep_.max_stall_us, static_cast<double>(lost) / 1000.0);
    if (loop == 0) rep_.stall_ns.push_back(lost);
  }

  const std::vector<LogEntry>& log_;
  const ReplayOptions& o_;
  const Schedule& s_;
  const std::vector<std::unique_ptr<CanBus>>& buses_;
  std::vector<double>& safety_targets_;
  ReplayReport& rep_;
  const std::int64_t spin_ns_;
  const double dt_cycle_;
  CycleOutput cur_;
  double late_sum_ = 0;
  std::uint64_t late_n_ = 0;
  double t_safety_ = 0.0;  // seconds on the replay's own clock, strictly increasing across loops
  int last_cycle_ = -1;
  // A cycle never goes out sooner than one step after the previous one was actually sent: when
  // the thread was late, the rest of the schedule moves back instead of catching up (a burst of
  // cycles would move the motors faster than the limits).
  std::int64_t next_cycle_min_ = std::numeric_limits<std::int64_t>::min();
  std::int64_t prev_sched_ = std::numeric_limits<std::int64_t>::min();
};

}  // namespace

Result<ReplayReport> replay_log(const std::vector<LogEntry>& log, const ReplayOptions& o) {
  ReplayReport rep;
  Schedule s;
  if (Status st = make_schedule(log, o, s, rep); !st) return st;

  auto opened = open_buses(s.specs);
  if (!opened) return opened.status();
  const std::vector<std::unique_ptr<CanBus>> buses = std::move(*opened);
  // The e-stop before anything is sent (the feedback probe included), as the daemon does.
  if (!o.raw)
    if (Status st = attach_estop(*o.safety, o.estop, o.enable, "replay", ""); !st) return st;
  std::vector<double> safety_targets(o.safety ? o.safety->size() : 0, 0.0);
  if (s.grid && o.safety->state() == anim::safety::SafetyState::kDisabled) {
    bool stopped = false;
    if (Status st =
            start_at_feedback(buses, s.specs, o, s.plan, s.cy, safety_targets, rep, &stopped);
        !st)
      return st;
    if (stopped) return rep;
  }

  RealtimeScope rt(o.realtime);
  rep.realtime = rt.active;
  rep.spin_us = o.spin_us >= 0 ? o.spin_us : (rt.active ? 2000 : 0);
  const std::int64_t spin_ns = static_cast<std::int64_t>(rep.spin_us) * 1000;
  TimerSlackScope slack;
  Player player(log, o, s, buses, safety_targets, rep, spin_ns);
  for (int loop = 0; o.loops <= 0 || loop < o.loops; ++loop) {
    if (!player.play(loop)) break;
    if (o.stop != nullptr && o.stop->load()) break;
    if (o.loops > 0 && loop + 1 >= o.loops) break;  // no gap after the last loop
    if (s.grid) continue;  // a pause would make the limiter's next step longer than it thinks
    if (wait_until_mono(now_mono_ns() + static_cast<std::int64_t>(o.gap_ms * 1e6), 0, o.stop)
            .stopped)
      break;
  }
  rep.mean_late_us = player.mean_late_us();
  if (o.safety != nullptr) rep.safety_state = anim::safety::to_string(o.safety->state());
  return rep;
}

}  // namespace anim::robot
