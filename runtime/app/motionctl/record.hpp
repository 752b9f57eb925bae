#pragma once
// `motionctl record`: the stream file format (docs/protocol.md "Recorded stream files"):
// BASE.npy float32 [N, J, 3] joint positions at the model rate, BASE.json the sidecar
// (fps, joint names/parents, segments with record-relative frame ranges, gaps).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/msgpack/frame_codec.hpp"
#include "transports/msgpack/value.hpp"

namespace anim::motionctl {

struct Recording {
  mpk::Value meta;                        // last "meta" message seen (nil if none)
  std::vector<mpk::DecodedFrame> frames;  // "frame" messages in arrival order
};

// Gaps up to this many frames (messages dropped by a slow subscriber) are filled. A larger
// forward jump cannot be drops: the recording stops after 5 s without messages, which is 150
// frames at 30 fps. It is another stream or a corrupt index, and filling it would allocate
// without bound (one bad index of 1e12 would end the recorder in bad_alloc and lose the file).
inline constexpr uint64_t kMaxFilledGap = 300;

// What a recording does with one arriving frame.
enum class Arrival {
  kKept,
  kRestarted,  // index went back: motiond restarted; the recording ends before this frame
  kJumped,     // index went forward by more than kMaxFilledGap; ends before this frame
};

class Recorder {
 public:
  Arrival add(mpk::DecodedFrame f);
  void set_meta(mpk::Value meta) { rec_.meta = std::move(meta); }
  const Recording& recording() const { return rec_; }
  size_t size() const { return rec_.frames.size(); }
  int64_t newest() const { return newest_; }

 private:
  Recording rec_;
  int64_t newest_ = std::numeric_limits<int64_t>::min();
};

// Writes BASE.npy + BASE.json (BASE = path without a trailing ".npy"). Fills missing indices
// (dropped messages) by linear interpolation and lists them in "filled_frames". Frames after a
// gap larger than kMaxFilledGap are left out (Recorder never passes such frames on).
Status write_recording(const std::string& path, const Recording& r, const std::string& source);

}  // namespace anim::motionctl
