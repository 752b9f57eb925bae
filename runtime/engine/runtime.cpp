#include "runtime/engine/runtime.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <thread>

#include "retarget/robot/robot_model.hpp"
#include "runtime/core/clock.hpp"
#include "runtime/engine/model_generator.hpp"
#include "runtime/engine/reload_diff.hpp"
#include "runtime/stream/fake_generator.hpp"
#include "transports/foxglove/json_writer.hpp"
#include "transports/msgpack/command_codec.hpp"

namespace anim::engine {
namespace {

mpk::Value strings(const std::vector<std::string>& v) {
  mpk::Array a;
  for (const auto& s : v) a.emplace_back(s);
  return a;
}

mpk::StatusSegment segment_status(const stream::Segment& s) {
  return {s.id, s.text, static_cast<int64_t>(s.start),
          s.end ? std::optional<int64_t>(static_cast<int64_t>(*s.end)) : std::nullopt, s.idle};
}

}  // namespace

uint64_t resident_bytes() {
  FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0;
  unsigned long size = 0, rss = 0;
  const int n = std::fscanf(f, "%lu %lu", &size, &rss);
  std::fclose(f);
  return n == 2 ? static_cast<uint64_t>(rss) * static_cast<uint64_t>(sysconf(_SC_PAGESIZE)) : 0;
}

namespace {

Result<std::unique_ptr<stream::WindowGenerator>> make_generator(const RuntimeParams& p) {
  if (p.model.fake) {
    stream::FakeGeneratorParams fp;
    fp.delay_ms_per_frame = p.model.fake_delay_ms_per_frame;
    return stream::make_fake_generator(fp);
  }
  return make_model_generator(p.model);
}

// The idle action must be something the text front-end accepts, or every idle cycle fails.
Status check_idle_text(stream::WindowGenerator& gen, const std::string& idle_text) {
  if (auto u = gen.understand(idle_text); !u)
    return error(Errc::kInvalidArgument, "[stream] idle_text \"" + idle_text +
                                             "\" is not accepted by the model: " + u.message());
  return Status::ok();
}

// A window cannot take more steps than the model has; refused at start, not per window.
Status check_steps(const stream::WindowGenerator& gen, const stream::StreamParams& s) {
  const int most = gen.max_steps();
  if (s.steps > most)
    return error(Errc::kInvalidArgument, "[stream] steps " + std::to_string(s.steps) +
                                             " exceeds the model's diffusion_steps " +
                                             std::to_string(most));
  return Status::ok();
}

}  // namespace

Result<std::string> Runtime::check(const RuntimeParams& p) {
  auto gen = make_generator(p);
  if (!gen) return gen.status();
  if (Status st = check_idle_text(**gen, p.stream.idle_text); !st) return st;
  if (Status st = check_steps(**gen, p.stream); !st) return st;
  std::string what = (*gen)->describe();
  if (p.robot.enabled()) {
    auto rp = RobotPath::create(p.robot, (*gen)->skeleton(), p.publish.rate_hz,
                                RobotPath::Mode::kCheckOnly);
    if (!rp) return rp.status();
    if (!p.robot.retarget.empty())
      what += "; robot " + p.robot.retarget + ", safety " + p.robot.safety;
    if (p.robot.can) what += ", CAN map " + p.robot.can_robot;
    if (p.robot.vmc)
      what += "; VMC avatar to " + p.robot.vmc_host + ":" + std::to_string(p.robot.vmc_port);
  }
  return what;
}

Result<std::unique_ptr<Runtime>> Runtime::create(const RuntimeParams& p,
                                                 std::unique_ptr<stream::WindowGenerator> gen) {
  std::unique_ptr<Runtime> r(new Runtime());
  r->p_ = p;
  if (!gen) {
    auto g = make_generator(p);
    if (!g) return g.status();
    gen = std::move(*g);
  }
  r->gen_ = std::move(gen);
  if (Status st = check_idle_text(*r->gen_, p.stream.idle_text); !st) return st;
  if (Status st = check_steps(*r->gen_, p.stream); !st) return st;
  const auto& sk = r->gen_->skeleton();
  r->joint_names_ = sk.joint_names;
  r->buf_ = std::make_unique<stream::CommittedBuffer>(sk.joint_count());
  r->core_ = std::make_unique<stream::StreamCore>(p.stream, *r->gen_, *r->buf_);
  const int torch_threads = p.model.torch_threads;
  r->worker_ = std::make_unique<stream::GeneratorWorker>(*r->core_, [torch_threads] {
    // LibTorch thread settings are applied by the model generator on first use; the fake
    // needs none. Kept as a hook so the generator thread is the only one touching torch.
    (void)torch_threads;
  });
  stream::PublisherParams pp = p.publish;
  pp.fps = r->gen_->fps();
  r->pub_ = std::make_unique<stream::Publisher>(pp, *r->buf_);
  r->timing_ = std::make_unique<stream::TickTiming>(pp.rate_hz);

  r->bind_security_.allow_insecure_remote = p.security.allow_insecure_remote;
  if (p.security.curve()) {
    auto keys = zmqt::load_server_keys(p.security);
    if (!keys) return keys.status();
    auto zap = zmqt::ZapHandler::start(r->ctx_, keys->clients);
    if (!zap) return zap.status();
    r->zap_ = std::move(*zap);
    // Both sockets' handshakes that fail before ZAP are counted by the handler too.
    r->bind_security_.zap = r->zap_.get();
    r->bind_security_.curve_secret_key = std::move(keys->secret_key);
    r->curve_public_key_ = std::move(keys->public_key);
  }
  zmqt::PubParams pub = p.pub;
  pub.security = r->bind_security_;
  // The PUB socket's sender thread (the tick's hand-over to zmq_send) just below the tick.
  if (p.publish.realtime) pub.sender_rt_priority = std::max(1, p.publish.rt_priority - 1);
  auto zs = std::make_unique<zmqt::ZmqPoseSink>(r->ctx_, std::move(pub), p.topics);
  if (Status s = zs->open(); !s) return s;
  r->pose_sink_ = zs.get();
  r->sinks_.push_back(std::move(zs));
  if (p.robot.enabled()) {
    auto rp = RobotPath::create(p.robot, sk, p.publish.rate_hz);
    if (!rp) return rp.status();
    r->robot_ = std::move(*rp);
    for (auto& s : r->robot_->take_sinks())
      if (Status st = r->add_sink(std::move(s)); !st) return st;
  }
  if (p.viewer.enabled) {
    foxglove::SkeletonInfo fsk{sk.joint_names, sk.parents};
    Runtime* self = r.get();
    foxglove::Viewer::Providers prov;
    prov.timeline = [self] { return self->viewer_timeline_json(); };
    prov.publisher = [self] { return self->viewer_publisher_json(); };
    // The page's commands take the same path as ZeroMQ requests (same checks, same replies).
    prov.command = [self](std::string_view req) { return self->handle_request(req); };
    // The robot channels exist only when a robot is driven; the viewer keeps its own copy of
    // the URDF model (its FK runs on the viewer's thread).
    std::optional<retarget::RobotModel> robot;
    if (r->robot_ && r->robot_->robot_model()) robot = *r->robot_->robot_model();
    auto v = foxglove::Viewer::create(
        p.viewer, std::move(fsk), p.publish.rate_hz, std::move(prov),
        {{"fps", std::to_string(r->gen_->fps())},
         {"rate_hz", std::to_string(p.publish.rate_hz)},
         {"model", r->gen_->describe()},
         {"frame", "motion: z up, x forward (model frame: x = z_model, y = x_model, z = y_model)"}},
        std::move(robot));
    if (!v) return v.status();
    r->viewer_ = std::move(*v);
  }
  r->meta_bytes_ = mpk::encode(r->meta_value());
  r->sample_host();
  r->meta_period_ns_ = static_cast<int64_t>(p.meta_period_s * 1e9);
  r->status_period_ns_ = static_cast<int64_t>(p.status_period_s * 1e9);

  Runtime* self = r.get();
  r->status_builder_ = std::make_unique<stream::PeriodicBuilder>(
      [self](std::string& out) {
        mpk::Map m = mpk::reply_ok("status", mpk::Value());
        m.emplace_back("status", self->status_value());
        out = mpk::encode(mpk::Value(std::move(m)));
      },
      r->status_period_ns_);
  return r;
}

Runtime::~Runtime() {
  if (active_) {
    worker_->stop();
    status_builder_->stop();
  }
  if (viewer_) viewer_->stop();
  for (auto& s : sinks_) s->close();
}

Status Runtime::add_sink(std::unique_ptr<transports::Sink> s) {
  if (active_) return error(Errc::kUnavailable, "add_sink: runtime already active");
  if (Status st = s->open(); !st) return st;
  sinks_.push_back(std::move(s));
  return Status::ok();
}

Status Runtime::activate() {
  if (active_) return Status::ok();
  started_ns_ = mono_now_ns();
  active_ = true;  // before the first status build, which reports uptime while active
  if (viewer_) viewer_->start();  // before the first tick: its first poses are shown
  worker_->start();
  status_builder_->start();
  return Status::ok();
}

void Runtime::deactivate() {
  if (!active_) return;
  pub_->settle(p_.settle_s);
  // Wait for the ramp (plus a little) so the last published poses are a smooth hold.
  const auto until = std::chrono::steady_clock::now() +
                     std::chrono::milliseconds(static_cast<int>(p_.settle_s * 1000) + 100);
  while (std::chrono::steady_clock::now() < until && !pub_->stats().settled)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (robot_) {
    // Motors off before the publisher stops: the layer brakes within its limits, then the
    // robot sinks see kFlagEstop (damping) and send their stop frames on close().
    robot_->request_disable();
    const auto limit = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (robot_->motors_enabled() && std::chrono::steady_clock::now() < limit)
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // a few disabled frames
  }
  worker_->stop();
  status_builder_->stop();
  if (viewer_) viewer_->stop();
  active_ = false;
}

TickResult Runtime::update(int64_t now, TickOutput& out) noexcept {
  out = TickOutput{};
  last_tick_ns_.store(now, std::memory_order_relaxed);
  for (auto& s : sinks_) s->poll();
  if (now - last_meta_ns_ >= meta_period_ns_.load(std::memory_order_relaxed)) {
    last_meta_ns_ = now;
    pose_sink_->send_raw(p_.topics.meta, meta_bytes_);
    out.meta_sent = true;
  }
  // Built and encoded on the status thread; here only taken (try-lock, swap) and sent.
  if (status_builder_->try_take(status_out_)) {
    pose_sink_->send_raw(p_.topics.status, status_out_);
    out.status_sent = true;
  }
  timespec wall{};
  clock_gettime(CLOCK_REALTIME, &wall);
  const stream::PoseFrame* f =
      pub_->advance(now, static_cast<int64_t>(wall.tv_sec) * 1000000000LL + wall.tv_nsec);
  if (f) send_pose(*f, out);
  while (const stream::ModelFrame* m = pub_->next_passed_frame()) {
    send_model_frame(*m, pub_->passed_frame_text());
    ++out.model_frames;
  }
  out.motors_enabled = robot_ && robot_->motors_enabled();
  out.result = !f           ? TickResult::kStarting
               : f->holding ? TickResult::kHolding
                            : TickResult::kPublished;
  return out.result;
}

void Runtime::send_pose(const stream::PoseFrame& f, TickOutput& out) noexcept {
  transports::OutputFrame o;
  o.seq = f.seq;
  o.t_mono_ns = f.t_mono_ns;
  o.t_wall_ns = f.t_wall_ns;
  o.segment_id = static_cast<uint32_t>(f.segment_id);
  if (f.segment_text) o.segment_text = *f.segment_text;
  o.root_position = f.root_pos;
  o.root_orientation_xyzw = f.root_quat;
  o.human_joints = std::span<const float>(f.joints.data(), f.joints.size());
  o.human_joint_names = std::span<const std::string>(joint_names_.data(), joint_names_.size());
  if (f.holding) o.flags |= transports::kFlagHold;
  if (f.segment_id != last_segment_) o.flags |= transports::kFlagSegmentStart;
  last_segment_ = f.segment_id;
  if (robot_) robot_->process(o);  // retarget + safety: always before any robot sink
  pose_sink_->set_model_time(f.frame);
  for (auto& s : sinks_) s->send(o);
  if (robot_ && robot_->has_robot())
    pose_sink_->send_raw(p_.robot.topic_joints, robot_->joints_payload());
  if (viewer_) feed_viewer(f, o);
  out.seq = f.seq;
  out.frame = f.frame;
  out.segment_id = f.segment_id;
  out.flags = o.flags;
}

// The tick: a copy into the viewer's preallocated ring slot, nothing else (no
// allocation, no lock, no syscall). A full ring drops this pose (counted).
void Runtime::feed_viewer(const stream::PoseFrame& f, const transports::OutputFrame& o) noexcept {
  foxglove::PoseSample* s = viewer_->begin_push();
  if (!s) return;
  s->seq = o.seq;
  s->t_mono_ns = o.t_mono_ns;
  s->t_wall_ns = o.t_wall_ns;
  s->frame = f.frame;
  s->segment_id = o.segment_id;
  s->flags = o.flags;
  s->root_pos = o.root_position;
  s->root_quat = o.root_orientation_xyzw;
  const size_t n = std::min(o.human_joints.size(), s->joints.size());
  std::copy_n(o.human_joints.begin(), n, s->joints.begin());
  s->joint_count = static_cast<uint16_t>(n / 3);
  // Cut at kMaxText on a UTF-8 character boundary.
  size_t t = std::min(o.segment_text.size(), s->text.size());
  while (t > 0 && t < o.segment_text.size() &&
         (static_cast<unsigned char>(o.segment_text[t]) & 0xC0) == 0x80)
    --t;
  std::copy_n(o.segment_text.begin(), t, s->text.begin());
  s->text_len = static_cast<uint16_t>(t);
  s->safety_state = robot_ && robot_->has_robot() ? robot_->safety_state_name() : nullptr;
  s->motors_enabled = robot_ ? robot_->motors_enabled() : false;
  // The published (post-safety) targets and base, as in this seq's `joints` message; the
  // viewer's thread does the forward kinematics.
  s->robot_dof = 0;
  if (robot_ && robot_->has_robot() && o.robot_position.size() <= s->robot_q.size()) {
    std::copy_n(o.robot_position.begin(), o.robot_position.size(), s->robot_q.begin());
    s->robot_dof = static_cast<uint16_t>(o.robot_position.size());
    s->robot_root_pos = robot_->root_position();
    s->robot_root_quat = robot_->root_orientation_xyzw();
  }
  viewer_->commit();
}

// Viewer I/O thread, once a second and when the segment changes. The stream core's lock is
// the one the command thread's `status` takes; the publisher's is not touched here (the viewer
// adds the playhead from the last pose).
std::string Runtime::viewer_timeline_json() const {
  const auto cs = core_->stats();
  foxglove::JsonWriter w(512);
  w.begin_object();
  w.field("current_segment_id", cs.current_segment_id).field("current_text", cs.current_text);
  w.key("segments").begin_array();
  for (const auto& s : cs.upcoming) {
    w.begin_object().field("segment_id", s.id).field("text", s.text);
    w.field("start_frame", static_cast<int64_t>(s.start));
    w.key("end_frame");
    if (s.end)
      w.value(static_cast<int64_t>(*s.end));
    else
      w.null_value();
    w.field("idle", s.idle).end_object();
  }
  w.end_array().end_object();
  return w.take();
}

// Viewer I/O thread, once a second: the same snapshot a `status` request takes.
std::string Runtime::viewer_publisher_json() const {
  const auto ps = publisher_stats();
  foxglove::JsonWriter w(512);
  w.begin_object();
  w.field("published", ps.published).field("underrun_events", ps.underrun_events);
  w.field("late_ticks", ps.late_ticks).field("jitter_p50_us", ps.jitter_p50_us);
  w.field("jitter_p99_us", ps.jitter_p99_us).field("jitter_max_us", ps.jitter_max_us);
  w.field("wake_p99_us", ps.wake_p99_us).field("work_p99_us", ps.work_p99_us);
  w.end_object();
  return w.take();
}

void Runtime::send_model_frame(const stream::ModelFrame& f,
                               const std::shared_ptr<const std::string>& t) noexcept {
  mpk::ModelFrameView v;
  v.index = f.index;
  v.t_mono_ns = mono_now_ns();
  v.segment_id = f.segment_id;
  if (t) v.text = *t;
  v.root_pos = f.root_pos.data();
  v.root_yaw = f.root_yaw;
  v.joints = f.joints.data();
  v.joint_count = f.joints.size() / 3;
  pose_sink_->send_model_frame(v);
}

mpk::Value Runtime::meta_value() const {
  const auto& sk = gen_->skeleton();
  mpk::Map m;
  m.emplace_back("v", mpk::Value(mpk::kProtocolVersion));
  m.emplace_back("schema", mpk::Value("flowmotion.stream"));
  m.emplace_back("fps", mpk::Value(gen_->fps()));
  m.emplace_back("rate_hz", mpk::Value(p_.publish.rate_hz));
  m.emplace_back("joint_count", mpk::Value(sk.joint_count()));
  m.emplace_back("joint_names", strings(sk.joint_names));
  mpk::Array parents;
  for (int q : sk.parents) parents.emplace_back(q);
  m.emplace_back("parents", mpk::Value(std::move(parents)));
  m.emplace_back("units", mpk::Value("m"));
  m.emplace_back("frame", mpk::Value("right-handed, +y up, character faces +z at yaw 0"));
  m.emplace_back("up", mpk::Value("+y"));
  m.emplace_back("quat_order", mpk::Value("xyzw"));
  mpk::Map topics;
  topics.emplace_back("pose", mpk::Value(p_.topics.pose));
  topics.emplace_back("frame", mpk::Value(p_.topics.frame));
  topics.emplace_back("meta", mpk::Value(p_.topics.meta));
  topics.emplace_back("status", mpk::Value(p_.topics.status));
  if (robot_ && robot_->has_robot())
    topics.emplace_back("joints", mpk::Value(p_.robot.topic_joints));
  m.emplace_back("topics", mpk::Value(std::move(topics)));
  if (robot_ && robot_->has_robot()) m.emplace_back("robot", robot_->meta_value());
  m.emplace_back("model", mpk::Value(gen_->describe()));
  m.emplace_back("fake", mpk::Value(gen_->is_fake()));
  return m;
}

namespace {

// The stream's state word: what a client sees first.
std::string stream_state(const stream::PublisherStats& ps) {
  if (ps.settled) return "settled";
  if (ps.settling) return "settling";
  if (ps.published > 0 && ps.holding) return "holding";
  if (ps.published > 0) return "streaming";
  return "starting";
}

mpk::GeneratorStatus generator_status(const stream::StreamStats& cs, double fps) {
  mpk::GeneratorStatus g;
  g.cycles = cs.cycles;
  g.last_cycle_ms = cs.last_cycle_ms;
  g.ema_cycle_ms = cs.ema_cycle_ms;
  g.max_cycle_ms = cs.max_cycle_ms;
  g.last_mode = cs.last_mode;
  g.last_window_frames = cs.last_window_frames;
  g.last_steps = cs.last_steps;
  g.interrupt_cycles = cs.interrupt_cycles;
  g.ema_interrupt_ms = cs.ema_interrupt_ms;
  g.max_interrupt_ms = cs.max_interrupt_ms;
  g.steps = cs.steps;
  g.lead_target_frames = cs.lead_target_frames;
  g.realtime_factor = cs.generation_s > 0 ? cs.generated_frames / fps / cs.generation_s : 0.0;
  g.degraded = cs.degraded;
  g.degradation = cs.degradation;
  g.errors = cs.generator_errors;
  g.last_error = cs.last_error;
  g.align_rms_m = static_cast<double>(cs.last_align_rms_m);
  const auto& j = cs.jump_guard;
  g.jump_guard = {j.windows,    j.jump_windows, j.left_windows,      j.jumps_spread,
                  j.jumps_left, j.max_step_m,   j.flickers_smoothed, j.flickers_left};
  return g;
}

mpk::PublisherStatus publisher_status(const stream::PublisherStats& ps) {
  mpk::PublisherStatus p;
  p.published = ps.published;
  p.model_frames = ps.model_frames;
  p.underrun_events = ps.underrun_events;
  p.underrun_ticks = ps.underrun_ticks;
  p.holding = ps.holding;
  p.late_ticks = ps.late_ticks;
  p.lock_misses = ps.lock_misses;
  p.jitter_p50_us = ps.jitter_p50_us;
  p.jitter_p99_us = ps.jitter_p99_us;
  p.jitter_max_us = ps.jitter_max_us;
  p.wake_p99_us = ps.wake_p99_us;
  p.work_p99_us = ps.work_p99_us;
  p.realtime = ps.realtime;
  p.realtime_error = ps.realtime_error;
  return p;
}

mpk::ViewerStatus viewer_status(const foxglove::Viewer& viewer) {
  const auto vs = viewer.stats();
  return {viewer.address(),
          vs.server.clients,
          vs.server.connections,
          vs.server.refused,
          vs.queued,
          vs.queue_dropped,
          vs.server.dropped,
          vs.server.messages_sent,
          vs.server.bad_requests,
          viewer.page_address(),
          viewer.page_built(),
          vs.server.http_requests,
          vs.server.commands};
}

}  // namespace

stream::PublisherStats Runtime::publisher_stats() const {
  stream::PublisherStats s = pub_->stats();
  timing_->fill(s);
  return s;
}

mpk::StatusMessage Runtime::status_message() const {
  const auto cs = core_->stats();
  const auto ps = publisher_stats();
  const auto zs = pose_sink_->stats();
  mpk::StatusMessage m;
  m.state = stream_state(ps);
  m.model = gen_->describe();
  m.fake = gen_->is_fake();
  m.fps = gen_->fps();
  m.rate_hz = p_.publish.rate_hz;
  m.playhead_frame = ps.playhead;
  m.committed_end = static_cast<int64_t>(cs.committed_end);
  m.lead_frames = static_cast<double>(cs.committed_end) - ps.playhead;
  m.plan_end = static_cast<int64_t>(cs.plan_end);
  m.plan_lead_frames = static_cast<double>(cs.plan_end) - ps.playhead;
  m.current_segment_id = cs.current_segment_id;
  m.current_text = cs.current_text;
  for (const auto& s : cs.upcoming) m.timeline.push_back(segment_status(s));
  m.generator = generator_status(cs, gen_->fps());
  m.publisher = publisher_status(ps);
  m.stream = {pose_sink_->endpoint(), zs.messages_sent, zs.frames_dropped};
  if (robot_) m.robot = robot_->status_value();
  if (viewer_) m.viewer = viewer_status(*viewer_);
  if (zap_) {
    const zmqt::ZapStats z = zap_->stats();
    mpk::SecurityStatus& sec = m.security.emplace();
    sec.allowed_clients = z.clients;
    sec.accepted = z.accepted;
    sec.refused = z.refused;
    sec.refused_unknown_key = z.refused_unknown_key;
    sec.refused_mechanism = z.refused_mechanism;
    sec.refused_other = z.refused_other;
    sec.allowlist_reloads = z.reloads;
    sec.allowlist_reload_errors = z.reload_errors;
    sec.handshake_succeeded = z.handshake_succeeded;
    sec.handshake_failed = z.handshake_failed;
    sec.handshake_failed_mechanism = z.handshake_failed_mechanism;
    sec.handshake_failed_crypto = z.handshake_failed_crypto;
    sec.handshake_failed_protocol = z.handshake_failed_protocol;
    sec.handshake_failed_other = z.handshake_failed_other;
    sec.handshake_failed_auth = z.handshake_failed_auth;
  }
  for (const auto& s : sinks_) {
    const auto st = s->stats();
    m.sinks.push_back(
        {std::string(s->name()), st.frames_sent, st.frames_dropped, st.errors, st.healthy});
  }
  m.uptime_s = active_ ? (mono_now_ns() - started_ns_) / 1e9 : 0.0;
  m.rss_bytes = rss_bytes_.load(std::memory_order_relaxed);
  return m;
}

mpk::Value Runtime::status_value() const { return mpk::encode_status(status_message()); }

void Runtime::sample_host() { rss_bytes_.store(resident_bytes(), std::memory_order_relaxed); }

bool Runtime::publisher_ticking(int64_t max_age_ns) const {
  const int64_t last = last_tick_ns_.load(std::memory_order_relaxed);
  if (last == 0) return false;
  const int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  return now - last <= max_age_ns;
}

std::string Runtime::status_line() const {
  const auto cs = core_->stats();
  const auto ps = pub_->stats();
  std::ostringstream o;
  o << "segment " << cs.current_segment_id << " \"" << cs.current_text.substr(0, 40) << "\", "
    << "cycle " << static_cast<int>(cs.ema_cycle_ms) << " ms, steps " << cs.steps << ", underruns "
    << ps.underrun_events << (cs.degraded ? ", DEGRADED" : "")
    << (gen_->is_fake() ? ", FAKE model" : "");
  if (const uint64_t n = timing_->overruns(); n > 0) o << ", " << n << " tick overruns";
  if (robot_) o << ", " << robot_->summary();
  return o.str();
}

std::string JumpGuardWarning::update(const stream::StreamStats::JumpGuardTotals& t,
                                     int64_t now_ns) {
  if (t.jumps_left <= seen_.jumps_left) return "";
  if (warned_ && now_ns - last_ns_ < interval_ns_) return "";
  std::ostringstream o;
  o.precision(2);
  o << std::fixed << "jump guard left " << t.jumps_left - seen_.jumps_left
    << " one-frame joint step(s) above its limit in " << t.left_windows - seen_.left_windows
    << " of " << t.windows - seen_.windows << " window(s) since ";
  if (warned_)
    o << "the last warning " << static_cast<int64_t>((now_ns - last_ns_) / 1000000000) << " s ago";
  else
    o << "the start";
  o << "; largest step before the guard so far " << t.max_step_m
    << " m (status generator.jump_guard)";
  warned_ = true;
  last_ns_ = now_ns;
  seen_ = t;
  return o.str();
}

std::string Runtime::jump_guard_warning() {
  return jump_warning_.update(core_->stats().jump_guard, mono_now_ns());
}

std::string Runtime::framing_error_reply(const std::string& what) {
  return mpk::encode_error_reply({"malformed", what, {}, {}});
}

std::string Runtime::handle_request(std::string_view bytes) {
  const std::lock_guard<std::mutex> lock(command_mu_);
  // What an `internal` reply can still echo (docs/protocol.md: every error after the request
  // decoded to a map echoes its id, and its op once known).
  mpk::Value echo_id;
  std::string echo_op;
  try {
    mpk::DecodeLimits lim;
    lim.max_bytes = p_.max_request_bytes;
    auto pr = mpk::parse_request(bytes, lim);
    if (pr.error) return mpk::encode_error_reply(*pr.error);
    const mpk::Request& q = *pr.request;
    const std::string op = mpk::op_name(q.op);
    echo_id = q.id;
    echo_op = op;
    auto with_ignored = [&](mpk::Map& m) {
      if (!q.ignored_keys.empty()) m.emplace_back("ignored_keys", strings(q.ignored_keys));
    };
    if (q.op == mpk::Op::kStatus) {
      mpk::Map m = mpk::reply_ok(op, q.id);
      m.emplace_back("status", status_value());
      with_ignored(m);
      return mpk::encode(mpk::Value(std::move(m)));
    }
    if (shutdown_)
      return mpk::encode_error_reply({"shutting_down", "motiond is shutting down", q.id, op});
    if (q.op == mpk::Op::kShutdown) {
      shutdown_ = true;
      mpk::Map m = mpk::reply_ok(op, q.id);
      m.emplace_back("settle_s", mpk::Value(p_.settle_s));
      with_ignored(m);
      return mpk::encode(mpk::Value(std::move(m)));
    }
    stream::Command c;
    if (q.op == mpk::Op::kStop) {
      c.op = stream::Command::Op::kStop;
    } else {
      c.op = stream::Command::Op::kSay;
      c.text = q.text;
      c.seconds = q.seconds;
      c.mode = q.queue ? stream::SayMode::kQueue : stream::SayMode::kNow;
    }
    const auto out = core_->submit(c);
    worker_->wake();
    if (!out.ok) {
      mpk::Map m;
      m.emplace_back("v", mpk::Value(mpk::kProtocolVersion));
      m.emplace_back("ok", mpk::Value(false));
      m.emplace_back("op", mpk::Value(op));
      if (!q.id.is_nil()) m.emplace_back("id", q.id);
      mpk::Map e;
      e.emplace_back("code", mpk::Value(out.error_code));
      e.emplace_back("message", mpk::Value(out.message));
      if (!out.known_actions.empty()) e.emplace_back("known_actions", strings(out.known_actions));
      m.emplace_back("error", mpk::Value(std::move(e)));
      return mpk::encode(mpk::Value(std::move(m)));
    }
    mpk::Map m = mpk::reply_ok(op, q.id);
    m.emplace_back("segment_id", mpk::Value(out.segment_id));
    if (c.op == stream::Command::Op::kSay) {
      m.emplace_back("mode", mpk::Value(q.queue ? "queue" : "now"));
      m.emplace_back("text", mpk::Value(c.text));
      m.emplace_back("seconds", q.seconds ? mpk::Value(*q.seconds) : mpk::Value());
      mpk::Map u;
      u.emplace_back("action", mpk::Value(out.understood.action));
      u.emplace_back("known_words", strings(out.understood.known_words));
      u.emplace_back("unknown_words", strings(out.understood.unknown_words));
      m.emplace_back("understood", mpk::Value(std::move(u)));
    }
    m.emplace_back("start_frame", mpk::Value(static_cast<int64_t>(out.start_frame)));
    m.emplace_back("starts_in_s", mpk::Value(out.starts_in_s));
    with_ignored(m);
    return mpk::encode(mpk::Value(std::move(m)));
  } catch (const std::exception& e) {
    // Only allocation failures can get here; the client still gets an answer.
    return mpk::encode_error_reply(
        {"internal", std::string("internal error: ") + e.what(), echo_id, echo_op});
  }
}

void Runtime::reopen_logs() noexcept {
  if (robot_) robot_->reopen_logs();
}

Result<std::string> Runtime::reload_allowlist() {
  if (!zap_) return std::string();
  const std::string& path = p_.security.clients_file;
  const size_t before = zap_->clients();
  auto c = zap_->reload_clients_file(path);
  if (!c)
    return error(c.status().code(), "CURVE allowlist reload failed, keeping the " +
                                        std::to_string(before) +
                                        " client keys loaded before: " + c.message());
  return "CURVE allowlist reloaded from " + path + ": " + std::to_string(c->clients) +
         " client keys (" + std::to_string(c->added) + " added, " + std::to_string(c->removed) +
         " removed); connected clients stay, new handshakes use it";
}

Result<std::string> Runtime::reload(const RuntimeParams& np) {
  const std::lock_guard<std::mutex> lock(command_mu_);
  std::string restart;
  for (const std::string& k : keys_needing_restart(p_, np))
    restart += (restart.empty() ? "" : ", ") + k;
  if (auto u = gen_->understand(np.stream.idle_text); !u)
    return error(Errc::kInvalidArgument, "reload refused: [stream] idle_text: " + u.message());
  if (Status st = check_steps(*gen_, np.stream); !st)
    return error(st.code(), "reload refused: " + st.message());
  core_->update_params(np.stream);
  p_.stream = np.stream;
  p_.meta_period_s = np.meta_period_s;
  p_.status_period_s = np.status_period_s;
  meta_period_ns_ = static_cast<int64_t>(np.meta_period_s * 1e9);
  status_period_ns_ = static_cast<int64_t>(np.status_period_s * 1e9);
  p_.settle_s = np.settle_s;
  p_.max_request_bytes = np.max_request_bytes;
  return restart.empty() ? std::string("all changes applied")
                         : "applied; these need a restart and kept their old values: " + restart;
}

}  // namespace anim::engine
