#pragma once
// What the viewer sends, as JSON payloads of the Foxglove channels (docs/protocol.md
// "Foxglove"): the pose sample the publisher thread hands over, and the encoders that turn it
// into a foxglove.SceneUpdate (skeleton) and small plottable messages. Pure, torch-free.
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace anim::foxglove {

// One published pose, copied by value on the publisher thread (fixed capacity: no allocation).
struct PoseSample {
  static constexpr size_t kMaxJoints = 64;
  static constexpr size_t kMaxText = 256;
  static constexpr size_t kMaxRobotJoints = 64;
  uint64_t seq = 0;
  int64_t t_mono_ns = 0, t_wall_ns = 0;
  double frame = 0;
  uint32_t segment_id = 0;
  uint32_t flags = 0;  // transports::OutputFlags
  uint16_t joint_count = 0;
  uint16_t text_len = 0;               // bytes of text used (cut at kMaxText)
  const char* safety_state = nullptr;  // static string ("running", ...); null: no robot
  bool motors_enabled = false;
  std::array<float, 3> root_pos{};
  std::array<float, 4> root_quat{0, 0, 0, 1};
  std::array<float, kMaxJoints * 3> joints{};
  std::array<char, kMaxText> text{};
  // The robot's published joint positions (after the safety layer, URDF joint order) and the
  // base pose of the same `joints` message; robot_dof = 0: no robot in this sample.
  uint16_t robot_dof = 0;
  std::array<float, 3> robot_root_pos{};
  std::array<float, 4> robot_root_quat{0, 0, 0, 1};
  std::array<float, kMaxRobotJoints> robot_q{};
  std::string_view text_view() const { return {text.data(), text_len}; }
};

struct SkeletonInfo {
  std::vector<std::string> joint_names;
  std::vector<int> parents;  // -1 for the root
};

// Model frame (+y up, faces +z) -> Foxglove/ROS convention (+z up, x forward): x = z, y = x,
// z = y (docs/protocol.md "Coordinate frame").
inline std::array<double, 3> to_z_up(const float* p) { return {p[2], p[0], p[1]}; }

// foxglove.SceneUpdate: entity "human" in frame `frame_id`, a sphere per joint, one line list
// for the bones, the segment text above the head; metadata carries seq, segment_id, frame.
std::string skeleton_scene_json(const PoseSample& s, const SkeletonInfo& sk,
                                std::string_view frame_id);

// Jerk of the pose stream, the third backward difference of joint positions at the output
// rate: mean over joints of |d3 p / dt3| and the largest joint's value [m/s^3].
struct JerkValue {
  double mean = 0, max = 0;
  int max_joint = -1;
};
// Needs four consecutive samples (seq n-3 .. n), oldest first.
JerkValue pose_jerk(std::span<const PoseSample* const, 4> s, double rate_hz);
std::string jerk_json(const PoseSample& s, const JerkValue& j, const SkeletonInfo& sk);

// Publisher timing per pose: interval since the previous pose and its deviation from the
// period; latency = when the viewer encoded it minus the pose's own time.
std::string timing_json(const PoseSample& s, double interval_ms, double period_ms,
                        double latency_ms, uint64_t viewer_dropped);
std::string safety_json(const PoseSample& s);

}  // namespace anim::foxglove
