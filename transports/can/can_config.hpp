#pragma once
// Robot CAN map (config/robots/*_can.toml): which CAN id drives which joint, with the motor's
// MIT value ranges, default gains, direction and zero offset, and on which bus. Schema in
// docs/can.md. Errors name the file, the key and (for parse errors) the line.
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "runtime/core/status.hpp"
#include "transports/can/mit_codec.hpp"

namespace anim::transports::can {

enum class EstopAction : std::uint8_t { kDamping, kDisable };

struct CanJointConfig {
  std::string name;            // robot joint name (URDF)
  std::uint32_t can_id = 0;    // command id (Katz/CubeMars motor id, Damiao send id)
  std::uint32_t reply_id = 0;  // Damiao: the motor's master (feedback) id; else = master_id
  std::string model;           // motor model key in [models]
  MitRanges ranges;
  float kp = 0.f, kd = 0.f;  // default gains when the frame carries none
  // motor = sign * joint + offset (rad); lets a config fix mounting direction and zero.
  float sign = 1.f, offset = 0.f;
  std::size_t bus = 0;  // index into RobotCanConfig::buses
  // Simulated motor (simmotors): rotor+link inertia seen at the joint and viscous friction.
  float sim_inertia = 0.05f, sim_friction = 0.05f;
};

struct RobotCanConfig {
  std::string source;  // file it was read from
  std::string robot;   // robot name (informational)
  MitVariant protocol = MitVariant::kCubeMars;
  std::uint32_t master_id = 0;  // reply CAN id for Katz/CubeMars firmware (CAN_MASTER)
  std::vector<std::pair<std::string, std::string>> buses;  // name -> bus spec, e.g. main=sim:robot
  bool enable_on_open = true;                              // send FC to every motor in Sink::open()
  bool disable_on_close = true;  // send FD to every motor in Sink::close()
  EstopAction estop = EstopAction::kDamping;
  float damping_kd = 1.0f;  // kd of the damping command (kp = 0, v = 0, t = 0)
  std::vector<CanJointConfig> joints;

  // Index of the joint commanded by this frame's CAN id on `bus`, or -1.
  int joint_for_command(std::size_t bus, std::uint32_t can_id) const;
  // Index of the joint that sent this reply, or -1 (Damiao by CAN id, others by data[0]).
  int joint_for_reply(std::size_t bus, const CanFrame& f) const;
  int joint_index(std::string_view name) const;
  int bus_index(std::string_view name) const;
};

Result<RobotCanConfig> parse_robot_can_config(std::string_view toml_text, std::string_view source);
Result<RobotCanConfig> load_robot_can_config(const std::string& path);

MitCommand joint_to_motor(const CanJointConfig& j, float q, float dq, float tau, float kp,
                          float kd);
// Inverse of joint_to_motor for position/velocity/torque (gains are unchanged).
void motor_to_joint(const CanJointConfig& j, float p, float v, float t, float* q, float* dq,
                    float* tau);

const char* to_string(MitVariant v);

}  // namespace anim::transports::can
