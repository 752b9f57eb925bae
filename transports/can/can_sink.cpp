#include "transports/can/can_sink.hpp"

#include <cmath>
#include <cstdio>

namespace anim::transports::can {

CanSink::CanSink(CanSinkOptions opts)
    : opts_(std::move(opts)), recorder_(opts_.record_ring_frames) {
  const auto& cfg = opts_.config;
  for (std::size_t i = 0; i < cfg.buses.size(); ++i) {
    std::string spec = cfg.buses[i].second;
    for (const auto& [n, s] : opts_.bus_overrides)
      if (n == cfg.buses[i].first || (n.empty() && i == 0)) spec = s;
    bus_specs_.push_back(spec);
  }
  name_ = "can:";
  for (std::size_t i = 0; i < bus_specs_.size(); ++i) name_ += (i ? "," : "") + bus_specs_[i];
  feedback_ = std::make_unique<JointFeedback[]>(cfg.joints.size());
  saturations_ = std::make_unique<std::atomic<std::uint64_t>[]>(cfg.joints.size());
}

CanSink::~CanSink() { close(); }

Result<std::unique_ptr<CanSink>> make_can_sink(CanSinkOptions opts) {
  if (opts.config.joints.empty())
    return error(Errc::kInvalidArgument, "CAN sink: robot CAN config has no joints");
  return std::make_unique<CanSink>(std::move(opts));
}

Status CanSink::open() {
  if (open_) return Status::ok();
  buses_.clear();
  for (const auto& spec : bus_specs_) {
    auto b = open_bus(spec);
    if (!b) return error(b.status().code(), "CAN sink " + name_ + ": " + b.status().message());
    buses_.push_back(std::move(*b));
  }
  const auto& cfg = opts_.config;
  batch_.assign(buses_.size(), std::vector<CanFrame>(cfg.joints.size()));
  batch_len_.assign(buses_.size(), 0);
  frame_to_cfg_.reserve(256);
  if (!opts_.record_path.empty()) {
    std::vector<std::string> ifaces;
    for (const auto& b : buses_) ifaces.emplace_back(b->iface());
    if (auto st = recorder_.open(opts_.record_path, /*append=*/true, opts_.record_max_bytes,
                                 std::move(ifaces));
        !st)
      return st;
  }
  open_ = true;
  if (cfg.enable_on_open) send_all_special(MitSpecial::kEnter);
  return Status::ok();
}

std::size_t CanSink::flush_buses() noexcept {
  std::size_t dropped = 0;
  const bool record = recorder_.is_open();
  const std::int64_t t = record ? now_wall_ns() : 0;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    const std::size_t n = batch_len_[b];
    if (n == 0) continue;
    const std::span<const CanFrame> frames(batch_[b].data(), n);
    const std::size_t sent = buses_[b]->send(frames);
    dropped += n - sent;
    counters_.messages_sent.fetch_add(sent, std::memory_order_relaxed);
    counters_.bytes_sent.fetch_add(sent * 8, std::memory_order_relaxed);
    if (record)
      for (const auto& f : frames) recorder_.push(t, b, f);
    batch_len_[b] = 0;
  }
  update_link();
  return dropped;
}

void CanSink::update_link() noexcept {
  int err = 0, bus = -1;
  for (std::size_t b = 0; b < buses_.size() && err == 0; ++b)
    if (const int e = buses_[b]->link_error(); e != 0) {
      err = e;
      bus = static_cast<int>(b);
    }
  link_bus_.store(bus, std::memory_order_relaxed);
  link_errno_.store(err, std::memory_order_release);
  counters_.healthy.store(err == 0 && !bus_off_.load(std::memory_order_relaxed),
                          std::memory_order_relaxed);
}

SendResult CanSink::sent_or_dropped(std::size_t dropped) noexcept {
  if (dropped == 0) return counters_.count(SendResult::kSent);
  // Not a busy bus but a missing one: the frames went nowhere and will keep going nowhere.
  if (const int e = link_errno_.load(std::memory_order_relaxed); e != 0) {
    counters_.last_errno.store(e, std::memory_order_relaxed);
    return counters_.count(SendResult::kError);
  }
  return counters_.count(SendResult::kDropped);
}

void CanSink::send_all_special(MitSpecial s) noexcept {
  const auto& cfg = opts_.config;
  for (const auto& j : cfg.joints) batch_[j.bus][batch_len_[j.bus]++] = special_frame(j.can_id, s);
  flush_buses();
}

void CanSink::rebuild_map(const OutputFrame& f) noexcept {
  // Runs once per distinct joint-name list (the producer keeps one for the whole run).
  map_names_ = f.robot_joint_names.data();
  map_size_ = f.robot_joint_names.size();
  frame_to_cfg_.assign(map_size_, -1);
  for (std::size_t i = 0; i < map_size_; ++i)
    frame_to_cfg_[i] = opts_.config.joint_index(f.robot_joint_names[i]);
}

SendResult CanSink::send(const OutputFrame& f) noexcept {
  if (!open_) return SendResult::kClosed;
  const auto& cfg = opts_.config;
  if (f.has_flag(kFlagEstop)) {
    if (cfg.estop == EstopAction::kDisable) {
      if (estop_disabled_) return counters_.count(SendResult::kSkipped);
      estop_disabled_ = true;
      send_all_special(MitSpecial::kExit);
      return counters_.count(SendResult::kSent);
    }
    for (const auto& j : cfg.joints) {
      const MitCommand c{0.f, 0.f, 0.f, cfg.damping_kd, 0.f};
      batch_[j.bus][batch_len_[j.bus]++] = encode_command(j.can_id, c, j.ranges).frame;
    }
    return sent_or_dropped(flush_buses());
  }
  if (estop_disabled_) {
    // Leaving an e-stop with estop="disable": motors must be re-enabled before commands count.
    estop_disabled_ = false;
    send_all_special(MitSpecial::kEnter);
  }
  const std::size_t n = f.robot_joint_names.size();
  if (n == 0 || f.robot_position.size() != n) return counters_.count(SendResult::kSkipped);
  if (f.robot_joint_names.data() != map_names_ || n != map_size_) rebuild_map(f);
  auto at = [](std::span<const float> s, std::size_t i, float dflt) {
    return i < s.size() ? s[i] : dflt;
  };
  std::size_t mapped = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int ci = frame_to_cfg_[i];
    if (ci < 0) continue;
    const CanJointConfig& j = cfg.joints[static_cast<std::size_t>(ci)];
    const float kp = at(f.robot_kp, i, j.kp), kd = at(f.robot_kd, i, j.kd);
    MitCommand c = joint_to_motor(j, f.robot_position[i], at(f.robot_velocity, i, 0.f),
                                  at(f.robot_torque_ff, i, 0.f), kp, kd);
    if (!std::isfinite(c.p) || !std::isfinite(c.v) || !std::isfinite(c.t_ff) ||
        !std::isfinite(c.kp) || !std::isfinite(c.kd)) {
      nonfinite_.fetch_add(1, std::memory_order_relaxed);
      c = MitCommand{0.f, 0.f, 0.f, cfg.damping_kd, 0.f};
    }
    const EncodedCommand e = encode_command(j.can_id, c, j.ranges);
    if (e.saturated != 0) saturations_[ci].fetch_add(1, std::memory_order_relaxed);
    batch_[j.bus][batch_len_[j.bus]++] = e.frame;
    ++mapped;
  }
  if (mapped == 0) return counters_.count(SendResult::kSkipped);
  return sent_or_dropped(flush_buses());
}

void CanSink::poll() noexcept {
  if (!open_) return;
  const auto& cfg = opts_.config;
  bool any_off = false;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    CanBus& bus = *buses_[b];
    bus.flush();
    CanFrame f;
    RxMeta meta;
    for (int k = 0; k < 1024 && bus.receive(f, &meta); ++k) {
      if (f.error()) {
        counters_.record_error(0);
        continue;
      }
      const int ji = cfg.joint_for_reply(b, f);
      if (ji < 0) continue;
      const CanJointConfig& j = cfg.joints[static_cast<std::size_t>(ji)];
      const auto r = parse_reply(f, cfg.protocol, j.ranges);
      if (!r) continue;
      float q = 0, dq = 0, tau = 0;
      motor_to_joint(j, r->p, r->v, r->t, &q, &dq, &tau);
      JointFeedback& fb = feedback_[static_cast<std::size_t>(ji)];
      fb.position.store(q, std::memory_order_relaxed);
      fb.velocity.store(dq, std::memory_order_relaxed);
      fb.torque.store(tau, std::memory_order_relaxed);
      fb.temperature.store(r->temperature, std::memory_order_relaxed);
      fb.error.store(r->error, std::memory_order_relaxed);
      if (motor_error(cfg.protocol, r->error).fault) {
        fb.fault_code.store(r->error, std::memory_order_relaxed);
        fb.fault_replies.fetch_add(1, std::memory_order_release);
      }
      fb.t_mono_ns.store(meta.t_mono_ns, std::memory_order_relaxed);
      replies_.fetch_add(1, std::memory_order_relaxed);
    }
    if (bus.stats().bus_off) any_off = true;
  }
  bus_off_.store(any_off, std::memory_order_relaxed);
  update_link();  // bus.flush() above may have met the lost link first
}

std::string CanSink::link_detail() const {
  if (const int err = link_errno_.load(std::memory_order_acquire); err != 0) {
    const int b = link_bus_.load(std::memory_order_relaxed);
    const std::string spec = b >= 0 && static_cast<std::size_t>(b) < bus_specs_.size()
                                 ? bus_specs_[static_cast<std::size_t>(b)]
                                 : "?";
    return "link lost on " + spec + ": writes fail with " + describe_link_error(err) +
           ": the CAN interface is gone or down (USB-CAN adapter unplugged or re-enumerated, "
           "`ip link set down`), no motor gets commands; restart motiond once it is back";
  }
  if (bus_off_.load(std::memory_order_relaxed)) return "bus-off";
  return open_ ? "ok" : "closed";
}

std::string CanSink::record_detail() const {
  if (opts_.record_path.empty()) return "off";
  const CandumpRecorder::State r = recorder_.state();
  const std::string drops =
      r.ring_drops == 0 ? ""
                        : ", " + std::to_string(r.ring_drops) + " frame(s) dropped (queue full)";
  if (r.err != 0)
    return describe_candump_error(opts_.record_path, r.op, r.err) + " (" +
           std::to_string(r.lines_lost) + " lines lost" + drops + ")";
  std::string s = r.rotations == 0 ? "ok" : "ok, " + std::to_string(r.rotations) + " rotation(s)";
  return s + drops;
}

SinkStats CanSink::stats() const {
  SinkStats s = counters_.snapshot();
  s.detail = link_detail();
  if (recorder_.state().err != 0) s.detail += ", recording failed: " + record_detail();
  return s;
}

void CanSink::close() noexcept {
  if (!open_) return;
  if (opts_.config.disable_on_close) send_all_special(MitSpecial::kExit);
  if (auto st = recorder_.close(); !st)
    std::fprintf(stderr, "CAN sink %s: %s\n", name_.c_str(), st.message().c_str());
  buses_.clear();
  open_ = false;
}

}  // namespace anim::transports::can
