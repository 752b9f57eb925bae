// libFuzzer target for the [safety] TOML loader (config/safety/*.toml, edited by users): any text
// must give parameters or an error naming the source, never a crash; accepted parameters must
// pass validate() (what the limiter and the state machine rely on).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>
#include <vector>

#include "runtime/safety/safety_params.hpp"

using namespace anim::safety;

namespace {

// Stand-in for limits from a URDF: joint order plus position/velocity limits.
std::vector<JointLimits> urdf_like() {
  std::vector<JointLimits> v(2);
  v[0].name = "hip_joint";
  v[1].name = "knee_joint";
  for (auto& j : v) {
    j.has_position_limits = true;
    j.min_position = -1.5;
    j.max_position = 2.0;
    j.has_velocity_limits = true;
    j.max_velocity = 8.0;
  }
  return v;
}

void check(const anim::Result<SafetyParams>& r, std::size_t urdf_joints) {
  if (!r) {
    if (r.message().rfind("fuzz.toml", 0) != 0) std::abort();  // errors name the source
    return;
  }
  if (!validate(*r).is_ok()) std::abort();
  if (r->joints.empty()) std::abort();
  if (urdf_joints != 0 && r->joints.size() > urdf_joints) std::abort();
  if (!(r->rate_hz > 0.0 && std::isfinite(r->rate_hz))) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  static const std::vector<JointLimits> urdf = urdf_like();
  check(parse_safety_config(text, "fuzz.toml"), 0);
  check(parse_safety_config(text, "fuzz.toml", urdf), urdf.size());
  return 0;
}
