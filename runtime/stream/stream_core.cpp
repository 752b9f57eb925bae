#include "runtime/stream/stream_core.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "runtime/stream/align.hpp"

namespace anim::stream {
namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

int find_joint(const SkeletonInfo& sk, std::initializer_list<const char*> names) {
  for (const char* n : names)
    for (int i = 0; i < sk.joint_count(); ++i)
      if (lower(sk.joint_names[i]) == n) return i;
  return -1;
}

// O(1) and exact: a loop of float 2*pi steps costs |a|/2pi iterations against an unbounded
// unwrapped yaw, and its rounding put the heading 0.1 rad off the body after ~5000 turns.
double wrap_pi(double a) { return std::remainder(a, 2 * 3.14159265358979323846); }

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// Characters (code points) of UTF-8 text: the bytes that do not continue a sequence. What a
// client's own string length gives, so max_text_chars means the same on both sides.
size_t utf8_chars(const std::string& s) {
  size_t n = 0;
  for (const char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return n;
}

}  // namespace

StreamCore::StreamCore(StreamParams p, WindowGenerator& gen, CommittedBuffer& buf)
    : p_(std::move(p)),
      gen_(gen),
      buf_(buf),
      timeline_(p_.idle_text,
                static_cast<FrameIndex>(std::lround(p_.queue_after_open_s * gen.fps()))),
      forecast_(timeline_),
      steps_(p_.steps),
      lead_target_(p_.safety_frames + 15) {
  stats_.steps = steps_;
  stats_.lead_target_frames = lead_target_;
}

CommandOutcome StreamCore::submit(const Command& c) {
  CommandOutcome o;
  StreamParams p;
  {
    std::lock_guard<std::mutex> lk(mu_);
    p = p_;
  }
  Command cmd = c;
  if (cmd.op == Command::Op::kSay) {
    cmd.text = trim(cmd.text);
    if (cmd.text.empty()) {
      o.error_code = "empty_text";
      o.message = "say: text is empty";
      return o;
    }
    if (const size_t chars = utf8_chars(cmd.text); chars > p.max_text_chars) {
      o.error_code = "too_long";
      o.message = "say: text has " + std::to_string(chars) + " characters, limit " +
                  std::to_string(p.max_text_chars);
      return o;
    }
    if (cmd.seconds &&
        (!std::isfinite(*cmd.seconds) || *cmd.seconds <= 0.0 || *cmd.seconds > p.max_segment_s)) {
      std::ostringstream m;
      m << "say: seconds must be in (0, " << p.max_segment_s << "], got " << *cmd.seconds;
      o.error_code = "bad_seconds";
      o.message = m.str();
      return o;
    }
    auto u = gen_.understand(cmd.text);
    if (!u) {
      o.error_code = "unknown_action";
      o.message = u.message();
      o.known_actions = gen_.known_actions();
      return o;
    }
    o.understood = *u;
  }
  const uint64_t id = timeline_.allocate_id();
  const double fps = gen_.fps();
  std::lock_guard<std::mutex> lk(mu_);
  // `say now` replaces what is planned, so only commands not yet applied count against it.
  const size_t waiting =
      pending_.size() + (cmd.mode == SayMode::kQueue ? stats_.upcoming.size() : 0);
  if (cmd.op == Command::Op::kSay && waiting >= p.max_upcoming_segments) {
    o.error_code = "queue_full";
    o.message = "say: " + std::to_string(waiting) + " segments are already waiting (limit " +
                std::to_string(p.max_upcoming_segments) +
                "); wait for some to play, or send stop or say now";
    return o;
  }
  pending_.push_back(cmd);
  pending_ids_.push_back(id);
  const double playhead = buf_.playhead.load();
  const FrameIndex ahead = static_cast<FrameIndex>(std::ceil(playhead));
  const bool interrupts = interrupt_pending();
  // A normal cycle in flight would delay the interrupt by its remaining time: abandon it. Its
  // plan is not in the buffer yet, and lifting its freeze lets the publisher go on with the
  // current plan while the interrupt runs, so nothing is lost and nothing starves.
  if (cycle_running_ && !interrupt_running_ && interrupts) cancel_ = true;
  o.ok = true;
  o.segment_id = id;
  // Estimated boundary of the cycle that applies the command: an interrupt cycle starts a few
  // frames after the playhead (more if another interrupt is still running), a normal cycle one
  // commit horizon after it (two when a normal cycle must finish first).
  FrameIndex boundary;
  if (interrupts)
    boundary = static_cast<FrameIndex>(std::ceil(
        playhead + interrupt_lead_frames(p) * (cycle_running_ && interrupt_running_ ? 2 : 1)));
  else
    boundary = ahead + lead_target_ * (cycle_running_ ? 2 : 1);
  boundary = std::max(boundary, buf_.end());
  // The command's segment in the timeline as it will be (apply_pending() does the same on the
  // real one): a queued segment follows whatever was received before it, applied or not.
  std::optional<FrameIndex> frames;
  if (cmd.op == Command::Op::kSay && cmd.seconds)
    frames = std::max<FrameIndex>(1, std::lround(*cmd.seconds * fps));
  forecast_.set_idle_text(p.idle_text);
  const Segment& seg = cmd.op == Command::Op::kStop ? forecast_.stop(boundary, id)
                       : cmd.mode == SayMode::kNow
                           ? forecast_.say_now(cmd.text, frames, boundary, id)
                           : forecast_.queue(cmd.text, frames, boundary, id);
  o.start_frame = seg.start;
  o.starts_in_s = std::max(0.0, (static_cast<double>(seg.start) - playhead) / fps);
  return o;
}

double StreamCore::interrupt_lead_frames(const StreamParams& p) const {
  // Before the first interrupt has been timed, half a normal cycle is a safe guess (an
  // interrupt window is smaller and cheaper by construction). Kept fractional: the boundary
  // is rounded up once, from the fractional playhead, so every interrupt gets the same
  // margin over its estimate (rounding the playhead and the estimate separately gave between
  // 0 and 2 frames of slack depending on where the playhead stood).
  const double ms =
      stats_.ema_interrupt_ms > 0 ? stats_.ema_interrupt_ms : 0.5 * stats_.ema_cycle_ms;
  return 1.3 * ms / 1000.0 * gen_.fps() + p.safety_frames;
}

void StreamCore::update_params(const StreamParams& p) {
  std::lock_guard<std::mutex> lk(mu_);
  p_ = p;
  steps_ = std::clamp(steps_, p_.min_steps, p_.steps);
}

bool StreamCore::due() const {
  std::lock_guard<std::mutex> lk(mu_);
  if (!pending_.empty()) return true;
  // Re-plan once the plan ahead of the commit horizon is down to the look-ahead: the new
  // window then starts at the horizon and re-samples exactly the frames kept as look-ahead.
  const double plan_lead = static_cast<double>(buf_.plan_end()) - buf_.playhead.load();
  const int lookahead =
      std::clamp(p_.lookahead_frames, 0, std::max(0, p_.horizon_frames - p_.min_commit_frames));
  return plan_lead < lead_target_ + lookahead;
}

int StreamCore::blend_into_old_plan(FrameIndex B, int ctx, int frames,
                                    std::vector<float>& global) const {
  // Joints only. The features of these rows (the model's own output) stay as sampled: they are
  // the next cycles' inpainting context, and a blend of two feature rows (root velocities,
  // rotations) decodes to a different motion than the blend of their joints (2.4 mm off with
  // the fake generator). Instead the rows are marked, and the placement of later windows fits
  // their context on unblended rows only.
  const size_t J3 = static_cast<size_t>(gen_.skeleton().joint_count()) * 3;
  for (int i = 0; i < frames; ++i) {
    const FrameIndex f = B + i;
    const size_t r = static_cast<size_t>(f - rows_first_);
    if (f < rows_first_ || r >= rows_.size() || rows_[r].joints.size() != J3) return i;
    const double u = static_cast<double>(i + 1) / (frames + 1);
    const float w = static_cast<float>(u * u * u * (u * (6 * u - 15) + 10));  // smootherstep
    float* x = global.data() + static_cast<size_t>(ctx + i) * J3;
    const float* old = rows_[r].joints.data();
    for (size_t k = 0; k < J3; ++k) x[k] = old[k] + w * (x[k] - old[k]);
  }
  return frames;
}

void StreamCore::abandon_cycle(const std::string& why) noexcept {
  buf_.unfreeze();
  std::lock_guard<std::mutex> lk(mu_);
  ++stats_.generator_errors;
  try {
    stats_.last_error = why;
  } catch (...) {
  }
  cycle_running_ = false;
  interrupt_running_ = false;
  ++failures_in_row_;
}

size_t StreamCore::apply_pending(FrameIndex commit) {
  // All under mu_ (a few deque operations): a submit() must see either the commands pending
  // or the timeline with them applied, never neither (its estimate would miss them).
  std::lock_guard<std::mutex> lk(mu_);
  timeline_.set_idle_text(p_.idle_text);
  const double fps = gen_.fps();
  const size_t n = pending_.size();
  for (size_t i = 0; i < n; ++i) {
    const Command& c = pending_[i];
    std::optional<FrameIndex> frames;
    if (c.seconds) frames = std::max<FrameIndex>(1, std::lround(*c.seconds * fps));
    if (c.op == Command::Op::kStop)
      timeline_.stop(commit, pending_ids_[i]);
    else if (c.mode == SayMode::kNow)
      timeline_.say_now(c.text, frames, commit, pending_ids_[i]);
    else
      timeline_.queue(c.text, frames, commit, pending_ids_[i]);
  }
  pending_.clear();
  pending_ids_.clear();
  forecast_ = timeline_;  // nothing is pending now
  if (n > 0) {
    // The status timeline shows the applied commands now, not only once the cycle is done.
    stats_.upcoming.clear();
    for (const auto& s : timeline_.segments())
      if (s.end.value_or(INT64_MAX) > commit) stats_.upcoming.push_back(s);
  }
  stats_.commands_applied += n;
  return n;
}

bool StreamCore::interrupt_pending() const {
  if (p_.interrupt_horizon_frames <= 0) return false;
  for (const auto& c : pending_)
    if (c.op == Command::Op::kStop || c.mode == SayMode::kNow) return true;
  return false;
}

void StreamCore::record_interrupt(double ms) {
  auto& s = stats_;
  ++s.interrupt_cycles;
  s.last_interrupt_ms = ms;
  s.ema_interrupt_ms = s.ema_interrupt_ms == 0 ? ms : 0.8 * s.ema_interrupt_ms + 0.2 * ms;
  s.max_interrupt_ms = std::max(s.max_interrupt_ms, ms);
}

void StreamCore::degrade(double ms) {
  auto& s = stats_;
  s.last_cycle_ms = ms;
  s.ema_cycle_ms = s.ema_cycle_ms == 0 ? ms : 0.8 * s.ema_cycle_ms + 0.2 * ms;
  s.max_cycle_ms = std::max(s.max_cycle_ms, ms);
  const double cycle_frames = std::max(s.ema_cycle_ms, ms) / 1000.0 * gen_.fps();
  const int cap = std::min(p_.max_lead_frames, p_.horizon_frames - p_.min_commit_frames);
  const int want = static_cast<int>(std::ceil(cycle_frames * 1.3)) + p_.safety_frames;
  if (want > cap) {
    lead_target_ = cap;
    if (steps_ > p_.min_steps) --steps_;
  } else {
    lead_target_ = want;
    if (steps_ < p_.steps && want < cap / 2) ++steps_;
  }
  s.steps = steps_;
  s.lead_target_frames = lead_target_;
  s.degraded = steps_ < p_.steps || want > cap;
  if (!s.degraded) {
    s.degradation.clear();
  } else {
    std::ostringstream m;
    m << "model slower than needed: cycle " << static_cast<int>(s.ema_cycle_ms)
      << " ms, commit horizon " << lead_target_ << " frames, steps " << steps_ << "/" << p_.steps;
    s.degradation = m.str();
  }
}

StreamCore::CyclePlan StreamCore::begin_cycle() {
  CyclePlan c;
  double ilead;
  {
    std::lock_guard<std::mutex> lk(mu_);
    cycle_running_ = true;
    c.p = p_;
    c.steps = steps_;
    c.lead = lead_target_;
    c.interrupt = interrupt_pending();
    interrupt_running_ = c.interrupt;
    ilead = interrupt_lead_frames(c.p);
    cancel_ = false;
  }
  c.committed_at_start = buf_.end();
  // The boundary B: frames before it (taken or still provisional) are the context and stay;
  // the reader is frozen at B so that nothing after it is promised while the window runs.
  const double playhead0 = buf_.playhead.load();
  const FrameIndex ahead = static_cast<FrameIndex>(std::ceil(playhead0));
  c.B = buf_.freeze_at(c.interrupt ? static_cast<FrameIndex>(std::ceil(playhead0 + ilead))
                                   : ahead + c.lead);
  c.applied = apply_pending(c.B);
  return c;
}

void StreamCore::plan_window(CyclePlan& c) {
  const StreamParams& p = c.p;
  const int J = gen_.skeleton().joint_count(), F = gen_.feature_dim();
  const int ctx_want = c.interrupt && p.interrupt_context_frames >= 0
                           ? std::min(p.interrupt_context_frames, p.context_frames)
                           : p.context_frames;
  c.ctx = static_cast<int>(std::clamp<FrameIndex>(c.B - rows_first_, 0, std::max(ctx_want, 0)));
  // An interrupt cycle samples only what the publisher needs until the next normal cycle can
  // have finished: its cost is what the new segment waits for.
  c.H = c.interrupt
            ? std::clamp(std::max(p.interrupt_horizon_frames, c.lead + p.min_commit_frames + 1),
                         p.min_commit_frames + 1, p.horizon_frames)
            : p.horizon_frames;
  c.T = c.ctx + c.H;
  if (c.interrupt) c.steps = std::max(1, std::min(c.steps, p.interrupt_steps));
  c.W0 = c.B - c.ctx;
  c.r0 = static_cast<size_t>(c.W0 - rows_first_);
  const int ctx = c.ctx, T = c.T;
  const FrameIndex W0 = c.W0;

  WindowRequest& req = c.req;
  req.context_frames = ctx;
  req.total_frames = T;
  req.steps = c.steps;
  req.seed = p.seed + stats_.cycles;
  if (c.interrupt) req.guidance = p.interrupt_guidance;
  req.cancel = c.interrupt ? nullptr : &cancel_;
  c.segs = timeline_.covering(W0, W0 + T);
  const auto& segs = c.segs;
  req.frame_segment.assign(static_cast<size_t>(T), 0);
  for (size_t s = 0; s < segs.size(); ++s) {
    const FrameIndex a = std::max(segs[s].start, W0);
    const FrameIndex b = std::min(segs[s].end.value_or(INT64_MAX), W0 + T);
    WindowSegment ws;
    ws.text = segs[s].text;
    ws.first = static_cast<int>(a - W0);
    ws.length = static_cast<int>(b - a);
    ws.offset = static_cast<int>(std::max<FrameIndex>(0, W0 - segs[s].start));
    req.segments.push_back(ws);
    for (FrameIndex f = a; f < b; ++f)
      req.frame_segment[static_cast<size_t>(f - W0)] = static_cast<int>(s);
  }
  req.pe_mode = (p.use_bpe && segs.size() > 1) ? PeMode::kBpe : PeMode::kRpe;
  req.known.reserve(static_cast<size_t>(ctx) * F);
  req.known_joints.reserve(static_cast<size_t>(ctx) * J * 3);
  for (int k = 0; k < ctx; ++k) {
    const auto& row = rows_[c.r0 + static_cast<size_t>(k)];
    req.known.insert(req.known.end(), row.features.begin(), row.features.end());
    req.known_joints.insert(req.known_joints.end(), row.joints.begin(), row.joints.end());
  }
  if (req.known_joints.size() != static_cast<size_t>(ctx) * J * 3) req.known_joints.clear();
}

Status StreamCore::run_generator(const CyclePlan& c, WindowResult& res, double& ms) {
  const int J = gen_.skeleton().joint_count(), F = gen_.feature_dim();
  const auto t0 = std::chrono::steady_clock::now();
  Status st = gen_.generate(c.req, res);
  ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  if (st.is_ok() && (res.features.size() != static_cast<size_t>(c.T) * F ||
                     res.joints.size() != static_cast<size_t>(c.T) * J * 3))
    st = error(Errc::kInternal, "generator returned a window of the wrong size");
  return st;
}

void StreamCore::fail_cycle(const Status& st) {
  // The old plan stays valid (it is continuous with everything before it): let the
  // publisher go on with it. A cancelled cycle is followed at once by the interrupt.
  buf_.unfreeze();
  std::lock_guard<std::mutex> lk(mu_);
  if (cancel_.load()) {
    ++stats_.cancelled_cycles;
  } else {
    ++stats_.generator_errors;
    stats_.last_error = st.message();
    ++stats_.cycles;
    ++failures_in_row_;
  }
  cycle_running_ = false;
}

StreamCore::PlacedWindow StreamCore::place_window(const CyclePlan& c,
                                                  const WindowResult& res) const {
  const int J = gen_.skeleton().joint_count();
  const int ctx = c.ctx;
  PlacedWindow w;
  // Place the window: the fit uses the context frames, which exist in both frames.
  w.global.resize(res.joints.size());
  std::vector<float> known_global;
  known_global.reserve(static_cast<size_t>(ctx) * J * 3);
  for (int k = 0; k < ctx; ++k) {
    const auto& row = rows_[c.r0 + static_cast<size_t>(k)].joints;
    known_global.insert(known_global.end(), row.begin(), row.end());
  }
  // Fit on the context rows after the last blended one (their joints are what their features
  // decode to); all rows if fewer than two such remain.
  int fit_from = 0;
  for (int k = 0; k < ctx; ++k)
    if (rows_[c.r0 + static_cast<size_t>(k)].blended) fit_from = k + 1;
  if (ctx - fit_from < 2) fit_from = 0;
  const size_t off = static_cast<size_t>(fit_from) * J * 3;
  const GroundTransform g = fit_ground_transform(res.joints.data() + off, known_global.data() + off,
                                                 (ctx - fit_from) * J, &w.rms);
  g.apply(res.joints.data(), w.global.data(), c.T * J);
  w.blended = (!c.interrupt && c.applied == 0)
                  ? blend_into_old_plan(c.B, ctx, std::min(c.p.blend_frames, c.H), w.global)
                  : 0;
  return w;
}

StreamCore::FacingJoints StreamCore::facing_joints() const {
  const auto& sk = gen_.skeleton();
  FacingJoints j;
  j.lh = sk.hip_left >= 0
             ? sk.hip_left
             : find_joint(sk, {"upperleg_l", "left_hip", "lefthip", "l_hip", "leftupleg"});
  j.rh = sk.hip_right >= 0
             ? sk.hip_right
             : find_joint(sk, {"upperleg_r", "right_hip", "righthip", "r_hip", "rightupleg"});
  j.ls = sk.shoulder_left >= 0 ? sk.shoulder_left
                               : find_joint(sk, {"upperarm_l", "left_shoulder", "leftshoulder",
                                                 "l_shoulder", "leftarm"});
  j.rs = sk.shoulder_right >= 0 ? sk.shoulder_right
                                : find_joint(sk, {"upperarm_r", "right_shoulder", "rightshoulder",
                                                  "r_shoulder", "rightarm"});
  return j;
}

bool StreamCore::commit_frames(const CyclePlan& c, const WindowResult& res, const PlacedWindow& w) {
  const int J = gen_.skeleton().joint_count(), F = gen_.feature_dim();
  const FrameIndex B = c.B, W0 = c.W0;
  const FacingJoints fj = facing_joints();
  // The new plan replaces everything from B on (rows and buffer alike).
  rows_.resize(static_cast<size_t>(B - rows_first_));
  bool have_yaw = !rows_.empty();
  double prev_yaw = have_yaw ? rows_.back().yaw : 0.0;
  std::vector<ModelFrame> frames;
  frames.reserve(static_cast<size_t>(c.H));
  for (FrameIndex f = B; f < B + c.H; ++f) {
    const size_t i = static_cast<size_t>(f - W0);
    ModelFrame m;
    m.index = f;
    m.segment_id = c.segs[static_cast<size_t>(c.req.frame_segment[i])].id;
    m.joints.assign(w.global.begin() + static_cast<std::ptrdiff_t>(i * J * 3),
                    w.global.begin() + static_cast<std::ptrdiff_t>((i + 1) * J * 3));
    m.root_pos = {m.joints[0], m.joints[1], m.joints[2]};
    const float h = heading_from_joints(m.joints.data(), fj.lh, fj.rh, fj.ls, fj.rs);
    m.root_yaw = have_yaw ? prev_yaw + wrap_pi(static_cast<double>(h) - prev_yaw) : h;
    prev_yaw = m.root_yaw;
    have_yaw = true;
    PlanRow row;
    row.features.assign(res.features.begin() + static_cast<std::ptrdiff_t>(i * F),
                        res.features.begin() + static_cast<std::ptrdiff_t>((i + 1) * F));
    row.joints = m.joints;
    row.yaw = m.root_yaw;
    row.blended = f < B + w.blended;
    rows_.push_back(std::move(row));
    frames.push_back(std::move(m));
  }
  for (const auto& s : c.segs) buf_.register_segment(s.id, s.text);
  const bool placed = buf_.replace_plan(B, frames);
  // Context for any later boundary (never before the frames already taken) is all we keep.
  const FrameIndex keep_from = buf_.end() - std::max(c.p.context_frames, 1);
  while (!rows_.empty() && rows_first_ < keep_from) {
    rows_.pop_front();
    ++rows_first_;
  }
  timeline_.prune(std::min(W0, keep_from) - 1);
  return placed;
}

void StreamCore::report_cycle(const CyclePlan& c, const PlacedWindow& w) const {
  CycleRecord r;
  r.cycle = stats_.cycles;
  r.window_start = c.W0;
  r.commit_start = c.B;
  r.commit_end = c.B + c.H;
  r.committed_at_start = c.committed_at_start;
  r.context_frames = c.ctx;
  r.total_frames = c.T;
  r.pe_mode = c.req.pe_mode;
  r.steps = c.steps;
  r.interrupt = c.interrupt;
  r.blended_frames = w.blended;
  r.global_joints = w.global;
  observer_(r);
}

void StreamCore::add_jump_guard(const JumpGuardWindow& jg) {
  if (!jg.ran) return;
  auto& t = stats_.jump_guard;
  ++t.windows;
  t.jump_windows += jg.jumps_found > 0;
  t.left_windows += jg.jumps_left > 0;
  t.jumps_spread += static_cast<uint64_t>(std::max(0, jg.jumps_found - jg.jumps_left));
  t.jumps_left += static_cast<uint64_t>(std::max(0, jg.jumps_left));
  t.max_step_m = std::max(t.max_step_m, jg.max_step_m);
  t.flickers_smoothed += static_cast<uint64_t>(std::max(0, jg.flickers_found - jg.flickers_left));
  t.flickers_left += static_cast<uint64_t>(std::max(0, jg.flickers_left));
}

void StreamCore::finish_cycle(const CyclePlan& c, const WindowResult& res, const PlacedWindow& w,
                              bool placed, double ms) {
  std::lock_guard<std::mutex> lk(mu_);
  ++stats_.cycles;
  if (!placed) {
    // Cannot happen while the freeze holds; if it ever does, the old plan is kept intact.
    ++stats_.generator_errors;
    stats_.last_error = "internal: plan boundary already taken by the publisher";
    buf_.unfreeze();
    ++failures_in_row_;
  } else {
    failures_in_row_ = 0;
  }
  stats_.generated_frames += c.H;
  stats_.generation_s += ms / 1000.0;
  stats_.last_align_rms_m = w.rms;
  add_jump_guard(res.jump_guard);
  stats_.committed_end = buf_.end();
  stats_.plan_end = buf_.plan_end();
  stats_.last_mode = c.interrupt ? "interrupt" : "normal";
  stats_.last_window_frames = c.T;
  stats_.last_steps = c.steps;
  // The commit horizon and degradation follow the normal cycles: those are what the lead must
  // cover; interrupt cycles are shorter by construction and only measured.
  if (c.interrupt)
    record_interrupt(ms);
  else
    degrade(ms);
  const FrameIndex now_f = static_cast<FrameIndex>(buf_.playhead.load());
  stats_.upcoming.clear();
  for (const auto& s : timeline_.segments()) {
    if (s.start <= now_f && s.end.value_or(INT64_MAX) > now_f) {
      stats_.current_segment_id = s.id;
      stats_.current_text = s.text;
    }
    if (s.end.value_or(INT64_MAX) > c.B) stats_.upcoming.push_back(s);
  }
  cycle_running_ = false;
}

bool StreamCore::cycle(bool force) {
  if (!force && !due()) return false;
  CyclePlan c = begin_cycle();
  plan_window(c);
  WindowResult res;
  double ms = 0;
  if (Status st = run_generator(c, res, ms); !st.is_ok()) {
    fail_cycle(st);
    return true;
  }
  const PlacedWindow w = place_window(c, res);
  const bool placed = commit_frames(c, res, w);
  if (observer_ && placed) report_cycle(c, w);
  finish_cycle(c, res, w, placed, ms);
  return true;
}

StreamStats StreamCore::stats() const {
  std::lock_guard<std::mutex> lk(mu_);
  StreamStats s = stats_;
  s.committed_end = buf_.end();
  s.plan_end = buf_.plan_end();
  return s;
}

}  // namespace anim::stream
