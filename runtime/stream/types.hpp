#pragma once
// Plain data shared by the stream planner, the publisher and the transports. No tensors here:
// the generator hands plain floats to the rest of the runtime.
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace anim::stream {

// Index of a model frame since the stream started (model rate, normally 30 fps).
using FrameIndex = int64_t;

// One entry of the timeline: a text condition over [start, end) model frames; end empty means
// "until replaced". Idle segments are the automatic fallback action.
struct Segment {
  uint64_t id = 0;
  std::string text;
  FrameIndex start = 0;
  std::optional<FrameIndex> end;
  bool idle = false;
};

// Names and parents of the skeleton the stream publishes (parents[i] = -1 for the root).
struct SkeletonInfo {
  std::vector<std::string> joint_names;
  std::vector<int> parents;
  // Joints that define the facing direction (-1: looked up by common names).
  int hip_left = -1, hip_right = -1, shoulder_left = -1, shoulder_right = -1;
  int joint_count() const { return static_cast<int>(joint_names.size()); }
};

// One committed model frame in the global stream frame (y up, metres, right-handed).
struct ModelFrame {
  FrameIndex index = 0;
  uint64_t segment_id = 0;
  std::vector<float> joints;        // [J*3] global joint positions [m]
  std::array<float, 3> root_pos{};  // global root position [m]
  // Heading about +y [rad], unwrapped (continuous). Double because it grows without bound and
  // root_quat is computed from it: as a float it steps by 4 mrad after 6000 turns (as the
  // float32 copy on the wire does, docs/protocol.md).
  double root_yaw = 0.0;
};

// One published pose (output rate). Filled by the publisher thread; buffers are reused.
struct PoseFrame {
  uint64_t seq = 0;
  int64_t t_mono_ns = 0;  // CLOCK_MONOTONIC at publish
  int64_t t_wall_ns = 0;  // CLOCK_REALTIME at publish
  double frame = 0.0;     // model-time position [frames], fractional
  uint64_t segment_id = 0;
  std::shared_ptr<const std::string> segment_text;
  std::array<float, 3> root_pos{};             // [m]
  std::array<float, 4> root_quat{0, 0, 0, 1};  // heading rotation about +y, order x y z w
  std::vector<float> joints;                   // [J*3] global joint positions [m]
  bool holding = false;  // the model fell behind (or settling): playhead slowed
};

}  // namespace anim::stream
