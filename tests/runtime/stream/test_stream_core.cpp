// The committed-frames guarantee and the rolling window, with the fake generator and a
// simulated clock (cycles run synchronously between publisher ticks).
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <map>
#include <new>
#include <thread>

#include "runtime/stream/align.hpp"
#include "runtime/stream/fake_generator.hpp"
#include "runtime/stream/generator_worker.hpp"
#include "runtime/stream/publisher.hpp"
#include "runtime/stream/stream_core.hpp"

using namespace anim::stream;

namespace {

struct Harness {
  std::unique_ptr<WindowGenerator> gen = make_fake_generator();
  CommittedBuffer buf{gen->skeleton().joint_count()};
  StreamParams sp;
  std::unique_ptr<StreamCore> core;
  std::unique_ptr<Publisher> pub;
  std::vector<CycleRecord> cycles;
  std::map<FrameIndex, std::vector<float>> published;  // model frames as handed out
  std::map<FrameIndex, uint64_t> published_seg;
  std::vector<PoseFrame> poses;
  int64_t t_ns = 0;

  explicit Harness(StreamParams p = {}) : sp(p) {
    core = std::make_unique<StreamCore>(sp, *gen, buf);
    core->set_cycle_observer([this](const CycleRecord& r) { cycles.push_back(r); });
    PublisherParams pp;
    pp.rate_hz = 50;
    pp.fps = 30;
    pub = std::make_unique<Publisher>(pp, buf);
    pub->add_frame_consumer([this](const ModelFrame& f, const std::shared_ptr<const std::string>&) {
      EXPECT_EQ(published.count(f.index), 0u) << "model frame handed out twice";
      published[f.index] = f.joints;
      published_seg[f.index] = f.segment_id;
    });
    pub->add_pose_consumer([this](const PoseFrame& f) { poses.push_back(f); });
  }
  void run_ticks(int n) {
    for (int i = 0; i < n; ++i) {
      core->cycle();  // runs only when due
      t_ns += 20'000'000;
      pub->tick(t_ns, t_ns);
    }
  }
};

}  // namespace

TEST(StreamCore, CommittedFramesNeverChange) {
  Harness h;
  h.run_ticks(100);
  ASSERT_TRUE(h.core->submit({Command::Op::kSay, "walk forward", std::nullopt, SayMode::kNow}).ok);
  h.run_ticks(120);
  ASSERT_TRUE(h.core->submit({Command::Op::kSay, "wave", 2.0, SayMode::kNow}).ok);
  ASSERT_TRUE(h.core->submit({Command::Op::kSay, "run", 1.5, SayMode::kQueue}).ok);
  h.run_ticks(300);
  ASSERT_GT(h.cycles.size(), 10u);
  ASSERT_GT(h.published.size(), 200u);
  const int J3 = h.gen->skeleton().joint_count() * 3;
  size_t checked = 0, replanned_diffs = 0, context_checked = 0, skipped_blended = 0;
  // The plan a frame was last written by, cycle by cycle (later cycles replace the tail of
  // earlier plans, never a frame the publisher had already taken).
  std::map<FrameIndex, std::pair<size_t, size_t>> last_writer;  // frame -> (cycle, window row)
  for (size_t c = 0; c < h.cycles.size(); ++c) {
    const auto& r = h.cycles[c];
    ASSERT_GE(r.commit_start, r.committed_at_start) << "cycle " << c << " replaced taken frames";
    for (FrameIndex f = r.commit_start; f < r.commit_end; ++f)
      last_writer[f] = {c, static_cast<size_t>(f - r.window_start)};
  }
  for (const auto& [f, joints] : h.published) {
    // (a) what the publisher handed out is exactly the last plan written for that frame.
    auto it = last_writer.find(f);
    ASSERT_NE(it, last_writer.end()) << "frame " << f << " published but never planned";
    const auto& r = h.cycles[it->second.first];
    const size_t w = it->second.second;
    for (int k = 0; k < J3; ++k) ASSERT_EQ(joints[k], r.global_joints[w * J3 + k]) << "frame " << f;
    ++checked;
  }
  for (size_t c = 0; c < h.cycles.size(); ++c) {
    const auto& r = h.cycles[c];
    // (b) the cycle's context is the committed past (placed in the global frame again). Frames
    // a cycle cross-faded into the old plan (blend_frames) are left out: their joints are a
    // mix of two plans, their features (the context) one of them.
    for (FrameIndex f = r.window_start; f < r.commit_start; ++f) {
      auto it = h.published.find(f);
      if (it == h.published.end()) continue;
      const size_t w = static_cast<size_t>(f - r.window_start);
      const auto lw = last_writer.find(f);
      if (lw != last_writer.end()) {
        const auto& writer = h.cycles[lw->second.first];
        if (f < writer.commit_start + writer.blended_frames) {
          ++skipped_blended;
          continue;
        }
      }
      for (int k = 0; k < J3; ++k) ASSERT_NEAR(it->second[k], r.global_joints[w * J3 + k], 1e-4);
      ++context_checked;
    }
    // Re-planning really changes the frames it replaces (else (a) would prove nothing).
    if (c + 1 < h.cycles.size()) {
      const auto& n = h.cycles[c + 1];
      for (FrameIndex f = n.commit_start; f < std::min(r.commit_end, n.commit_end); ++f) {
        if (f < r.commit_start) continue;
        const size_t w1 = static_cast<size_t>(f - r.window_start),
                     w2 = static_cast<size_t>(f - n.window_start);
        for (int k = 0; k < J3; ++k)
          if (r.global_joints[w1 * J3 + k] != n.global_joints[w2 * J3 + k]) {
            ++replanned_diffs;
            break;
          }
      }
    }
  }
  EXPECT_GT(checked, 200u);
  EXPECT_GT(replanned_diffs, 0u);
  EXPECT_GT(context_checked, 2 * skipped_blended) << "most context frames must be exact";
  EXPECT_GT(skipped_blended, 0u) << "the default blend_frames should have blended some frames";
}

TEST(StreamCore, NewCommandStartsAtTheCommitBoundaryWithoutJumps) {
  Harness h;
  h.run_ticks(80);
  const FrameIndex end_before = h.buf.end();
  const auto out = h.core->submit({Command::Op::kSay, "run", std::nullopt, SayMode::kNow});
  ASSERT_TRUE(out.ok);
  EXPECT_EQ(out.understood.action, "run");
  h.run_ticks(150);
  FrameIndex first_new = -1;
  for (const auto& [f, s] : h.published_seg)
    if (s == out.segment_id) {
      first_new = f;
      break;
    }
  ASSERT_GE(first_new, end_before) << "the new segment overwrote committed frames";
  EXPECT_LE(first_new, end_before + 60);
  // Per-frame joint displacement at cycle boundaries is like anywhere else.
  const int J3 = h.gen->skeleton().joint_count() * 3;
  std::map<FrameIndex, bool> boundary;
  for (const auto& c : h.cycles) boundary[c.commit_start] = true;
  double max_in = 0, max_at = 0;
  for (auto it = std::next(h.published.begin()); it != h.published.end(); ++it) {
    const auto& prev = std::prev(it)->second;
    double m = 0;
    for (int k = 0; k < J3; ++k)
      m = std::max(m, static_cast<double>(std::fabs(it->second[k] - prev[k])));
    (boundary.count(it->first) ? max_at : max_in) =
        std::max(boundary.count(it->first) ? max_at : max_in, m);
  }
  EXPECT_GT(max_in, 0.0);
  EXPECT_LE(max_at, 1.5 * max_in + 1e-6);
}

TEST(StreamCore, RejectsBadCommandsWithReasons) {
  Harness h;
  auto o = h.core->submit({Command::Op::kSay, "   ", std::nullopt, SayMode::kNow});
  EXPECT_EQ(o.error_code, "empty_text");
  o = h.core->submit({Command::Op::kSay, std::string(300, 'a'), std::nullopt, SayMode::kNow});
  EXPECT_EQ(o.error_code, "too_long");
  o = h.core->submit({Command::Op::kSay, "walk", -1.0, SayMode::kNow});
  EXPECT_EQ(o.error_code, "bad_seconds");
  o = h.core->submit({Command::Op::kSay, "walk", std::nan(""), SayMode::kNow});
  EXPECT_EQ(o.error_code, "bad_seconds");
  o = h.core->submit({Command::Op::kSay, "juggle flaming torches", std::nullopt, SayMode::kNow});
  EXPECT_EQ(o.error_code, "unknown_action");
  EXPECT_FALSE(o.known_actions.empty());
  EXPECT_NE(o.message.find("walk"), std::string::npos);
}

TEST(StreamCore, RefusesQueueingWithoutEndButNeverStop) {
  StreamParams sp;
  sp.max_upcoming_segments = 5;
  Harness h(sp);
  size_t accepted = 0;
  CommandOutcome o;
  for (int i = 0; i < 20; ++i) {
    o = h.core->submit({Command::Op::kSay, "walk", 2.0, SayMode::kQueue});
    if (!o.ok) break;
    ++accepted;
  }
  EXPECT_EQ(accepted, 5u);
  EXPECT_EQ(o.error_code, "queue_full");
  EXPECT_NE(o.message.find("limit 5"), std::string::npos) << o.message;
  // Applying the commands does not free room: they are still ahead of the playhead.
  h.core->cycle(true);
  EXPECT_EQ(h.core->submit({Command::Op::kSay, "run", 2.0, SayMode::kQueue}).error_code,
            "queue_full");
  EXPECT_TRUE(h.core->submit({Command::Op::kStop, "", std::nullopt, SayMode::kNow}).ok);
  h.core->cycle(true);
  // The stop dropped the queue, so there is room again.
  EXPECT_TRUE(h.core->submit({Command::Op::kSay, "run", 2.0, SayMode::kQueue}).ok);
}

TEST(StreamCore, SlowModelDegradesAndReportsIt) {
  StreamParams sp;
  sp.max_lead_frames = 8;
  sp.horizon_frames = 12;
  sp.safety_frames = 6;
  sp.steps = 10;
  sp.min_steps = 4;
  FakeGeneratorParams fp;
  fp.delay_ms_per_frame = 5.0;  // a window costs far more than the frames it yields
  auto slow = make_fake_generator(fp);
  CommittedBuffer buf(slow->skeleton().joint_count());
  StreamCore core(sp, *slow, buf);
  EXPECT_FALSE(core.stats().degraded);
  for (int i = 0; i < 4; ++i) core.cycle(true);
  const auto s = core.stats();
  EXPECT_TRUE(s.degraded);
  EXPECT_LT(s.steps, 10);
  EXPECT_GE(s.steps, 4);
  EXPECT_EQ(s.lead_target_frames, 8);
  EXPECT_FALSE(s.degradation.empty());
}

TEST(Publisher, HoldsSmoothlyWhenTheModelFallsBehind) {
  auto gen = make_fake_generator();
  CommittedBuffer buf(gen->skeleton().joint_count());
  StreamParams sp;
  StreamCore core(sp, *gen, buf);
  core.cycle(true);  // one window, then the "model" stops
  PublisherParams pp;
  Publisher pub(pp, buf);
  std::vector<double> frames;
  pub.add_pose_consumer([&](const PoseFrame& f) { frames.push_back(f.frame); });
  for (int i = 0; i < 400; ++i) pub.tick(i * 20'000'000LL, 0);
  const auto st = pub.stats();
  EXPECT_EQ(st.underrun_events, 1u);
  EXPECT_GT(st.underrun_ticks, 0u);
  EXPECT_TRUE(st.holding);
  ASSERT_GT(frames.size(), 10u);
  EXPECT_NEAR(frames.back(), static_cast<double>(buf.end() - 2), 0.05);
  // Speed never jumps from full to zero: steps shrink gradually.
  double prev_step = frames[1] - frames[0];
  for (size_t i = 2; i < frames.size(); ++i) {
    const double step = frames[i] - frames[i - 1];
    EXPECT_LE(step, prev_step + 1e-9);
    EXPECT_GE(step, 0.0);
    if (prev_step > 0.3) {
      EXPECT_GT(step, 0.5 * prev_step - 1e-9) << "abrupt stop at tick " << i;
    }
    prev_step = step;
  }
}

TEST(Publisher, PosesPassThroughCommittedFramesAndSettle) {
  Harness h;
  h.run_ticks(200);
  size_t exact = 0;
  for (const auto& p : h.poses) {
    const double r = std::round(p.frame);
    if (std::fabs(p.frame - r) > 1e-9) continue;
    auto it = h.published.find(static_cast<FrameIndex>(r));
    if (it == h.published.end()) continue;
    for (size_t k = 0; k < it->second.size(); ++k) ASSERT_NEAR(p.joints[k], it->second[k], 1e-5);
    ++exact;
  }
  EXPECT_GT(exact, 10u);
  h.pub->settle(0.0);
  h.run_ticks(5);
  EXPECT_TRUE(h.pub->stats().settled);
  const double f = h.poses.back().frame;
  h.run_ticks(5);
  EXPECT_EQ(h.poses.back().frame, f);
  EXPECT_TRUE(h.poses.back().holding);
}

namespace {

// First model frame of segment `id` as handed to the publisher (-1 when none).
FrameIndex first_frame_of(const Harness& h, uint64_t id) {
  for (const auto& [f, s] : h.published_seg)
    if (s == id) return f;
  return -1;
}

}  // namespace

TEST(StreamCore, SayNowRunsAShortInterruptCycleAtTheCommitBoundary) {
  StreamParams sp;
  sp.interrupt_horizon_frames = 12;
  sp.interrupt_steps = 3;
  Harness h(sp);
  h.run_ticks(80);
  const size_t before = h.cycles.size();
  const FrameIndex end_before = h.buf.end();
  const double playhead = h.buf.playhead.load();
  const auto out = h.core->submit({Command::Op::kSay, "run", std::nullopt, SayMode::kNow});
  ASSERT_TRUE(out.ok);
  h.run_ticks(1);
  ASSERT_GT(h.cycles.size(), before);
  const CycleRecord r = h.cycles[before];  // a copy: later ticks grow (reallocate) h.cycles
  EXPECT_TRUE(r.interrupt);
  // The boundary is a few frames after the playhead (safety_frames plus the interrupt's own
  // cost, ~0 for the fake), not after a whole planned horizon, and never before taken frames.
  EXPECT_GE(r.commit_start, end_before);
  EXPECT_LE(static_cast<double>(r.commit_start) - playhead, sp.safety_frames + 2.0);
  EXPECT_EQ(r.commit_start, out.start_frame) << "the reply's estimate is exact here";
  EXPECT_EQ(r.steps, 3);
  EXPECT_LT(r.total_frames - r.context_frames, sp.horizon_frames);
  EXPECT_GE(r.total_frames - r.context_frames, 12);
  EXPECT_EQ(h.core->stats().last_mode, "interrupt");
  EXPECT_EQ(h.core->stats().interrupt_cycles, 1u);
  h.run_ticks(150);
  // The new segment starts exactly at the interrupt's boundary.
  EXPECT_EQ(first_frame_of(h, out.segment_id), r.commit_start);
  // Later cycles are normal again and use the full horizon.
  ASSERT_GT(h.cycles.size(), before + 2);
  EXPECT_FALSE(h.cycles.back().interrupt);
  EXPECT_EQ(h.cycles.back().total_frames - h.cycles.back().context_frames, sp.horizon_frames);
  EXPECT_EQ(h.core->stats().last_mode, "normal");
}

TEST(StreamCore, InterruptDisabledKeepsFullCycles) {
  StreamParams sp;
  sp.interrupt_horizon_frames = 0;
  Harness h(sp);
  h.run_ticks(60);
  ASSERT_TRUE(h.core->submit({Command::Op::kSay, "wave", std::nullopt, SayMode::kNow}).ok);
  h.run_ticks(60);
  for (const auto& c : h.cycles) {
    EXPECT_FALSE(c.interrupt);
    EXPECT_EQ(c.total_frames - c.context_frames, sp.horizon_frames);
  }
  EXPECT_EQ(h.core->stats().interrupt_cycles, 0u);
}

TEST(StreamCore, QueuedCommandDoesNotInterrupt) {
  Harness h;
  h.run_ticks(60);
  const size_t before = h.cycles.size();
  ASSERT_TRUE(h.core->submit({Command::Op::kSay, "wave", 2.0, SayMode::kQueue}).ok);
  h.run_ticks(1);
  ASSERT_GT(h.cycles.size(), before);
  EXPECT_FALSE(h.cycles[before].interrupt);
}

// A queue sent right after a `say now` (before any cycle applied it) is estimated to start when
// the said segment ends, and really starts there.
TEST(StreamCore, QueueAfterAPendingSayIsEstimatedAfterIt) {
  Harness h;
  h.run_ticks(60);
  const auto a = h.core->submit({Command::Op::kSay, "walk", 2.0, SayMode::kNow});
  const auto b = h.core->submit({Command::Op::kSay, "wave", 1.0, SayMode::kQueue});
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_EQ(b.start_frame, a.start_frame + 60);
  h.run_ticks(200);
  EXPECT_EQ(first_frame_of(h, a.segment_id), a.start_frame);
  EXPECT_EQ(first_frame_of(h, b.segment_id), b.start_frame);
}

// Many interrupts in a row: committed frames still never change, every new segment starts at
// the boundary announced in the reply (a few frames after the playhead), and the publisher
// never has to slow down.
TEST(StreamCore, RapidInterruptsKeepCommittedFramesAndNeverStarve) {
  StreamParams sp;
  sp.safety_frames = 4;
  Harness h(sp);
  h.run_ticks(60);
  const char* texts[] = {"walk forward", "wave", "run", "turn left"};
  std::vector<std::pair<uint64_t, FrameIndex>> sent;
  for (int i = 0; i < 12; ++i) {
    const auto o = h.core->submit({Command::Op::kSay, texts[i % 4], std::nullopt, SayMode::kNow});
    ASSERT_TRUE(o.ok);
    sent.emplace_back(o.segment_id, o.start_frame);
    h.run_ticks(25 + 7 * (i % 3));
  }
  h.run_ticks(60);
  const int J3 = h.gen->skeleton().joint_count() * 3;
  size_t interrupts = 0;
  std::map<FrameIndex, std::pair<size_t, size_t>> last_writer;
  for (size_t c = 0; c < h.cycles.size(); ++c) {
    const auto& r = h.cycles[c];
    interrupts += r.interrupt ? 1 : 0;
    ASSERT_GE(r.commit_start, r.committed_at_start);
    for (FrameIndex f = r.commit_start; f < r.commit_end; ++f)
      last_writer[f] = {c, static_cast<size_t>(f - r.window_start)};
  }
  for (const auto& [f, joints] : h.published) {
    const auto [c, w] = last_writer.at(f);
    for (int k = 0; k < J3; ++k)
      ASSERT_EQ(joints[k], h.cycles[c].global_joints[w * J3 + k]) << "frame " << f;
  }
  EXPECT_EQ(interrupts, sent.size());
  for (const auto& [id, start] : sent) EXPECT_EQ(first_frame_of(h, id), start);
  for (const auto& p : h.poses) ASSERT_FALSE(p.holding) << "publisher slowed at frame " << p.frame;
}

namespace {

// Wraps the fake; its first normal (cancellable) window blocks until cancelled, so the test
// can submit a command exactly while a normal cycle is in flight, without timing.
// The fake generator behind a WindowGenerator whose generate() a test can alter.
class WrappedFake : public WindowGenerator {
 public:
  std::unique_ptr<WindowGenerator> inner = make_fake_generator();
  int feature_dim() const override { return inner->feature_dim(); }
  double fps() const override { return inner->fps(); }
  const SkeletonInfo& skeleton() const override { return inner->skeleton(); }
  std::string describe() const override { return "wrapped fake"; }
  bool is_fake() const override { return true; }
  anim::Result<Understanding> understand(const std::string& t) override {
    return inner->understand(t);
  }
  std::vector<std::string> known_actions() const override { return inner->known_actions(); }
};

class BlockingGenerator final : public WrappedFake {
 public:
  std::atomic<bool> block{false}, entered{false}, saw_cancel{false};
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    if (block && req.cancel) {
      entered = true;
      for (int i = 0; i < 5000 && !req.cancel->load(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      block = false;
      if (req.cancel->load()) {
        saw_cancel = true;
        return anim::error(anim::Errc::kUnavailable, "cancelled");
      }
    }
    return inner->generate(req, out);
  }
};

}  // namespace

// Every window's sampled frames are lifted 5 cm above the context (a hard kink at each cycle
// boundary, as an imperfect inpainting leaves). With blend_frames the new plan fades in, so
// no published frame-to-frame step comes near the lift; without it the lift shows in full.
class LiftingGenerator final : public WrappedFake {
 public:
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    auto st = inner->generate(req, out);
    if (!st.is_ok()) return st;
    const size_t J3 = static_cast<size_t>(skeleton().joint_count()) * 3;
    ++calls;
    for (size_t f = static_cast<size_t>(req.context_frames);
         f < static_cast<size_t>(req.total_frames); ++f)
      for (size_t k = 1; k < J3; k += 3) out.joints[f * J3 + k] += (calls % 2 ? 0.05f : -0.05f);
    return st;
  }
  int calls = 0;
};

double largest_vertical_step(int blend_frames) {
  LiftingGenerator gen;
  CommittedBuffer buf{gen.skeleton().joint_count()};
  StreamParams sp;
  sp.blend_frames = blend_frames;
  StreamCore core(sp, gen, buf);
  PublisherParams pp;
  pp.rate_hz = 50;
  pp.fps = 30;
  Publisher pub(pp, buf);
  std::map<FrameIndex, std::vector<float>> published;
  pub.add_frame_consumer([&](const ModelFrame& f, const std::shared_ptr<const std::string>&) {
    published[f.index] = f.joints;
  });
  int64_t t_ns = 0;
  for (int i = 0; i < 600; ++i) {
    core.cycle();
    t_ns += 20'000'000;
    pub.tick(t_ns, t_ns);
  }
  EXPECT_GT(gen.calls, 8);
  double worst = 0;
  const std::vector<float>* prev = nullptr;
  for (const auto& [f, j] : published) {
    if (prev != nullptr)
      for (size_t k = 1; k < j.size(); k += 3)
        worst = std::max(worst, std::abs(static_cast<double>(j[k] - (*prev)[k])));
    prev = &j;
  }
  EXPECT_GT(published.size(), 300u);
  return worst;
}

TEST(StreamCore, BlendFadesTheNewPlanIn) {
  const double hard = largest_vertical_step(0);
  const double blended = largest_vertical_step(8);
  EXPECT_GT(hard, 0.09);  // the 10 cm swing between consecutive windows shows in full
  EXPECT_LT(blended, 0.5 * hard) << "hard " << hard << " blended " << blended;
}

TEST(StreamCore, SayNowCancelsTheNormalCycleInFlight) {
  BlockingGenerator gen;
  CommittedBuffer buf{gen.skeleton().joint_count()};
  StreamCore core(StreamParams{}, gen, buf);
  std::vector<CycleRecord> cycles;
  core.set_cycle_observer([&](const CycleRecord& r) { cycles.push_back(r); });
  ASSERT_TRUE(core.cycle(true));
  const FrameIndex end_before = buf.end();
  const FrameIndex plan_before = buf.plan_end();
  ModelFrame probe_before, probe_after;
  ASSERT_TRUE(buf.read(5, probe_before, nullptr));
  gen.block = true;
  std::thread th([&] { core.cycle(true); });
  for (int i = 0; i < 5000 && !gen.entered; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(gen.entered);
  const auto o = core.submit({Command::Op::kSay, "wave", std::nullopt, SayMode::kNow});
  ASSERT_TRUE(o.ok);
  th.join();
  EXPECT_TRUE(gen.saw_cancel);
  EXPECT_EQ(buf.plan_end(), plan_before) << "a cancelled cycle must change nothing";
  ASSERT_TRUE(buf.read(5, probe_after, nullptr));
  EXPECT_EQ(probe_after.joints, probe_before.joints);
  EXPECT_EQ(buf.readable_end(), plan_before) << "the cancelled cycle's freeze was lifted";
  EXPECT_EQ(core.stats().cancelled_cycles, 1u);
  EXPECT_EQ(core.stats().generator_errors, 0u);
  ASSERT_TRUE(core.cycle());  // due: the command is pending
  ASSERT_EQ(cycles.size(), 2u);
  EXPECT_TRUE(cycles.back().interrupt);
  EXPECT_EQ(cycles.back().commit_start, o.start_frame);
  EXPECT_GE(cycles.back().commit_start, end_before);
}

namespace {

// The fake, but every normal (cancellable) window takes `normal_ms` of real time, so the
// planner measures a slow normal cycle while the harness clock stays simulated.
class SlowNormalGenerator final : public WrappedFake {
 public:
  explicit SlowNormalGenerator(int normal_ms) : ms_(normal_ms) {}
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    if (req.cancel) std::this_thread::sleep_for(std::chrono::milliseconds(ms_));
    return inner->generate(req, out);
  }

 private:
  int ms_;
};

// A stream driven tick by tick on a simulated clock around SlowNormalGenerator: each tick runs
// a cycle if one is due, then one 50 Hz publisher tick.
struct SlowNormalRig {
  SlowNormalRig(int normal_ms, const StreamParams& sp)
      : gen(normal_ms), buf(gen.skeleton().joint_count()), core(sp, gen, buf), pub({}, buf) {
    core.set_cycle_observer([this](const CycleRecord& r) { cycles.push_back(r); });
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      core.cycle();
      t += 20'000'000;
      pub.tick(t, t);
    }
  }
  SlowNormalGenerator gen;
  CommittedBuffer buf;
  StreamCore core;
  Publisher pub;
  std::vector<CycleRecord> cycles;
  int64_t t = 0;
};

}  // namespace

namespace {

// The fake, but a window blocks while `gate` is set (any cycle, interrupt or not), so a test
// can submit while a cycle that has already applied its commands is generating.
class GateGenerator final : public WrappedFake {
 public:
  std::atomic<bool> gate{false}, entered{false};
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    if (gate) {
      entered = true;
      for (int i = 0; i < 5000 && gate; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return inner->generate(req, out);
  }
};

}  // namespace

// Issue #20: a `queue` sent right after a `say` (now) was estimated from the timeline as it
// was before the say whenever the cycle applying the say was still generating (0.61 s
// announced, 4.19 s real). The estimate must include commands received but not yet in effect.
TEST(StreamCore, QueueWhileTheCycleApplyingASayRunsIsEstimatedAfterIt) {
  GateGenerator gen;
  CommittedBuffer buf{gen.skeleton().joint_count()};
  StreamCore core(StreamParams{}, gen, buf);
  Publisher pub({}, buf);
  std::map<FrameIndex, uint64_t> seg;
  pub.add_frame_consumer([&](const ModelFrame& f, const std::shared_ptr<const std::string>&) {
    seg[f.index] = f.segment_id;
  });
  std::vector<CycleRecord> cycles;
  core.set_cycle_observer([&](const CycleRecord& r) { cycles.push_back(r); });
  int64_t t = 0;
  auto ticks = [&](int n) {
    for (int i = 0; i < n; ++i) {
      core.cycle();
      t += 20'000'000;
      pub.tick(t, t);
    }
  };
  ticks(60);
  const auto a = core.submit({Command::Op::kSay, "walk", 4.0, SayMode::kNow});
  ASSERT_TRUE(a.ok);
  gen.gate = true;
  std::thread th([&] { core.cycle(); });  // applies the say, then waits in generate()
  for (int i = 0; i < 5000 && !gen.entered; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(gen.entered);
  const auto b = core.submit({Command::Op::kSay, "wave", 1.0, SayMode::kQueue});
  gen.gate = false;
  th.join();
  ASSERT_TRUE(b.ok);
  ASSERT_FALSE(cycles.empty());
  const FrameIndex said_at = cycles.back().commit_start;
  EXPECT_EQ(said_at, a.start_frame);
  EXPECT_EQ(b.start_frame, said_at + 120) << "the queue follows the 4 s say";
  EXPECT_NEAR(b.starts_in_s, (static_cast<double>(b.start_frame) - buf.playhead.load()) / 30.0,
              1e-9);
  EXPECT_GT(b.starts_in_s, 3.5);
  ticks(300);
  FrameIndex first_b = -1;
  for (const auto& [f, s] : seg)
    if (s == b.segment_id) {
      first_b = f;
      break;
    }
  EXPECT_EQ(first_b, b.start_frame);
}

// The point of the provisional plan: a `say now` does not wait for the commit horizon that a
// slow normal cycle needs, only for the (cheap) interrupt cycle plus safety_frames.
TEST(StreamCore, SayNowLatencyDoesNotIncludeTheNormalCycle) {
  StreamParams sp;
  SlowNormalRig rig(200, sp);  // 200 ms = 6 frames per normal cycle -> horizon ~11 frames
  auto& core = rig.core;
  auto& buf = rig.buf;
  auto& cycles = rig.cycles;
  auto& pub = rig.pub;
  auto ticks = [&](int n) { rig.ticks(n); };
  ticks(40);
  // The first interrupt is planned with a guess (half a normal cycle); the second with its
  // measured cost, which is what steady operation sees.
  ASSERT_TRUE(core.submit({Command::Op::kSay, "walk", std::nullopt, SayMode::kNow}).ok);
  ticks(30);
  const auto st = core.stats();
  ASSERT_EQ(st.interrupt_cycles, 1u);
  ASSERT_GE(st.lead_target_frames, 9) << "the normal cycle should look slow to the planner";
  const double playhead = buf.playhead.load();
  const auto o = core.submit({Command::Op::kSay, "wave", std::nullopt, SayMode::kNow});
  ASSERT_TRUE(o.ok);
  ticks(1);
  ASSERT_FALSE(cycles.empty());
  ASSERT_TRUE(cycles.back().interrupt || cycles[cycles.size() - 2].interrupt);
  const double delay = static_cast<double>(o.start_frame) - playhead;
  EXPECT_LE(delay, sp.safety_frames + 2.0);
  EXPECT_LT(delay, st.lead_target_frames);
  ticks(60);
  FrameIndex last_interrupt = -1;
  for (const auto& c : cycles)
    if (c.interrupt) last_interrupt = c.commit_start;
  EXPECT_EQ(last_interrupt, o.start_frame);
  EXPECT_EQ(pub.stats().underrun_events, 0u);
}

// interrupt_context_frames shortens only the interrupt window's context; normal cycles keep
// context_frames, so the stream goes back to the full context right after the interrupt.
TEST(StreamCore, InterruptContextFramesAppliesToInterruptCyclesOnly) {
  StreamParams sp;
  sp.context_frames = 30;
  sp.interrupt_context_frames = 12;
  SlowNormalRig rig(100, sp);
  rig.ticks(120);  // long enough for 30 frames of history
  ASSERT_TRUE(rig.core.submit({Command::Op::kSay, "walk", std::nullopt, SayMode::kNow}).ok);
  rig.ticks(120);
  int interrupts = 0, normals_after = 0;
  bool seen_interrupt = false;
  for (const auto& c : rig.cycles) {
    if (c.interrupt) {
      ++interrupts;
      seen_interrupt = true;
      EXPECT_EQ(c.context_frames, 12);
    } else if (seen_interrupt) {
      ++normals_after;
      EXPECT_EQ(c.context_frames, 30);
    }
  }
  EXPECT_EQ(interrupts, 1);
  EXPECT_GE(normals_after, 1);
  EXPECT_EQ(rig.pub.stats().underrun_events, 0u);
}

namespace {
// The fake with a scripted jump-guard report per window, as the model generator hands one back.
class GuardReportingGenerator final : public WrappedFake {
 public:
  std::vector<JumpGuardWindow> script;  // window i reports script[i % size]
  size_t calls = 0;
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    auto st = inner->generate(req, out);
    if (st.is_ok()) out.jump_guard = script[calls++ % script.size()];
    return st;
  }
};
}  // namespace

// status generator.jump_guard: the stream adds up what the generator's guard did per window.
TEST(StreamCore, AddsUpWhatTheJumpGuardDid) {
  GuardReportingGenerator gen;
  gen.script = {{.ran = true, .jumps_found = 3, .jumps_left = 1, .max_step_m = 0.7},
                {.ran = true, .jumps_found = 0, .jumps_left = 0, .max_step_m = 0.2},
                {}};  // no guard ran (off, or non-finite output)
  CommittedBuffer buf(gen.skeleton().joint_count());
  StreamCore core({}, gen, buf);
  EXPECT_EQ(core.stats().jump_guard.windows, 0u);
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(core.cycle(true));
  ASSERT_EQ(core.stats().generator_errors, 0u) << core.stats().last_error;
  const auto t = core.stats().jump_guard;
  EXPECT_EQ(t.windows, 4u);
  EXPECT_EQ(t.jump_windows, 2u);
  EXPECT_EQ(t.left_windows, 2u);
  EXPECT_EQ(t.jumps_spread, 4u);
  EXPECT_EQ(t.jumps_left, 2u);
  EXPECT_EQ(t.max_step_m, 0.7);
}

TEST(CommittedBuffer, ReadingCommitsAndThePlanAfterItCanBeReplaced) {
  CommittedBuffer buf(2);
  std::vector<ModelFrame> plan(10);
  for (int i = 0; i < 10; ++i) {
    plan[static_cast<size_t>(i)].joints.assign(6, static_cast<float>(i));
    plan[static_cast<size_t>(i)].segment_id = 1;
  }
  ASSERT_TRUE(buf.replace_plan(0, plan));
  EXPECT_EQ(buf.end(), 0);  // nothing taken yet
  EXPECT_EQ(buf.plan_end(), 10);
  ModelFrame f;
  ASSERT_TRUE(buf.read(3, f, nullptr));
  EXPECT_EQ(buf.end(), 4);
  EXPECT_FALSE(buf.replace_plan(2, plan)) << "frames 2 and 3 were taken";
  EXPECT_FALSE(buf.replace_plan(11, plan)) << "a plan cannot leave a hole";
  // Freezing stops the reader at the boundary, but never before what it already took.
  EXPECT_EQ(buf.freeze_at(1), 4);
  EXPECT_EQ(buf.freeze_at(6), 6);
  EXPECT_EQ(buf.readable_end(), 6);
  EXPECT_FALSE(buf.read(6, f, nullptr));
  ASSERT_TRUE(buf.read(5, f, nullptr));
  std::vector<ModelFrame> repl(3);
  for (auto& r : repl) r.joints.assign(6, 100.f);
  ASSERT_TRUE(buf.replace_plan(6, repl));
  EXPECT_EQ(buf.plan_end(), 9);
  EXPECT_EQ(buf.readable_end(), 9);
  ASSERT_TRUE(buf.read(5, f, nullptr));
  EXPECT_EQ(f.joints[0], 5.f) << "taken frames keep their values";
  ASSERT_TRUE(buf.read(6, f, nullptr));
  EXPECT_EQ(f.joints[0], 100.f);
}

namespace {
// Wraps the fake and throws from generate() on request: what a bad_alloc deep in a model
// would look like to the stream core.
class ThrowingGenerator : public WindowGenerator {
 public:
  std::unique_ptr<WindowGenerator> inner = make_fake_generator();
  std::atomic<int> throws_left{0};
  int feature_dim() const override { return inner->feature_dim(); }
  double fps() const override { return inner->fps(); }
  const SkeletonInfo& skeleton() const override { return inner->skeleton(); }
  std::string describe() const override { return "throwing fake"; }
  bool is_fake() const override { return true; }
  anim::Result<Understanding> understand(const std::string& t) override {
    return inner->understand(t);
  }
  std::vector<std::string> known_actions() const override { return inner->known_actions(); }
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    if (throws_left.load() > 0) {
      --throws_left;
      throw std::bad_alloc();
    }
    return inner->generate(req, out);
  }
};
}  // namespace

TEST(GeneratorWorker, AnExceptionInACycleIsCountedAndTheStreamGoesOn) {
  ThrowingGenerator gen;
  CommittedBuffer buf(gen.skeleton().joint_count());
  StreamCore core({}, gen, buf);
  gen.throws_left = 3;
  GeneratorWorker worker(core);
  worker.start();
  for (int i = 0; i < 200 && buf.plan_end() < 60; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  worker.stop();
  const auto s = core.stats();
  EXPECT_EQ(s.generator_errors, 3u);
  EXPECT_NE(s.last_error.find("cycle failed"), std::string::npos) << s.last_error;
  EXPECT_GE(buf.plan_end(), 60) << "cycles after the failures must still plan frames";
}

namespace {

// Walks a tight circle turning `turn` rad per model frame: thousands of net turns in a test's
// worth of frames. One feature per frame (the turn); joints are root, hips and head in the
// window's local frame (frame 0 at the origin facing +z), so every window fits its context
// exactly and the joints' heading is known in closed form.
class CirclingGenerator final : public WindowGenerator {
 public:
  explicit CirclingGenerator(double turn) : turn_(turn) {
    skel_.joint_names = {"Hips", "Hip_L", "Hip_R", "Head"};
    skel_.parents = {-1, 0, 0, 0};
    skel_.hip_left = 1;
    skel_.hip_right = 2;
  }
  int feature_dim() const override { return 1; }
  double fps() const override { return 30.0; }
  const SkeletonInfo& skeleton() const override { return skel_; }
  std::string describe() const override { return "circling"; }
  bool is_fake() const override { return true; }
  anim::Result<Understanding> understand(const std::string&) override { return Understanding{}; }
  std::vector<std::string> known_actions() const override { return {}; }
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    const int T = req.total_frames;
    out.features.assign(static_cast<size_t>(T), static_cast<float>(turn_));
    out.joints.assign(static_cast<size_t>(T) * 12, 0.f);
    double x = 0, z = 0;
    for (int i = 0; i < T; ++i) {
      const double yaw = turn_ * i, c = std::cos(yaw), s = std::sin(yaw);
      // Body frame (x to the left, z forward) rotated by R_y(yaw) as GroundTransform does.
      const double body[4][3] = {{0, 0.9, 0}, {0.1, 0.85, 0}, {-0.1, 0.85, 0}, {0, 1.6, 0.05}};
      for (int j = 0; j < 4; ++j) {
        float* o = &out.joints[static_cast<size_t>(i * 4 + j) * 3];
        o[0] = static_cast<float>(c * body[j][0] + s * body[j][2] + x);
        o[1] = static_cast<float>(body[j][1]);
        o[2] = static_cast<float>(-s * body[j][0] + c * body[j][2] + z);
      }
      x += 0.05 * s;
      z += 0.05 * c;
    }
    return anim::Status::ok();
  }

 private:
  double turn_;
  SkeletonInfo skel_;
};

double angle_diff(double a, double b) { return std::remainder(a - b, 2 * 3.14159265358979323846); }

}  // namespace

// The published heading (ModelFrame::root_yaw, and root_quat of the poses at model frames) stays
// the joints' heading after thousands of net turns (a day of walking in circles): the unwrapped
// yaw must not pick up the rounding of a float accumulation.
TEST(StreamCore, HeadingStaysOnTheBodyOverThousandsOfTurns) {
  CirclingGenerator gen(2.0);  // < pi per frame, so unwrapping is unambiguous
  CommittedBuffer buf{gen.skeleton().joint_count()};
  StreamCore core(StreamParams{}, gen, buf);
  Publisher pub({}, buf);
  double worst_frame = 0, worst_pose = 0, last_yaw = 0;
  size_t frames = 0, poses = 0;
  pub.add_frame_consumer([&](const ModelFrame& f, const std::shared_ptr<const std::string>&) {
    const double h = heading_from_joints(f.joints.data(), 1, 2, -1, -1);
    worst_frame = std::max(worst_frame, std::fabs(angle_diff(f.root_yaw, h)));
    last_yaw = f.root_yaw;
    ++frames;
  });
  pub.add_pose_consumer([&](const PoseFrame& p) {
    // At a model frame the pose is that frame (between frames the joints of a body turning
    // 2 rad per frame interpolate to no meaningful heading).
    if (std::fabs(p.frame - std::round(p.frame)) > 1e-6) return;
    const double h = heading_from_joints(p.joints.data(), 1, 2, -1, -1);
    const double q = 2 * std::atan2(static_cast<double>(p.root_quat[1]), p.root_quat[3]);
    worst_pose = std::max(worst_pose, std::fabs(angle_diff(q, h)));
    ++poses;
  });
  int64_t t = 0;
  const double turns = 6000;
  while (last_yaw < turns * 2 * 3.14159265358979323846) {
    core.cycle();
    t += 20'000'000;
    pub.tick(t, t);
    ASSERT_LT(t, 3600LL * 1'000'000'000) << "the stream stalled";
  }
  EXPECT_GT(frames, 18000u);
  EXPECT_GT(poses, 1000u);
  EXPECT_EQ(core.stats().generator_errors, 0u);
  EXPECT_LT(worst_frame, 1e-6) << "root_yaw left the joints' heading";
  EXPECT_LT(worst_pose, 1e-5) << "root_quat left the joints' heading";
}

// Segment ids are not in play order (an idle filler allocated by a cycle gets a higher id than
// a command submitted before it and played after it): pruning the segment texts must keep every
// text a held frame refers to, whatever its id.
TEST(CommittedBuffer, KeepsTheTextsOfHeldFramesWhateverTheirIds) {
  CommittedBuffer buf(1);
  for (uint64_t id = 1; id <= 400; ++id) buf.register_segment(id, "text " + std::to_string(id));
  std::vector<ModelFrame> plan(20);
  for (size_t i = 0; i < plan.size(); ++i) {
    plan[i].joints.assign(3, 0.f);
    plan[i].segment_id = i < 10 ? 400 : 7;  // the filler (400) plays first, then the command
  }
  ASSERT_TRUE(buf.replace_plan(0, plan));
  std::shared_ptr<const std::string> text;
  ModelFrame f;
  ASSERT_TRUE(buf.read(15, f, &text));
  ASSERT_TRUE(text);
  EXPECT_EQ(*text, "text 7");
  ASSERT_TRUE(buf.read(5, f, &text));
  EXPECT_EQ(*text, "text 400");
}

TEST(CommittedBuffer, DropsTheTextsNoHeldFrameRefersTo) {
  CommittedBuffer buf(1);
  std::vector<ModelFrame> plan(8);
  for (auto& f : plan) f.joints.assign(3, 0.f);
  for (uint64_t id = 1; id <= 2000; ++id) {
    buf.register_segment(id, "text " + std::to_string(id));
    if (id % 100 != 0) continue;
    for (size_t i = 0; i < plan.size(); ++i) plan[i].segment_id = i < 4 ? id : id - 50;
    ASSERT_TRUE(buf.replace_plan(0, plan));
    EXPECT_LE(buf.segment_texts(), 257u);
  }
  std::shared_ptr<const std::string> text;
  ModelFrame f;
  ASSERT_TRUE(buf.read(6, f, &text));
  ASSERT_TRUE(text);
  EXPECT_EQ(*text, "text 1950");
}

namespace {
// Every window fails, as with a broken CUDA context; can be healed.
class FailingGenerator final : public WrappedFake {
 public:
  std::atomic<int> calls{0};
  std::atomic<bool> failing{true};
  anim::Status generate(const WindowRequest& req, WindowResult& out) override {
    ++calls;
    if (failing) return anim::error(anim::Errc::kInternal, "torch: CUDA error");
    return inner->generate(req, out);
  }
};

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

// A persistent generator error leaves a cycle due forever: the worker must back off instead of
// retrying at once (a pinned core, and the stream core's lock hammered next to the publisher).
TEST(GeneratorWorker, BacksOffWhileTheGeneratorKeepsFailing) {
  FailingGenerator gen;
  CommittedBuffer buf(gen.skeleton().joint_count());
  StreamCore core({}, gen, buf);
  GeneratorWorker worker(core);
  worker.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const int calls = gen.calls.load();
  const auto t0 = std::chrono::steady_clock::now();
  worker.stop();
  EXPECT_LT(ms_since(t0), 1000.0);
  // 5 ms doubling to 160 ms: 8 attempts in 500 ms (fewer on a loaded machine).
  EXPECT_GE(calls, 2) << "it must keep retrying";
  EXPECT_LT(calls, 30);
  EXPECT_EQ(core.stats().generator_errors, static_cast<uint64_t>(gen.calls.load()));
  EXPECT_GE(core.consecutive_failures(), 2u);
}

// The retry wait gives way to stop() and to a command (wake()). A long backoff makes the
// difference plain: 200 ms doubling, so after the 4th attempt (at ~1.4 s) the next is ~1.6 s off.
struct LongBackoffRig {
  FailingGenerator gen;
  CommittedBuffer buf{gen.skeleton().joint_count()};
  StreamCore core{{}, gen, buf};
  GeneratorWorker worker{core};
  LongBackoffRig() {
    worker.set_retry_backoff(std::chrono::milliseconds(200), std::chrono::seconds(20));
    worker.start();
    for (int i = 0; i < 1000 && gen.calls.load() < 4; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
};

TEST(GeneratorWorker, StopDoesNotWaitOutTheRetryBackoff) {
  LongBackoffRig rig;
  ASSERT_GE(rig.gen.calls.load(), 4);
  const auto t0 = std::chrono::steady_clock::now();
  rig.worker.stop();
  EXPECT_LT(ms_since(t0), 800.0);
}

TEST(GeneratorWorker, ACommandDoesNotWaitOutTheRetryBackoff) {
  LongBackoffRig rig;
  ASSERT_GE(rig.gen.calls.load(), 4);
  rig.gen.failing = false;
  ASSERT_TRUE(rig.core.submit({Command::Op::kSay, "wave", std::nullopt, SayMode::kNow}).ok);
  const auto t0 = std::chrono::steady_clock::now();
  rig.worker.wake();
  while (rig.core.consecutive_failures() > 0 && ms_since(t0) < 5000)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_LT(ms_since(t0), 800.0);
  EXPECT_EQ(rig.core.consecutive_failures(), 0u) << "a success ends the backoff";
  EXPECT_EQ(rig.core.stats().commands_applied, 1u);
  rig.worker.stop();
}

namespace {

size_t frames_of(const std::map<FrameIndex, uint64_t>& seg, uint64_t id) {
  size_t n = 0;
  for (const auto& [f, s] : seg) n += s == id;
  return n;
}

}  // namespace

// docs/protocol.md: a bounded segment spans round(seconds x fps) model frames (at least one),
// cut short only by a later `say now` or `stop`. A queue sent while it plays, once the cycles
// have planned the automatic idle after it, follows it instead of cutting it.
TEST(StreamCore, ABoundedSegmentSpansSecondsTimesFpsFrames) {
  Harness h;
  h.run_ticks(60);
  const auto walk = h.core->submit({Command::Op::kSay, "walk", 4.0, SayMode::kNow});
  ASSERT_TRUE(walk.ok);
  h.run_ticks(150);  // 90 frames into the walk: the plan already holds the idle after it
  bool idle_planned = false;
  for (const auto& s : h.core->stats().upcoming) idle_planned = idle_planned || s.idle;
  ASSERT_TRUE(idle_planned);
  const auto wave = h.core->submit({Command::Op::kSay, "wave", 1.01, SayMode::kQueue});
  ASSERT_TRUE(wave.ok);
  EXPECT_EQ(wave.start_frame, walk.start_frame + 120);
  h.run_ticks(200);
  const auto tiny = h.core->submit({Command::Op::kSay, "bow", 0.01, SayMode::kNow});
  ASSERT_TRUE(tiny.ok);
  h.run_ticks(100);
  EXPECT_EQ(first_frame_of(h, walk.segment_id), walk.start_frame);
  EXPECT_EQ(frames_of(h.published_seg, walk.segment_id), 120u);
  EXPECT_EQ(first_frame_of(h, wave.segment_id), walk.start_frame + 120);
  EXPECT_EQ(frames_of(h.published_seg, wave.segment_id), 30u);  // lround(1.01 * 30)
  EXPECT_EQ(frames_of(h.published_seg, tiny.segment_id), 1u);   // never less than one frame
}

// docs/protocol.md "pose": `frame` never decreases, `root_pos` is joint 0 (the same float32
// values), and a pose between two model frames carries the segment of the nearer one (of the
// later one at exactly half way).
TEST(Publisher, PosesCarryTheNearestFramesSegmentAndNeverGoBack) {
  Harness h;
  h.run_ticks(60);
  for (int i = 0; i < 6; ++i) {
    const char* texts[] = {"walk", "wave", "run"};
    ASSERT_TRUE(h.core->submit({Command::Op::kSay, texts[i % 3], std::nullopt, SayMode::kNow}).ok);
    h.run_ticks(17 + 5 * i);
  }
  h.run_ticks(60);
  ASSERT_GT(h.poses.size(), 200u);
  size_t checked = 0, changes = 0;
  for (size_t k = 0; k < h.poses.size(); ++k) {
    const PoseFrame& p = h.poses[k];
    EXPECT_EQ(p.root_pos[0], p.joints[0]);
    EXPECT_EQ(p.root_pos[1], p.joints[1]);
    EXPECT_EQ(p.root_pos[2], p.joints[2]);
    if (k > 0) {
      ASSERT_GE(p.frame, h.poses[k - 1].frame) << "pose " << k;
      changes += p.segment_id != h.poses[k - 1].segment_id;
    }
    const auto it = h.published_seg.find(static_cast<FrameIndex>(std::floor(p.frame + 0.5)));
    if (it == h.published_seg.end()) continue;
    EXPECT_EQ(p.segment_id, it->second) << "pose at frame " << p.frame;
    ++checked;
  }
  EXPECT_GT(checked, 200u);
  EXPECT_GE(changes, 6u);
}
