#pragma once
// Replays a recorded pose stream (`motionctl record`: BASE.npy float32 [N, J, 3] human joint
// positions + BASE.json with fps and joint_names) through robot retargeting and the safety
// layer onto a CAN bus via the CAN Sink, at the recording's frame rate.
#include <atomic>
#include <cstdint>
#include <string>

#include "runtime/core/status.hpp"
#include "transports/can/can_config.hpp"

namespace anim::safety {
class EStopInput;
class EnableOutput;
}  // namespace anim::safety

namespace anim::robot {

struct PoseReplayOptions {
  std::string base;             // recording path, with or without .npy/.json
  std::string retarget_config;  // e.g. config/robots/g1.toml (names the URDF)
  std::string safety_config;    // file with a [safety] section; limits default from the URDF
  std::string bus;              // overrides the robot CAN config's first bus (optional)
  std::string record_path;      // also write the CAN frames to this candump log (optional)
  double speed = 1.0;
  int loops = 1;
  std::atomic<bool>* stop = nullptr;
  // E-stop: with [safety.gpio] enabled the GPIO is opened, and the replay refuses to run if it
  // cannot be. These (tests, hardware-less runs) are opened and used instead when given.
  anim::safety::EStopInput* estop = nullptr;
  anim::safety::EnableOutput* enable = nullptr;
};

struct PoseReplayReport {
  std::uint64_t frames = 0;  // pose frames replayed
  std::uint64_t retarget_failures = 0;
  std::uint64_t frames_limited = 0;  // safety changed some joint target
  std::uint64_t can_frames = 0;
  double fps = 0.0;
  std::size_t robot_joints = 0, mapped_joints = 0;  // URDF joints, of which in the CAN map
  std::size_t joints_from_feedback = 0;             // start pose measured from motor replies
  std::string safety_state;
};

Result<PoseReplayReport> replay_pose_recording(const PoseReplayOptions& o,
                                               const transports::can::RobotCanConfig& robot);

}  // namespace anim::robot
