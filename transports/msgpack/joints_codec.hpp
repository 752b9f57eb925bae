#pragma once
// Wire format of the `joints` topic (docs/protocol.md, "joints"): the robot joint targets after
// the safety layer, one message per pose. The encoder packs into a caller-owned buffer that is
// cleared, not freed: sized once for the robot, the publisher thread then never allocates.
// decode_joints is for clients, tests and the fuzzer, and never throws. The arrays go through
// msgpack-c's pack_float, which writes an integral value (0.0, 1.0) as an int, as the joints
// message always has (unlike frame_codec's raw float32): kept so the bytes stay the same.
#include <cstdint>
#include <msgpack.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::mpk {

struct JointsView {
  uint64_t seq = 0;
  int64_t t_mono_ns = 0, t_wall_ns = 0;
  const char* state = "";  // safety state name
  bool motors_enabled = false;
  uint32_t flags = 0;
  std::span<const float> position, velocity;  // N each, URDF joint order
  const float* root_pos = nullptr;            // [3] m
  const float* root_quat = nullptr;           // [4] x y z w
};

// Bytes a message of `joints` joints needs (with room to spare): size the buffer with it.
inline size_t joints_message_capacity(size_t joints) { return 512 + 16 * joints; }

// Clears `out` and packs the message; no allocation when out's capacity suffices.
void encode_joints(const JointsView& j, msgpack::sbuffer& out);

struct DecodedJoints {
  uint64_t seq = 0;
  int64_t t_mono_ns = 0, t_wall_ns = 0;
  std::string state;
  bool motors_enabled = false;
  uint32_t flags = 0;
  std::vector<float> position, velocity, root;  // root: 7 values
};

// Errors name the missing or mistyped key.
Result<DecodedJoints> decode_joints(std::string_view bytes);

}  // namespace anim::mpk
