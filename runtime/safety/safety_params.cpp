// [safety] TOML schema -> SafetyParams. Unknown keys are errors (a typo in a limit name must not
// silently drop a limit); every message names the source, the key and its line.
#include "runtime/safety/safety_params.hpp"

#include <toml++/toml.h>

#include <array>
#include <cmath>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

namespace anim::safety {
namespace {

std::string where(std::string_view src, const toml::node& n) {
  std::ostringstream os;
  os << src << ":" << n.source().begin.line;
  return os.str();
}

struct Ctx {
  std::string_view src;
  Status st;
  bool fail(const toml::node& n, const std::string& key, const std::string& msg) {
    if (st) st = error(Errc::kParseError, where(src, n) + ": key '" + key + "': " + msg);
    return false;
  }
  bool number(const toml::table& t, const std::string& prefix, const char* key, double& out) {
    const toml::node* n = t.get(key);
    if (!n) return true;
    if (auto v = n->value<double>()) {  // accepts integers too
      if (!std::isfinite(*v)) return fail(*n, prefix + key, "must be a finite number");
      out = *v;
      return true;
    }
    return fail(*n, prefix + key, "expected a number");
  }
  bool integer(const toml::table& t, const std::string& prefix, const char* key, int& out) {
    const toml::node* n = t.get(key);
    if (!n) return true;
    if (auto v = n->value_exact<int64_t>()) {
      // A plain cast would wrap (e.g. estop_line = 4294967313 -> 17) instead of failing.
      if (*v < std::numeric_limits<int>::min() || *v > std::numeric_limits<int>::max())
        return fail(*n, prefix + key, "integer out of range");
      out = static_cast<int>(*v);
      return true;
    }
    return fail(*n, prefix + key, "expected an integer");
  }
  bool boolean(const toml::table& t, const std::string& prefix, const char* key, bool& out) {
    const toml::node* n = t.get(key);
    if (!n) return true;
    if (auto v = n->value_exact<bool>()) {
      out = *v;
      return true;
    }
    return fail(*n, prefix + key, "expected true or false");
  }
  bool string(const toml::table& t, const std::string& prefix, const char* key, std::string& out) {
    const toml::node* n = t.get(key);
    if (!n) return true;
    if (auto v = n->value_exact<std::string>()) {
      out = *v;
      return true;
    }
    return fail(*n, prefix + key, "expected a string");
  }
  bool only_keys(const toml::table& t, const std::string& prefix,
                 std::initializer_list<const char*> keys) {
    for (const auto& [k, v] : t) {
      bool known = false;
      for (const char* kk : keys) known = known || k.str() == kk;
      if (!known) return fail(v, prefix + std::string(k.str()), "unknown key");
    }
    return true;
  }
  const toml::table* table(const toml::table& t, const std::string& prefix, const char* key) {
    const toml::node* n = t.get(key);
    if (!n) return nullptr;
    if (!n->is_table()) {
      fail(*n, prefix + key, "expected a table");
      return nullptr;
    }
    return n->as_table();
  }
};

// The five limited quantities, in the order of the has_* flags of JointLimits.
enum Quantity { kPosition, kVelocity, kAcceleration, kJerk, kEffort, kQuantities };
constexpr const char* kHasKey[kQuantities] = {"has_position_limits", "has_velocity_limits",
                                              "has_acceleration_limits", "has_jerk_limits",
                                              "has_effort_limits"};

// `has_*_limits = false` nodes of one table, by quantity (nullptr = not opted out).
using OptOuts = std::array<const toml::node*, kQuantities>;

// Overrides the fields present in `t`; a value implies its has_* flag unless has_* says false.
bool read_limits(Ctx& c, const toml::table& t, const std::string& prefix, JointLimits& j,
                 OptOuts* opted_out = nullptr) {
  if (!c.only_keys(t, prefix,
                   {"has_position_limits", "min_position", "max_position", "has_velocity_limits",
                    "max_velocity", "has_acceleration_limits", "max_acceleration",
                    "has_jerk_limits", "max_jerk", "has_effort_limits", "max_effort"})) {
    return false;
  }
  struct F {
    const char* has_key;
    const char* key;
    bool* has;
    double* value;
  } fields[] = {{"has_velocity_limits", "max_velocity", &j.has_velocity_limits, &j.max_velocity},
                {"has_acceleration_limits", "max_acceleration", &j.has_acceleration_limits,
                 &j.max_acceleration},
                {"has_jerk_limits", "max_jerk", &j.has_jerk_limits, &j.max_jerk},
                {"has_effort_limits", "max_effort", &j.has_effort_limits, &j.max_effort}};
  for (auto& f : fields) {
    if (t.contains(f.key)) {
      if (!c.number(t, prefix, f.key, *f.value)) return false;
      *f.has = true;
      if (*f.value <= 0.0) return c.fail(*t.get(f.key), prefix + f.key, "must be > 0");
    }
    if (!c.boolean(t, prefix, f.has_key, *f.has)) return false;
  }
  const bool has_min = t.contains("min_position"), has_max = t.contains("max_position");
  if (has_min != has_max) {
    const auto* n = t.get(has_min ? "min_position" : "max_position");
    return c.fail(*n, prefix + (has_min ? "max_position" : "min_position"),
                  "missing (min_position and max_position go together)");
  }
  if (has_min) {
    if (!c.number(t, prefix, "min_position", j.min_position) ||
        !c.number(t, prefix, "max_position", j.max_position)) {
      return false;
    }
    if (!(j.min_position < j.max_position)) {
      return c.fail(*t.get("min_position"), prefix + "min_position", "must be below max_position");
    }
    j.has_position_limits = true;
  }
  if (!c.boolean(t, prefix, "has_position_limits", j.has_position_limits)) return false;
  if (opted_out) {
    for (int q = 0; q < kQuantities; ++q) {
      const toml::node* n = t.get(kHasKey[q]);
      if (n && !n->value_exact<bool>().value_or(true)) (*opted_out)[q] = n;
    }
  }
  return true;
}

bool read_monitor(Ctx& c, const toml::table& t, const std::string& prefix, JerkMonitorParams& m) {
  return c.only_keys(t, prefix,
                     {"window_frames", "components_per_joint", "reference_per_frame3",
                      "reference_fps", "threshold_multiple"}) &&
         c.integer(t, prefix, "window_frames", m.window_frames) &&
         c.integer(t, prefix, "components_per_joint", m.components_per_joint) &&
         c.number(t, prefix, "reference_per_frame3", m.reference_per_frame3) &&
         c.number(t, prefix, "reference_fps", m.reference_fps) &&
         c.number(t, prefix, "threshold_multiple", m.threshold_multiple);
}

// [safety]'s own keys; `margin`: safety.position_margin (>= 0: it only ever narrows limits).
Status read_scalars(Ctx& c, const toml::table& s, const std::string& pre, SafetyParams& p,
                    double& margin) {
  c.only_keys(
      s, pre,
      {"rate_hz", "watchdog_timeout_s", "enable_settle_s", "max_stop_time_s",
       "estop_release_debounce_s", "estop_category", "fault_on_pj_violation", "position_margin",
       "joint_order", "default_limits", "joint_limits", "monitor", "monitor_input", "gpio"}) &&
      c.number(s, pre, "rate_hz", p.rate_hz) &&
      c.number(s, pre, "watchdog_timeout_s", p.watchdog_timeout_s) &&
      c.number(s, pre, "enable_settle_s", p.enable_settle_s) &&
      c.number(s, pre, "max_stop_time_s", p.max_stop_time_s) &&
      c.number(s, pre, "estop_release_debounce_s", p.estop_release_debounce_s) &&
      c.integer(s, pre, "estop_category", p.estop_category) &&
      c.boolean(s, pre, "fault_on_pj_violation", p.fault_on_pj_violation) &&
      c.number(s, pre, "position_margin", margin);
  if (!c.st) return c.st;
  // The margin only ever narrows the limits: a negative one would widen the URDF's range.
  if (!(margin >= 0.0))
    return c.fail(*s.get("position_margin"), pre + "position_margin", "must be >= 0"), c.st;
  return Status::ok();
}

// Joint order: the URDF's (as given by the caller), else safety.joint_order.
Status read_joint_order(Ctx& c, const toml::table& s, const std::string& pre,
                        const std::vector<JointLimits>& urdf_defaults,
                        std::vector<JointLimits>& joints) {
  joints = urdf_defaults;
  const toml::node* jo = s.get("joint_order");
  if (!jo) return Status::ok();
  const toml::array* arr = jo->as_array();
  if (!arr) return c.fail(*jo, pre + "joint_order", "expected an array of strings"), c.st;
  std::vector<JointLimits> ordered;
  std::set<std::string> seen;
  for (const auto& el : *arr) {
    auto name = el.value_exact<std::string>();
    if (!name) return c.fail(el, pre + "joint_order", "entries must be strings"), c.st;
    if (!seen.insert(*name).second) {
      return c.fail(el, pre + "joint_order", "joint '" + *name + "' listed twice"), c.st;
    }
    JointLimits j;
    j.name = *name;
    bool in_urdf = false;
    for (const auto& d : urdf_defaults) {
      if (d.name == *name) {
        j = d;
        in_urdf = true;
      }
    }
    if (!urdf_defaults.empty() && !in_urdf) {
      return c.fail(el, pre + "joint_order", "joint '" + *name + "' is not in the URDF"), c.st;
    }
    ordered.push_back(j);
  }
  joints = std::move(ordered);
  return Status::ok();
}

// [safety.default_limits].
Status read_default_limits(Ctx& c, const toml::table& s, const std::string& pre,
                           JointLimits& defaults) {
  if (const toml::table* d = c.table(s, pre, "default_limits")) {
    const std::string dp = pre + "default_limits.";
    if (!read_limits(c, *d, dp, defaults)) return c.st;
    // A default flag without its value would hand every joint a limit of 0 and the error would
    // then blame each joint instead of this key.
    const struct {
      Quantity q;
      bool has;
      const char* needs;
    } flags[] = {{kPosition, defaults.has_position_limits, "min_position and max_position"},
                 {kVelocity, defaults.has_velocity_limits, "max_velocity"},
                 {kAcceleration, defaults.has_acceleration_limits, "max_acceleration"},
                 {kJerk, defaults.has_jerk_limits, "max_jerk"},
                 {kEffort, defaults.has_effort_limits, "max_effort"}};
    for (const auto& f : flags) {
      const char* value_key = f.q == kPosition ? "min_position" : f.needs;
      if (f.has && !d->contains(value_key)) {
        const toml::node* n = d->get(kHasKey[f.q]);
        return c.fail(n ? *n : *d, dp + kHasKey[f.q],
                      std::string("true needs ") + f.needs + " in [safety.default_limits]"),
               c.st;
      }
    }
  }
  return c.st;
}

// [safety.joint_limits.<name>] onto the joints of the order; `opted_out`: explicit
// has_*_limits = false per joint.
Status read_joint_limits(Ctx& c, const toml::table& s, const std::string& pre,
                         std::vector<JointLimits>& joints, std::vector<OptOuts>& opted_out) {
  if (const toml::table* jl = c.table(s, pre, "joint_limits")) {
    for (const auto& [k, v] : *jl) {
      const std::string name(k.str());
      const std::string jp = pre + "joint_limits." + name + ".";
      if (!v.is_table()) return c.fail(v, pre + "joint_limits." + name, "expected a table"), c.st;
      JointLimits* target = nullptr;
      OptOuts* target_opted_out = nullptr;
      for (std::size_t i = 0; i < joints.size(); ++i) {
        if (joints[i].name == name) target = &joints[i], target_opted_out = &opted_out[i];
      }
      if (!target) {
        if (!joints.empty() || s.contains("joint_order")) {
          return c.fail(
                     v, pre + "joint_limits." + name,
                     "joint '" + name + "' is not in the joint order (URDF or safety.joint_order)"),
                 c.st;
        }
        return c.fail(v, pre + "joint_limits." + name,
                      "no joint order: pass URDF limits or set safety.joint_order"),
               c.st;
      }
      if (!read_limits(c, *v.as_table(), jp, *target, target_opted_out)) return c.st;
    }
  }
  return c.st;
}

// Per quantity: [safety.joint_limits.<name>] > URDF > [safety.default_limits]. An explicit
// `has_*_limits = false` for a joint means "no such limit" and is not filled from the defaults
// (that is how a continuous joint keeps out of a default position range). Then the margin.
Status complete_limits(Ctx& c, const toml::table& s, const std::string& pre,
                       const JointLimits& defaults, const std::vector<OptOuts>& opted_out,
                       double margin, std::vector<JointLimits>& joints) {
  for (std::size_t i = 0; i < joints.size(); ++i) {
    JointLimits& j = joints[i];
    const OptOuts& off = opted_out[i];
    // The limiter cannot run without these, so opting out of them can only be a mistake.
    const struct {
      Quantity q;
      const char* key;
    } required[] = {
        {kVelocity, "max_velocity"}, {kAcceleration, "max_acceleration"}, {kJerk, "max_jerk"}};
    for (const auto& r : required) {
      if (off[r.q]) {
        return c.fail(*off[r.q], pre + "joint_limits." + j.name + "." + kHasKey[r.q],
                      "joint '" + j.name + "' cannot go without " + r.key +
                          " (the limiter needs velocity, acceleration and jerk limits on every "
                          "joint)"),
               c.st;
      }
    }
    if (!j.has_position_limits && !off[kPosition] && defaults.has_position_limits) {
      j.has_position_limits = true;
      j.min_position = defaults.min_position;
      j.max_position = defaults.max_position;
    }
    if (!j.has_velocity_limits && defaults.has_velocity_limits) {
      j.has_velocity_limits = true;
      j.max_velocity = defaults.max_velocity;
    }
    if (!j.has_acceleration_limits && defaults.has_acceleration_limits) {
      j.has_acceleration_limits = true;
      j.max_acceleration = defaults.max_acceleration;
    }
    if (!j.has_jerk_limits && defaults.has_jerk_limits) {
      j.has_jerk_limits = true;
      j.max_jerk = defaults.max_jerk;
    }
    if (!j.has_effort_limits && !off[kEffort] && defaults.has_effort_limits) {
      j.has_effort_limits = true;
      j.max_effort = defaults.max_effort;
    }
    if (j.has_position_limits && margin != 0.0) {
      j.min_position += margin;
      j.max_position -= margin;
      if (!(j.min_position < j.max_position)) {
        return c.fail(*s.get("position_margin"), pre + "position_margin",
                      "leaves no range for joint '" + j.name + "'"),
               c.st;
      }
    }
  }
  return Status::ok();
}

// [safety.monitor], [safety.monitor_input] (default: the output monitor's) and [safety.gpio].
Status read_monitors_and_gpio(Ctx& c, const toml::table& s, const std::string& pre,
                              SafetyParams& p) {
  if (const toml::table* m = c.table(s, pre, "monitor"))
    read_monitor(c, *m, pre + "monitor.", p.monitor_output);
  if (!c.st) return c.st;
  if (const toml::table* m = c.table(s, pre, "monitor_input")) {
    read_monitor(c, *m, pre + "monitor_input.", p.monitor_input);
  } else {
    p.monitor_input = p.monitor_output;
  }
  if (!c.st) return c.st;
  if (const toml::table* g = c.table(s, pre, "gpio")) {
    const std::string gp = pre + "gpio.";
    c.only_keys(*g, gp,
                {"enabled", "chip", "estop_line", "enable_line", "estop_active_low",
                 "estop_pull_up", "consumer"}) &&
        c.boolean(*g, gp, "enabled", p.gpio.enabled) && c.string(*g, gp, "chip", p.gpio.chip) &&
        c.integer(*g, gp, "estop_line", p.gpio.estop_line) &&
        c.integer(*g, gp, "enable_line", p.gpio.enable_line) &&
        c.boolean(*g, gp, "estop_active_low", p.gpio.estop_active_low) &&
        c.boolean(*g, gp, "estop_pull_up", p.gpio.estop_pull_up) &&
        c.string(*g, gp, "consumer", p.gpio.consumer);
  }
  return c.st;
}

}  // namespace

Result<SafetyParams> parse_safety_config(std::string_view text, std::string_view source_name,
                                         const std::vector<JointLimits>& urdf_defaults) {
  toml::table root;
  try {
    root = toml::parse(text, source_name);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source_name << ":" << e.source().begin.line << ":" << e.source().begin.column
       << ": TOML syntax error: " << e.description();
    return error(Errc::kParseError, os.str());
  }
  Ctx c{source_name, Status::ok()};
  const toml::table* s = c.table(root, "", "safety");
  if (!c.st) return c.st;
  if (!s) return error(Errc::kNotFound, std::string(source_name) + ": no [safety] section");

  SafetyParams p;
  const std::string pre = "safety.";
  double margin = 0.0;
  if (Status st = read_scalars(c, *s, pre, p, margin); !st) return st;
  std::vector<JointLimits> joints;
  if (Status st = read_joint_order(c, *s, pre, urdf_defaults, joints); !st) return st;
  JointLimits defaults;
  if (Status st = read_default_limits(c, *s, pre, defaults); !st) return st;
  std::vector<OptOuts> opted_out(joints.size(), OptOuts{});
  if (Status st = read_joint_limits(c, *s, pre, joints, opted_out); !st) return st;
  if (joints.empty()) {
    return error(
        Errc::kInvalidArgument,
        std::string(source_name) + ": no joints (pass URDF limits or set safety.joint_order)");
  }
  if (Status st = complete_limits(c, *s, pre, defaults, opted_out, margin, joints); !st) return st;
  p.joints = std::move(joints);
  if (Status st = read_monitors_and_gpio(c, *s, pre, p); !st) return st;
  if (auto st = validate(p); !st) {
    return error(st.code(), std::string(source_name) + ": " + st.message());
  }
  return p;
}

Result<SafetyParams> load_safety_config(const std::string& path,
                                        const std::vector<JointLimits>& urdf_defaults) {
  std::ifstream f(path);
  if (!f) return error(Errc::kIoError, "safety: cannot open config '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_safety_config(ss.str(), path, urdf_defaults);
}

Status validate(const SafetyParams& p) {
  auto bad = [](const std::string& key, const std::string& why) {
    return error(Errc::kInvalidArgument, "safety." + key + " " + why);
  };
  if (!(p.rate_hz > 0.0 && std::isfinite(p.rate_hz))) return bad("rate_hz", "must be > 0");
  if (!(p.watchdog_timeout_s > 0.0)) return bad("watchdog_timeout_s", "must be > 0");
  if (!(p.enable_settle_s >= 0.0)) return bad("enable_settle_s", "must be >= 0");
  if (!(p.max_stop_time_s > 0.0)) return bad("max_stop_time_s", "must be > 0");
  if (!(p.estop_release_debounce_s >= 0.0)) return bad("estop_release_debounce_s", "must be >= 0");
  if (p.estop_category != 0 && p.estop_category != 1)
    return bad("estop_category", "must be 0 or 1");
  for (const auto* m : {&p.monitor_output, &p.monitor_input}) {
    const char* k = m == &p.monitor_output ? "monitor." : "monitor_input.";
    if (m->window_frames < 1 || m->window_frames > 100000)
      return bad(std::string(k) + "window_frames", "must be in 1..100000");
    if (m->components_per_joint < 1)
      return bad(std::string(k) + "components_per_joint", "must be >= 1");
    if (!(m->reference_per_frame3 >= 0.0))
      return bad(std::string(k) + "reference_per_frame3", "must be >= 0");
    if (!(m->reference_fps >= 0.0)) return bad(std::string(k) + "reference_fps", "must be >= 0");
    if (!(m->threshold_multiple > 0.0))
      return bad(std::string(k) + "threshold_multiple", "must be > 0");
  }
  if (p.gpio.enabled && (p.gpio.estop_line < 0 || p.gpio.enable_line < 0)) {
    return bad("gpio", "enabled = true needs estop_line and enable_line (line offsets >= 0)");
  }
  return validate_for_limiter(p.joints);
}

}  // namespace anim::safety
