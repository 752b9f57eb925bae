// libFuzzer target for the robot CAN map loader (config/robots/*_can.toml, edited by users): any
// text must give a config or an error naming the source, never a crash; an accepted config must
// drive the MIT codec sanely (finite decoded values inside the motor ranges) for every joint.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "transports/can/can_config.hpp"
#include "transports/can/mit_codec.hpp"

using namespace anim::transports::can;

namespace {

// Decoding rounds in float, so allow a few ulps of the span beyond the range ends.
bool inside(float x, float lo, float hi) {
  const float slack = 1e-5f * (hi - lo);
  return std::isfinite(x) && x >= lo - slack && x <= hi + slack;
}

void check_joint(const RobotCanConfig& c, std::size_t i) {
  const CanJointConfig& j = c.joints[i];
  const MitRanges& r = j.ranges;
  if (!(r.p_min < r.p_max && r.v_min < r.v_max && r.t_min < r.t_max && r.kp_min < r.kp_max &&
        r.kd_min < r.kd_max))
    std::abort();
  if (j.bus >= c.buses.size()) std::abort();
  if (c.joint_for_command(j.bus, j.can_id) != static_cast<int>(i)) std::abort();
  if (c.joint_index(j.name) != static_cast<int>(i)) std::abort();
  // A mid-range command, as the sink would send it.
  const MitCommand cmd = joint_to_motor(j, 0.f, 0.f, 0.f, j.kp, j.kd);
  const EncodedCommand enc = encode_command(j.can_id, cmd, r);
  auto dec = decode_command(enc.frame, r);
  if (!dec) return;  // the bytes happen to spell a special frame (FC/FD/FE)
  if (!inside(dec->p, r.p_min, r.p_max) || !inside(dec->v, r.v_min, r.v_max) ||
      !inside(dec->kp, r.kp_min, r.kp_max) || !inside(dec->kd, r.kd_min, r.kd_max) ||
      !inside(dec->t_ff, r.t_min, r.t_max))
    std::abort();
  float q = 0, dq = 0, tau = 0;
  motor_to_joint(j, dec->p, dec->v, dec->t_ff, &q, &dq, &tau);
  if (!std::isfinite(q) || !std::isfinite(dq) || !std::isfinite(tau)) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto c = parse_robot_can_config(text, "fuzz_can.toml");
  if (!c) {
    if (c.message().rfind("fuzz_can.toml", 0) != 0) std::abort();  // errors name the source
    return 0;
  }
  if (c->joints.empty() || c->buses.empty()) std::abort();
  for (std::size_t i = 0; i < c->joints.size(); ++i) check_joint(*c, i);
  return 0;
}
