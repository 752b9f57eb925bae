#include "transports/can/sim_motor.hpp"

#include <algorithm>
#include <cmath>

namespace anim::transports::can {

double SimMotorStats::rms_error() const {
  return err_samples == 0 ? 0.0 : std::sqrt(err_sq_sum / static_cast<double>(err_samples));
}

SimMotor::SimMotor(const CanJointConfig& j, MitVariant variant, std::uint32_t master_id)
    : can_id_(j.can_id),
      reply_id_(variant == MitVariant::kDamiao ? j.reply_id : master_id),
      variant_(variant),
      ranges_(j.ranges),
      inertia_(j.sim_inertia),
      friction_(j.sim_friction) {
  // Start at the motor-frame image of joint zero, which is where the config says "zero" is.
  p_ = j.offset;
}

CanFrame SimMotor::make_reply() const {
  MitReply r;
  r.motor_id = static_cast<std::uint8_t>(can_id_ & 0xFF);
  r.p = static_cast<float>(p_);
  r.v = static_cast<float>(v_);
  r.t = static_cast<float>(tau_);
  r.temperature = 30;
  r.rotor_temperature = 32;
  // Damiao's status nibble is the enable state; CubeMars' error byte is 0 = no error.
  r.error = variant_ == MitVariant::kDamiao ? (enabled_ ? 1 : 0) : 0;
  if (error_) r.error = *error_;
  return encode_reply(reply_id_, variant_, r, ranges_);
}

bool SimMotor::handle(const CanFrame& f, CanFrame* reply) {
  if (f.arbitration_id() != can_id_ || f.error() || f.rtr()) return false;
  if (auto s = as_special(f)) {
    ++stats_.specials;
    switch (*s) {
      case MitSpecial::kEnter:
        enabled_ = true;
        break;
      case MitSpecial::kExit:
        enabled_ = false;
        have_cmd_ = false;
        break;
      case MitSpecial::kSetZero:
        p_ = 0.0;
        break;
    }
    if (reply != nullptr) *reply = make_reply();
    return true;
  }
  auto c = decode_command(f, ranges_);
  if (!c) return false;
  if (!enabled_) {
    ++stats_.ignored;
    if (reply != nullptr) *reply = make_reply();
    return true;
  }
  ++stats_.commands;
  cmd_ = *c;
  have_cmd_ = true;
  if (cmd_.kp > 0.f) {
    const double e = static_cast<double>(cmd_.p) - p_;
    stats_.err_sq_sum += e * e;
    stats_.err_max = std::max(stats_.err_max, std::abs(e));
    ++stats_.err_samples;
  }
  if (reply != nullptr) *reply = make_reply();
  return true;
}

void SimMotor::step(double dt) {
  if (!(dt > 0.0)) return;
  const int n = std::max(1, static_cast<int>(std::ceil(dt / 0.0005)));
  const double h = dt / n;
  for (int i = 0; i < n; ++i) {
    double tau = 0.0;
    if (enabled_ && have_cmd_) {
      tau = cmd_.kp * (cmd_.p - p_) + cmd_.kd * (cmd_.v - v_) + cmd_.t_ff;
      const double lim_hi = ranges_.t_max, lim_lo = ranges_.t_min;
      if (tau > lim_hi || tau < lim_lo) {
        ++stats_.saturated_torque_steps;
        tau = std::clamp(tau, lim_lo, lim_hi);
      }
    }
    tau_ = tau;
    // Semi-implicit Euler: stable for the stiff PD gains actuators use at 0.5 ms steps.
    const double a = (tau - friction_ * v_) / inertia_;
    v_ += a * h;
    p_ += v_ * h;
  }
}

SimMotorGroup::SimMotorGroup(const RobotCanConfig& cfg, std::size_t bus_index) {
  for (const auto& j : cfg.joints) {
    if (j.bus != bus_index) continue;
    motors_.emplace_back(j, cfg.protocol, cfg.master_id);
    names_.push_back(j.name);
  }
}

bool SimMotorGroup::handle(const CanFrame& f, CanFrame* reply) {
  for (auto& m : motors_)
    if (m.can_id() == f.arbitration_id()) return m.handle(f, reply);
  return false;
}

void SimMotorGroup::step(double dt) {
  for (auto& m : motors_) m.step(dt);
}

}  // namespace anim::transports::can
