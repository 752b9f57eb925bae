#pragma once
// Wire format of the pose stream (docs/protocol.md, "Stream"): the payload frame of each
// [topic, payload] message. Encoders reuse their buffer, so steady-state publishing does not
// allocate. decode_* are for clients/tests (motionctl, record) and never throw.
#include <cstdint>
#include <msgpack.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/msgpack/value.hpp"

namespace anim::mpk {

// One interpolated pose at the output rate (topic "pose").
struct PoseView {
  uint64_t seq = 0;
  int64_t t_mono_ns = 0, t_wall_ns = 0;
  double frame = 0;  // model-time position [frames]
  uint64_t segment_id = 0;
  std::string_view text;
  bool holding = false;
  const float* root_pos = nullptr;   // [3] m
  const float* root_quat = nullptr;  // [4] x y z w
  const float* joints = nullptr;     // [J*3] m
  size_t joint_count = 0;
};

// One committed model frame (topic "frame", model rate; what `motionctl record` stores).
struct ModelFrameView {
  int64_t index = 0;
  int64_t t_mono_ns = 0;
  uint64_t segment_id = 0;
  std::string_view text;
  const float* root_pos = nullptr;
  float root_yaw = 0;
  const float* joints = nullptr;
  size_t joint_count = 0;
};

class FrameEncoder {
 public:
  std::string_view pose(const PoseView& p);
  std::string_view model_frame(const ModelFrameView& f);

 private:
  msgpack::sbuffer sb_;
};

// Decoded forms (clients, tests).
struct DecodedFrame {
  int64_t index = 0;  // "index" of a frame message; for pose messages the rounded "frame"
  double frame = 0;
  uint64_t seq = 0;
  int64_t t_mono_ns = 0;
  uint64_t segment_id = 0;
  std::string text;
  bool holding = false;
  std::vector<float> root_pos, root_quat, joints;
  float root_yaw = 0;
};
Result<DecodedFrame> decode_frame(std::string_view bytes);

}  // namespace anim::mpk
