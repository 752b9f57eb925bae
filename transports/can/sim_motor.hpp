#pragma once
// Simulated MIT-protocol actuators: answer enter/exit/zero and command frames like real motors
// (reply with a status frame per received frame), run the motor's PD law with a torque limit on a
// rigid inertia with viscous friction, and keep tracking-error statistics.
#include <cstdint>
#include <optional>
#include <vector>

#include "transports/can/can_config.hpp"

namespace anim::transports::can {

struct SimMotorStats {
  std::uint64_t commands = 0;  // MIT command frames received
  std::uint64_t specials = 0;  // FC/FD/FE frames received
  std::uint64_t ignored = 0;   // commands while disabled (real motors ignore them)
  std::uint64_t saturated_torque_steps = 0;
  double err_sq_sum = 0.0;  // sum of (p_des - p)^2 at command receipt, motor frame, rad^2
  double err_max = 0.0;     // rad
  std::uint64_t err_samples = 0;
  double rms_error() const;
};

class SimMotor {
 public:
  SimMotor(const CanJointConfig& joint, MitVariant variant, std::uint32_t master_id);

  // Handles a frame addressed to this motor (caller routes by CAN id); fills the reply.
  // Returns false if the frame is not for this motor or not understood.
  bool handle(const CanFrame& f, CanFrame* reply);
  // Integrates the dynamics for dt seconds (internally in steps of at most 0.5 ms).
  void step(double dt);

  std::uint32_t can_id() const { return can_id_; }
  bool enabled() const { return enabled_; }
  float position() const { return static_cast<float>(p_); }  // motor frame, rad
  float velocity() const { return static_cast<float>(v_); }
  float torque() const { return static_cast<float>(tau_); }
  const MitCommand& command() const { return cmd_; }
  const SimMotorStats& stats() const { return stats_; }
  void set_position(double p) { p_ = p; }
  // Tests: from now on replies carry this CubeMars error code / Damiao status nibble instead of
  // the healthy one (Katz replies have no such field); nullopt goes back to healthy. Only the
  // report changes, the motor keeps following commands.
  void inject_error(std::optional<std::uint8_t> code) { error_ = code; }

 private:
  CanFrame make_reply() const;
  std::uint32_t can_id_, reply_id_;
  MitVariant variant_;
  MitRanges ranges_;
  double inertia_, friction_;
  bool enabled_ = false, have_cmd_ = false;
  MitCommand cmd_;
  std::optional<std::uint8_t> error_;
  double p_ = 0.0, v_ = 0.0, tau_ = 0.0;
  SimMotorStats stats_;
};

// All motors of one bus from a robot CAN config.
class SimMotorGroup {
 public:
  SimMotorGroup(const RobotCanConfig& cfg, std::size_t bus_index);
  // Routes a frame; returns true and fills reply when a motor answered.
  bool handle(const CanFrame& f, CanFrame* reply);
  void step(double dt);
  std::vector<SimMotor>& motors() { return motors_; }
  const std::vector<SimMotor>& motors() const { return motors_; }
  const std::vector<std::string>& names() const { return names_; }

 private:
  std::vector<SimMotor> motors_;
  std::vector<std::string> names_;
};

}  // namespace anim::transports::can
