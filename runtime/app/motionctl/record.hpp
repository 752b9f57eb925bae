#pragma once
// `motionctl record`: the stream file format (docs/protocol.md "Recorded stream files"):
// BASE.npy float32 [N, J, 3] joint positions at the model rate, BASE.json the sidecar
// (fps, joint names/parents, segments with record-relative frame ranges, gaps).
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

// Writes BASE.npy + BASE.json (BASE = path without a trailing ".npy"). Fills missing indices
// (dropped messages) by linear interpolation and lists them in "filled_frames".
Status write_recording(const std::string& path, const Recording& r, const std::string& source);

}  // namespace anim::motionctl
