#pragma once
// Configuration of the safety layer. Loaded from the [safety] section of a TOML file
// (see docs/safety.md for the schema) or filled in by code.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/safety/joint_limits.hpp"

namespace anim::safety {

// PJ ("peak jerk", FlowMDM section 5.1) monitor on a stream of joint values.
struct JerkMonitorParams {
  int window_frames = 30;        // sliding window for the peak (Babel transition length)
  int components_per_joint = 1;  // 1 for joint angles, 3 for xyz joint positions
  // Real-data reference in stream units per frame^3 measured at `reference_fps` (the eval
  // developer's j_avg / PJ on real motion of the same kind of stream). 0 disables violations.
  double reference_per_frame3 = 0.0;
  double reference_fps = 0.0;       // 0 = same rate as the monitored stream
  double threshold_multiple = 3.0;  // violation when window PJ > multiple * reference
};

struct GpioParams {
  bool enabled = false;            // false: no GPIO (tests, CAN replay, simulation)
  std::string chip = "gpiochip0";  // name, path or label (gpiod_chip_open_lookup)
  int estop_line = -1;             // line offset of the e-stop input (NC contact to GND)
  int enable_line = -1;            // line offset of the enable output (active-high, pull-down)
  bool estop_active_low = true;    // read with GPIOD_LINE_REQUEST_FLAG_ACTIVE_LOW
  bool estop_pull_up = true;       // GPIOD_LINE_REQUEST_FLAG_BIAS_PULL_UP (broken wire = stop)
  std::string consumer = "animd";
};

struct SafetyParams {
  std::vector<JointLimits> joints;         // output order (= URDF/transport joint order)
  double rate_hz = 50.0;                   // output frame rate; dt = 1 / rate_hz
  double watchdog_timeout_s = 0.2;         // no fresh frame for this long while running -> stop
  double enable_settle_s = 0.1;            // time in `enabling` (enable output up) before `running`
  double max_stop_time_s = 1.0;            // stopping longer than this -> faulted anyway
  double estop_release_debounce_s = 0.05;  // e-stop released this long before reset allowed
  // 1: e-stop = controlled stop within the limits, then motors off (IEC 60204-1 category 1).
  // 0: e-stop = motors off in the same frame (category 0; the drives' own brakes/damping act).
  int estop_category = 1;
  // The layer always uses components_per_joint = 1 (one value per joint) for both monitors.
  JerkMonitorParams monitor_output;    // on what goes out (rad, per frame^3 at rate_hz)
  JerkMonitorParams monitor_input;     // on what comes in (before limiting)
  bool fault_on_pj_violation = false;  // true: an output PJ violation is a fault (stop)
  GpioParams gpio;
};

// Parses the [safety] section. `urdf_defaults` (may be empty) supplies the joint order and the
// per-joint defaults; values in [safety.joint_limits.<name>] override them, and
// [safety.default_limits] fills what neither gives (position range included), except where a
// joint says `has_*_limits = false`. Errors name the source, key and line.
Result<SafetyParams> parse_safety_config(std::string_view toml_text, std::string_view source_name,
                                         const std::vector<JointLimits>& urdf_defaults = {});
Result<SafetyParams> load_safety_config(const std::string& path,
                                        const std::vector<JointLimits>& urdf_defaults = {});

// Checks every field the layer relies on (limits via validate_for_limiter, positive rate, ...).
Status validate(const SafetyParams& params);

}  // namespace anim::safety
