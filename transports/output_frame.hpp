#pragma once
// One output frame as handed to every transport Sink (ZeroMQ, CAN, VMC, ...).
//
// The frame is a *view*: all array members are spans into buffers owned by the producer (the
// daemon's publish stage). They are valid only for the duration of Sink::send(); a sink that
// needs the data later must copy it into storage it preallocated in open(). This keeps the
// publish path allocation-free: building and sending a frame never touches the heap.
//
// Units and conventions (ecosystem-conventions.md §2.4):
//   - lengths in metres, angles in radians, angular velocity in rad/s, torque in Nm;
//   - quaternions are stored x, y, z, w (ROS / VMC / glTF order);
//   - `root_*` and `human_joints` are in the motion model's frame: right-handed, Y up, metres;
//   - `avatar_bone_rotations_xyzw` are *local* bone rotations in the same right-handed Y-up frame;
//     a sink whose protocol is left-handed (VMC/Unity) converts itself.
// Empty spans mean "not provided" (for example a robot-only daemon sends no avatar bones).
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace anim::transports {

// Bit flags in OutputFrame::flags.
enum OutputFlags : std::uint32_t {
  kFlagNone = 0,
  // E-stop is active: robot sinks must not forward motion targets; the CAN sink switches to
  // damping/disable frames. Joint data may still be present (for monitoring sinks).
  kFlagEstop = 1u << 0,
  // The runtime is holding the last pose (no new motion); targets are the held pose.
  kFlagHold = 1u << 1,
  // The safety layer modified (clamped) at least one robot target in this frame.
  kFlagLimited = 1u << 2,
  // First frame of a new text segment (segment_id changed).
  kFlagSegmentStart = 1u << 3,
};

struct OutputFrame {
  static constexpr std::uint32_t kSchemaVersion = 1;

  std::uint64_t seq = 0;            // strictly increasing per daemon run, starts at 0
  std::int64_t t_mono_ns = 0;       // CLOCK_MONOTONIC when the frame was produced
  std::int64_t t_wall_ns = 0;       // CLOCK_REALTIME at the same instant (for logs / other hosts)
  std::uint32_t flags = kFlagNone;  // OutputFlags bits

  // Text segment currently being animated (FlowMDM prompt); text is a view, may be empty.
  std::uint32_t segment_id = 0;
  std::string_view segment_text;

  // Root of the human/avatar skeleton (model frame).
  std::array<float, 3> root_position{0.f, 0.f, 0.f};
  std::array<float, 4> root_orientation_xyzw{0.f, 0.f, 0.f, 1.f};

  // Human skeleton joint positions, J*3 floats (x,y,z per joint, model frame), in the skeleton's
  // joint order; names in human_joint_names (size J) when provided.
  std::span<const float> human_joints;
  std::span<const std::string> human_joint_names;

  // Robot joint targets after retargeting and safety. All non-empty arrays have the size of
  // robot_joint_names (N). The names span points at a list the producer keeps alive for the
  // whole run (typically the robot config's joint list), so sinks may cache index maps keyed on
  // its data() pointer and size instead of comparing strings every frame.
  std::span<const std::string> robot_joint_names;
  std::span<const float> robot_position;   // rad (or m for prismatic joints)
  std::span<const float> robot_velocity;   // rad/s; empty = 0
  std::span<const float> robot_torque_ff;  // Nm feed-forward; empty = 0
  std::span<const float> robot_kp;         // optional per-joint gains; empty = sink config
  std::span<const float> robot_kd;         // optional per-joint gains; empty = sink config

  // Avatar bones: names (e.g. VRM/Unity humanoid names) and local rotations, B*4 floats (xyzw).
  std::span<const std::string> avatar_bone_names;
  std::span<const float> avatar_bone_rotations_xyzw;

  bool has_flag(std::uint32_t f) const { return (flags & f) != 0; }
  std::size_t robot_joint_count() const { return robot_joint_names.size(); }
  std::size_t human_joint_count() const { return human_joints.size() / 3; }
};

}  // namespace anim::transports
