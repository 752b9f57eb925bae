#pragma once
// The planner of the rolling window: applies commands to the timeline at the cycle's boundary,
// builds each window (context before the boundary + upcoming frames with per-frame
// conditions), runs the generator, places the result in the global frame and hands it to the
// CommittedBuffer as the new provisional plan. Frames the publisher has taken (end() of the
// buffer) are final; the plan after them may still be replaced, which is what lets a `say now`
// start a few frames after the playhead. Single-threaded logic: GeneratorWorker drives
// cycle(); submit() is thread-safe.
#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/stream/committed_buffer.hpp"
#include "runtime/stream/timeline.hpp"
#include "runtime/stream/window_generator.hpp"

namespace anim::stream {

struct StreamParams {
  int context_frames = 30;  // committed frames given to the model as known context
  int horizon_frames = 60;  // upcoming frames re-sampled per cycle
  // The last lookahead_frames of each window are normally not played: the next cycle starts
  // before them and re-samples them with a future of their own in view (the model denoises a
  // window jointly, so frames near its end are the least settled). Larger = more cycles.
  int lookahead_frames = 30;
  // A normal cycle's new plan is cross-faded into the old one over this many frames after its
  // boundary (weights with zero first and second derivatives at both ends): replacement
  // inpainting holds the context exactly but leaves a kink where the sampled frames begin.
  // Interrupt cycles and cycles that applied a command are never blended (the new segment
  // must start at its boundary). 0 = off.
  int blend_frames = 8;
  // Frames kept between the playhead and a cycle's boundary on top of 1.3x the measured cycle
  // time. The publisher plays up to 2 frames before the boundary (interpolation look-ahead)
  // and slows within its soft_frames of that, so the margin of an interrupt cycle over its
  // estimate is 0.3x the estimate + safety_frames - 2 - soft_frames (+ the rounding of the
  // boundary up to a whole frame). It is also the command latency's main term.
  int safety_frames = 3;
  int min_commit_frames = 2;  // a cycle commits at least this many frames
  int max_lead_frames = 50;   // degradation cap of the commit horizon
  int steps = 10;             // sampler steps at full quality
  int min_steps = 3;          // degradation floor
  bool use_bpe = true;        // BPE (APE first steps) when a segment starts in the window
  // Interrupt cycle: a pending `say now`/`stop` runs at once with a small window so the new
  // segment's first frames are committed quickly; later normal cycles re-sample the rest.
  // 0 disables it (every cycle uses horizon_frames/steps). The horizon is raised to what the
  // commit horizon needs, so the following normal cycle never starves the publisher.
  int interrupt_horizon_frames = 15;
  int interrupt_steps = 4;  // capped by the current (possibly degraded) steps
  // Context frames of an interrupt window (-1 = context_frames). Fewer make the cycle that a
  // new command waits for cheaper; the normal cycles after it see the full context again.
  int interrupt_context_frames = -1;
  double interrupt_guidance = 1.0;  // 1 = conditional only (one forward per step); <0 = model's
  uint64_t seed = 1;
  std::string idle_text = "respond";
  double queue_after_open_s = 3.0;  // an open segment plays this long before a queued one
  double max_segment_s = 120.0;
  size_t max_text_chars = 256;  // characters (UTF-8 code points) after trimming
  // Segments that may wait ahead of the playhead (planned or not yet applied). Each one is
  // copied into every status message, so a client queueing without end would grow memory and
  // the status the publisher thread builds; `stop` is never refused.
  size_t max_upcoming_segments = 64;
};

enum class SayMode { kNow, kQueue };

struct Command {
  enum class Op { kSay, kStop } op = Op::kSay;
  std::string text;
  std::optional<double> seconds;  // empty = until replaced
  SayMode mode = SayMode::kNow;
};

struct CommandOutcome {
  bool ok = false;
  std::string error_code;  // empty_text, too_long, bad_seconds, unknown_action, ...
  std::string message;
  uint64_t segment_id = 0;     // id the stream will carry for the new segment
  FrameIndex start_frame = 0;  // estimated first model frame of the new segment
  double starts_in_s = 0.0;    // estimated delay until it is published
  Understanding understood;
  std::vector<std::string> known_actions;  // filled on unknown_action
};

struct StreamStats {
  uint64_t cycles = 0;
  uint64_t commands_applied = 0;
  uint64_t generator_errors = 0;
  std::string last_error;
  double last_cycle_ms = 0, ema_cycle_ms = 0, max_cycle_ms = 0;  // normal cycles
  uint64_t interrupt_cycles = 0;
  uint64_t cancelled_cycles = 0;  // normal cycles abandoned because a `say now` arrived
  double last_interrupt_ms = 0, ema_interrupt_ms = 0, max_interrupt_ms = 0;
  std::string last_mode;  // "normal" or "interrupt": which kind of cycle ran last
  int last_window_frames = 0, last_steps = 0;
  double generated_frames = 0, generation_s = 0;  // real-time factor = frames/fps/seconds
  int steps = 0;
  int lead_target_frames = 0;
  bool degraded = false;
  std::string degradation;  // human-readable reason, empty when at full quality
  float last_align_rms_m = 0;
  // The generator's jump guard over every window generated (WindowResult::jump_guard).
  struct JumpGuardTotals {
    uint64_t windows = 0;       // windows the guard ran on
    uint64_t jump_windows = 0;  // ... in which it found jumps
    uint64_t left_windows = 0;  // ... in which jumps were left after it
    uint64_t jumps_spread = 0;  // jumps found and not left
    uint64_t jumps_left = 0;
    double max_step_m = 0.0;         // largest one-frame joint step seen before the guard (m)
    uint64_t flickers_smoothed = 0;  // frames out of line with their neighbours, smoothed
    uint64_t flickers_left = 0;
  } jump_guard;
  FrameIndex committed_end = 0;  // frames the publisher has taken
  FrameIndex plan_end = 0;       // end of the provisional plan
  uint64_t current_segment_id = 0;
  std::string current_text;
  std::vector<Segment> upcoming;  // timeline from the commit boundary on
};

// What one cycle saw: for the committed-frames test and debugging.
struct CycleRecord {
  uint64_t cycle = 0;
  FrameIndex window_start = 0;        // global index of window frame 0
  FrameIndex commit_start = 0;        // the cycle's boundary: first frame of the plan it wrote
  FrameIndex commit_end = 0;          // one past the last frame of that plan
  FrameIndex committed_at_start = 0;  // buffer end() (frames taken) when the cycle started
  int context_frames = 0;
  int total_frames = 0;
  PeMode pe_mode = PeMode::kRpe;
  int steps = 0;
  bool interrupt = false;  // short interrupt cycle (see StreamParams::interrupt_horizon_frames)
  int blended_frames = 0;  // plan frames from commit_start faded in from the old plan
  std::vector<float> global_joints;  // [total * J * 3] after placement
};

class StreamCore {
 public:
  StreamCore(StreamParams p, WindowGenerator& gen, CommittedBuffer& buf);

  // Thread-safe, returns at once; the command is applied at the next cycle's commit boundary.
  CommandOutcome submit(const Command& c);
  // Runs one cycle if one is due (or `force`); returns true when it ran.
  bool cycle(bool force = false);
  // After cycle() threw (e.g. bad_alloc): drop that cycle as if the generator had failed, so
  // the old plan plays on and the next cycle can run.
  void abandon_cycle(const std::string& why) noexcept;
  // Whether a cycle is due now: a command is pending or the plan is running low.
  bool due() const;
  // Cycles in a row that failed (generator error or abandon_cycle()); 0 once a cycle placed
  // its plan. A cancelled cycle is not a failure. Thread-safe.
  uint32_t consecutive_failures() const noexcept { return failures_in_row_.load(); }
  StreamStats stats() const;
  void set_cycle_observer(std::function<void(const CycleRecord&)> f) { observer_ = std::move(f); }
  void update_params(const StreamParams& p);  // hot reload (SIGHUP); shapes may change
  double fps() const { return gen_.fps(); }
  WindowGenerator& generator() { return gen_; }

 private:
  size_t apply_pending(FrameIndex commit);  // returns the number of commands applied
  // Cross-fades window rows [ctx, ctx + frames) of the placed joints (frames B...) from the old
  // plan's joints (still in rows_) to the new ones; stops where the old plan ends.
  // Returns how many frames were blended.
  int blend_into_old_plan(FrameIndex B, int ctx, int frames, std::vector<float>& global) const;
  void degrade(double cycle_ms);
  void record_interrupt(double cycle_ms);
  bool interrupt_pending() const;  // caller holds mu_
  // Frames between the playhead and an interrupt cycle's boundary (caller holds mu_).
  double interrupt_lead_frames(const StreamParams& p) const;

  // What one cycle took and planned: filled by begin_cycle() and plan_window(), read by the
  // steps after them.
  struct CyclePlan {
    StreamParams p;  // snapshot at the start of the cycle
    int steps = 0;   // sampler steps (fewer for an interrupt)
    int lead = 0;    // commit horizon (frames between playhead and boundary)
    bool interrupt = false;
    FrameIndex committed_at_start = 0;  // buffer end() when the cycle started
    FrameIndex B = 0;                   // the boundary: first frame of the new plan
    size_t applied = 0;                 // commands applied at B
    int ctx = 0, H = 0, T = 0;          // context, new and total window frames
    FrameIndex W0 = 0;                  // the window's first frame (B - ctx)
    size_t r0 = 0;                      // index of W0 in rows_
    std::vector<Segment> segs;          // the timeline's segments over the window
    WindowRequest req;
  };
  // The window's joints placed in the stream frame.
  struct PlacedWindow {
    std::vector<float> global;  // [T * J * 3]
    float rms = 0;              // fit residual on the context [m]
    int blended = 0;            // new frames cross-faded from the old plan
  };
  // Joints that define the heading.
  struct FacingJoints {
    int lh = -1, rh = -1, ls = -1, rs = -1;
  };
  // Takes the commands: snapshots the parameters, freezes the reader at the boundary and
  // applies the pending commands there.
  CyclePlan begin_cycle();
  // Plans the window: context and horizon sizes, segments and known frames of the request.
  void plan_window(CyclePlan& c);
  // Runs the generator (timed into `ms`); a window of the wrong size is an error.
  Status run_generator(const CyclePlan& c, WindowResult& res, double& ms);
  // Ends a cycle whose generator failed or was cancelled: the old plan plays on.
  void fail_cycle(const Status& st);
  // Fits the window onto the context in the stream frame and blends it into the old plan.
  PlacedWindow place_window(const CyclePlan& c, const WindowResult& res) const;
  // The skeleton's hips and shoulders (named, else looked up by common names).
  FacingJoints facing_joints() const;
  // Commits the frames: replaces the plan from B on (rows and buffer) and drops old context.
  // Returns whether the buffer took the plan.
  bool commit_frames(const CyclePlan& c, const WindowResult& res, const PlacedWindow& w);
  // Hands the cycle's record to the observer.
  void report_cycle(const CyclePlan& c, const PlacedWindow& w) const;
  // Adds up what the jump guard did to one window (caller holds mu_).
  void add_jump_guard(const JumpGuardWindow& jg);
  // Updates the statistics, the commit horizon and the status timeline after a generated
  // window.
  void finish_cycle(const CyclePlan& c, const WindowResult& res, const PlacedWindow& w, bool placed,
                    double ms);

  // Features and placed joints of the plan, kept from context_frames before the committed
  // end to the plan end: the context of any later boundary.
  struct PlanRow {
    std::vector<float> features;
    std::vector<float> joints;
    double yaw = 0;        // ModelFrame::root_yaw
    bool blended = false;  // joints cross-faded from an older plan: they no longer match features
  };

  StreamParams p_;
  WindowGenerator& gen_;
  CommittedBuffer& buf_;
  Timeline timeline_;
  // The timeline as it will be (guarded by mu_): timeline_ as of the last apply_pending(),
  // plus every command accepted since, applied at its estimated boundary. Replies estimate
  // from it, so they count the commands received before them, applied yet or not.
  Timeline forecast_;
  std::deque<PlanRow> rows_;
  FrameIndex rows_first_ = 0;  // global index of rows_[0]
  int steps_;
  int lead_target_;
  mutable std::mutex mu_;  // guards pending_, stats_, p_ copy for submit
  std::vector<Command> pending_;
  std::vector<uint64_t> pending_ids_;
  uint64_t reserved_ids_ = 0;  // ids handed out by submit() before apply
  StreamStats stats_;
  bool cycle_running_ = false;
  bool interrupt_running_ = false;
  std::atomic<bool> cancel_{false};  // the running normal cycle's result is obsolete
  std::atomic<uint32_t> failures_in_row_{0};
  std::function<void(const CycleRecord&)> observer_;
};

}  // namespace anim::stream
