#pragma once
// The generator seen by the stream: given a window (committed context frames held fixed plus
// upcoming frames with per-frame text conditions) it returns features and joint positions of
// the whole window. The real implementation wraps the FlowMDM bundle (runtime/engine); tests
// use FakeWindowGenerator. Called from the generator thread only (non-RT, may be slow).
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/stream/types.hpp"

namespace anim::stream {

// What the text front-end made of a command (reported back to the client).
struct Understanding {
  std::string action;  // the action the text maps to
  std::vector<std::string> known_words;
  std::vector<std::string> unknown_words;
};

enum class PeMode { kRpe, kBpe };

struct WindowSegment {
  std::string text;
  int first = 0;   // first window frame of this segment (may be < 0 when it began earlier)
  int length = 0;  // frames of this segment inside the window
  int offset = 0;  // frames of the segment before the window (for segment-relative APE)
};

struct WindowRequest {
  int context_frames = 0;    // frames [0, context) are known and must not change
  int total_frames = 0;      // context + upcoming
  std::vector<float> known;  // [context * F] features of the context frames
  // [context * J * 3] the joints published for the context frames (stream frame; empty =
  // unknown). A decode that fits positions over time (fused) keeps them, so the new frames
  // continue what was shown instead of the context's own per-frame decode.
  std::vector<float> known_joints;
  std::vector<WindowSegment> segments;  // cover [0, total) in order
  std::vector<int> frame_segment;       // [total] index into segments per frame
  PeMode pe_mode = PeMode::kRpe;        // kBpe when a segment starts inside the upcoming part
  int steps = 10;                       // sampler steps (degradation lowers it)
  double guidance = -1.0;               // CFG scale for this window; < 0: the generator's default
  // Set by the stream when the result is no longer wanted (a `say now` arrived): generators
  // should stop at the next sampler step and return an error; the window is then discarded.
  const std::atomic<bool>* cancel = nullptr;
  uint64_t seed = 0;
};

// What the generator's jump guard (runtime/generate/jump_guard.hpp) did to one window's new
// frames; all zero when no guard ran (guard off, the fake, non-finite output).
struct JumpGuardWindow {
  bool ran = false;
  int jumps_found = 0;      // one-frame joint steps above the limit before the guard
  int jumps_left = 0;       // ... still above it after the guard
  double max_step_m = 0.0;  // largest one-frame joint step before it (m; context included)
  int flickers_found = 0;   // frames out of line with their neighbours before the guard
  int flickers_left = 0;    // ... after it
};

struct WindowResult {
  std::vector<float> features;  // [total * F]; rows [0, context) equal request.known
  std::vector<float> joints;    // [total * J * 3] in the window's local frame:
                                // root of frame 0 at x = z = 0, heading 0 (y up, m)
  JumpGuardWindow jump_guard;
};

class WindowGenerator {
 public:
  virtual ~WindowGenerator() = default;
  virtual int feature_dim() const = 0;
  virtual double fps() const = 0;
  virtual const SkeletonInfo& skeleton() const = 0;
  // Human-readable model identity for status/meta (e.g. bundle path, "fake").
  virtual std::string describe() const = 0;
  virtual bool is_fake() const = 0;
  // Validates a command text; an error names the known actions. May be called from a command
  // thread while generate() runs on the generator thread (implementations synchronise).
  virtual Result<Understanding> understand(const std::string& text) = 0;
  virtual std::vector<std::string> known_actions() const = 0;
  virtual Status generate(const WindowRequest& req, WindowResult& out) = 0;
  // The most denoising steps a window may take: the model's diffusion_steps.
  virtual int max_steps() const { return 1000; }
};

}  // namespace anim::stream
