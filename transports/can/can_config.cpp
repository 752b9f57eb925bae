#include "transports/can/can_config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

namespace anim::transports::can {
namespace {

std::string where(std::string_view source, const toml::node& n, const std::string& key) {
  const auto& s = n.source();
  std::string w = std::string(source) + ": " + key;
  if (s.begin.line > 0) w += " (line " + std::to_string(s.begin.line) + ")";
  return w;
}

// Reads an optional number into out; error if present with the wrong type or non-finite.
Status get_float(const toml::table& t, std::string_view source, const std::string& path,
                 const char* key, float* out) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return Status::ok();
  std::optional<double> v = n->value<double>();
  // The value is stored as float: larger magnitudes would become infinite ranges or gains.
  if (!v || !std::isfinite(*v) || std::fabs(*v) > std::numeric_limits<float>::max())
    return error(Errc::kInvalidArgument, where(source, *n, path + key) + ": expected a number");
  *out = static_cast<float>(*v);
  return Status::ok();
}

Status get_id(const toml::table& t, std::string_view source, const std::string& path,
              const char* key, std::uint32_t* out, bool required) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required)
      return error(Errc::kInvalidArgument,
                   std::string(source) + ": " + path + key + " is required");
    return Status::ok();
  }
  // value_exact: toml++'s converting value<int64_t>() casts floats like 1e34 unchecked (UB).
  std::optional<std::int64_t> v = n->value_exact<std::int64_t>();
  if (!v || *v < 0 || *v > 0x1FFFFFFF)
    return error(Errc::kInvalidArgument,
                 where(source, *n, path + key) + ": expected a CAN id 0..0x1FFFFFFF");
  *out = static_cast<std::uint32_t>(*v);
  return Status::ok();
}

Status get_bool(const toml::table& t, std::string_view source, const char* key, bool* out) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return Status::ok();
  std::optional<bool> v = n->value<bool>();
  if (!v) return error(Errc::kInvalidArgument, where(source, *n, key) + ": expected true/false");
  *out = *v;
  return Status::ok();
}

// Range keys: symmetric `p`/`v`/`t` (±value) or explicit p_min/p_max etc.
Status read_ranges(const toml::table& t, std::string_view source, const std::string& path,
                   MitRanges* r) {
  struct Sym {
    const char* key;
    float* lo;
    float* hi;
  } syms[] = {
      {"p", &r->p_min, &r->p_max}, {"v", &r->v_min, &r->v_max}, {"t", &r->t_min, &r->t_max}};
  for (auto& s : syms) {
    float v = NAN;
    if (auto st = get_float(t, source, path, s.key, &v); !st) return st;
    if (!std::isnan(v)) {
      if (!(v > 0.f))
        return error(Errc::kInvalidArgument,
                     std::string(source) + ": " + path + s.key + " must be > 0");
      *s.lo = -v;
      *s.hi = v;
    }
  }
  const std::pair<const char*, float*> keys[] = {
      {"p_min", &r->p_min},   {"p_max", &r->p_max},  {"v_min", &r->v_min},   {"v_max", &r->v_max},
      {"t_min", &r->t_min},   {"t_max", &r->t_max},  {"kp_min", &r->kp_min}, {"kp_max", &r->kp_max},
      {"kd_min", &r->kd_min}, {"kd_max", &r->kd_max}};
  for (const auto& [k, dst] : keys)
    if (auto st = get_float(t, source, path, k, dst); !st) return st;
  return Status::ok();
}

Status check_ranges(const MitRanges& r, std::string_view source, const std::string& what) {
  auto bad = [&](const char* n, float lo, float hi) -> Status {
    // Motor firmware maps raw <-> value in float as u * span / (2^16 - 1): a span whose product
    // with 2^16 overflows float cannot be a range any drive decodes, so it is a typo.
    if (lo < hi && std::isfinite((hi - lo) * 65536.f)) return Status::ok();
    return error(Errc::kInvalidArgument, std::string(source) + ": " + what + ": " + n +
                                             "_min must be < " + n +
                                             "_max, with a span below 5e33 (float firmware)");
  };
  for (auto st :
       {bad("p", r.p_min, r.p_max), bad("v", r.v_min, r.v_max), bad("t", r.t_min, r.t_max),
        bad("kp", r.kp_min, r.kp_max), bad("kd", r.kd_min, r.kd_max)})
    if (!st) return st;
  return Status::ok();
}

}  // namespace

const char* to_string(MitVariant v) {
  switch (v) {
    case MitVariant::kKatz:
      return "katz";
    case MitVariant::kCubeMars:
      return "cubemars";
    case MitVariant::kDamiao:
      return "damiao";
  }
  return "?";
}

int RobotCanConfig::joint_for_command(std::size_t bus, std::uint32_t can_id) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].bus == bus && joints[i].can_id == can_id) return static_cast<int>(i);
  return -1;
}

int RobotCanConfig::joint_for_reply(std::size_t bus, const CanFrame& f) const {
  const std::uint32_t id = f.arbitration_id();
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const auto& j = joints[i];
    if (j.bus != bus) continue;
    if (protocol == MitVariant::kDamiao) {
      if (j.reply_id == id) return static_cast<int>(i);
    } else if (id == master_id && f.len >= 1 && f.data[0] == (j.can_id & 0xFF)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

int RobotCanConfig::joint_index(std::string_view name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

int RobotCanConfig::bus_index(std::string_view name) const {
  for (std::size_t i = 0; i < buses.size(); ++i)
    if (buses[i].first == name) return static_cast<int>(i);
  return -1;
}

MitCommand joint_to_motor(const CanJointConfig& j, float q, float dq, float tau, float kp,
                          float kd) {
  return MitCommand{j.sign * q + j.offset, j.sign * dq, kp, kd, j.sign * tau};
}

void motor_to_joint(const CanJointConfig& j, float p, float v, float t, float* q, float* dq,
                    float* tau) {
  // sign is +-1, so dividing and multiplying are the same.
  if (q != nullptr) *q = (p - j.offset) * j.sign;
  if (dq != nullptr) *dq = v * j.sign;
  if (tau != nullptr) *tau = t * j.sign;
}

Result<RobotCanConfig> parse_robot_can_config(std::string_view text, std::string_view source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << source << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
       << e.description();
    return error(Errc::kParseError, os.str());
  }
  RobotCanConfig c;
  c.source = std::string(source);
  c.robot = root["robot"].value_or(std::string{});
  if (const toml::node* n = root.get("protocol")) {
    const auto p = n->value<std::string>();
    if (p == "katz")
      c.protocol = MitVariant::kKatz;
    else if (p == "cubemars")
      c.protocol = MitVariant::kCubeMars;
    else if (p == "damiao")
      c.protocol = MitVariant::kDamiao;
    else
      return error(Errc::kInvalidArgument, where(source, *n, "protocol") +
                                               ": expected \"katz\", \"cubemars\" or \"damiao\"");
  }
  if (auto st = get_id(root, source, "", "master_id", &c.master_id, false); !st) return st;
  if (auto st = get_bool(root, source, "enable_on_open", &c.enable_on_open); !st) return st;
  if (auto st = get_bool(root, source, "disable_on_close", &c.disable_on_close); !st) return st;
  if (const toml::node* n = root.get("estop")) {
    const auto e = n->value<std::string>();
    if (e == "damping")
      c.estop = EstopAction::kDamping;
    else if (e == "disable")
      c.estop = EstopAction::kDisable;
    else
      return error(Errc::kInvalidArgument,
                   where(source, *n, "estop") + ": expected \"damping\" or \"disable\"");
  }
  if (auto st = get_float(root, source, "", "damping_kd", &c.damping_kd); !st) return st;

  if (const toml::table* b = root["buses"].as_table()) {
    for (const auto& [k, v] : *b) {
      const auto spec = v.value<std::string>();
      if (!spec || spec->empty())
        return error(Errc::kInvalidArgument, where(source, v, "buses." + std::string(k.str())) +
                                                 ": expected a bus spec string like \"sim:robot\"");
      c.buses.emplace_back(std::string(k.str()), *spec);
    }
  }
  if (c.buses.empty()) c.buses.emplace_back("main", "sim:robot");

  // Models: named range sets.
  std::vector<std::pair<std::string, MitRanges>> models;
  if (const toml::table* m = root["models"].as_table()) {
    for (const auto& [k, v] : *m) {
      const toml::table* mt = v.as_table();
      const std::string path = "models." + std::string(k.str()) + ".";
      if (mt == nullptr)
        return error(Errc::kInvalidArgument, where(source, v, path) + ": expected a table");
      MitRanges r;
      if (auto st = read_ranges(*mt, source, path, &r); !st) return st;
      if (auto st = check_ranges(r, source, path); !st) return st;
      models.emplace_back(std::string(k.str()), r);
    }
  }
  const toml::table empty;
  const toml::table* defaults = root["defaults"].as_table();
  if (defaults == nullptr) defaults = &empty;
  float sim_inertia = 0.05f, sim_friction = 0.05f;
  if (const toml::table* s = root["sim"].as_table()) {
    if (auto st = get_float(*s, source, "sim.", "inertia", &sim_inertia); !st) return st;
    if (auto st = get_float(*s, source, "sim.", "friction", &sim_friction); !st) return st;
    if (!(sim_inertia > 0.f))
      return error(Errc::kInvalidArgument, std::string(source) + ": sim.inertia must be > 0");
  }

  const toml::array* joints = root["joints"].as_array();
  if (joints == nullptr || joints->empty())
    return error(Errc::kInvalidArgument,
                 std::string(source) + ": needs at least one [[joints]] entry");
  for (std::size_t i = 0; i < joints->size(); ++i) {
    const toml::table* jt = (*joints)[i].as_table();
    const std::string path = "joints[" + std::to_string(i) + "].";
    if (jt == nullptr)
      return error(Errc::kInvalidArgument, std::string(source) + ": " + path + " must be a table");
    CanJointConfig j;
    j.name = (*jt)["name"].value_or(std::string{});
    if (j.name.empty())
      return error(Errc::kInvalidArgument, std::string(source) + ": " + path + "name is required");
    if (c.joint_index(j.name) >= 0)
      return error(Errc::kInvalidArgument,
                   std::string(source) + ": duplicate joint '" + j.name + "'");
    if (auto st = get_id(*jt, source, path, "id", &j.can_id, true); !st) return st;
    j.reply_id = c.protocol == MitVariant::kDamiao ? j.can_id + 0x10 : c.master_id;
    if (auto st = get_id(*jt, source, path, "reply_id", &j.reply_id, false); !st) return st;
    // Layering: [defaults] < [models.X] < joint keys.
    j.model = (*jt)["model"].value_or((*defaults)["model"].value_or(std::string{}));
    if (!j.model.empty()) {
      auto it = std::find_if(models.begin(), models.end(),
                             [&](const auto& m) { return m.first == j.model; });
      if (it == models.end())
        return error(Errc::kInvalidArgument, std::string(source) + ": " + path + "model '" +
                                                 j.model + "' is not defined in [models]");
      j.ranges = it->second;
    }
    if (auto st = read_ranges(*jt, source, path, &j.ranges); !st) return st;
    if (auto st = check_ranges(j.ranges, source, "joint '" + j.name + "'"); !st) return st;
    j.kp = 0.f;
    j.kd = 0.f;
    for (const toml::table* t : {defaults, jt}) {
      if (auto st = get_float(*t, source, t == jt ? path : "defaults.", "kp", &j.kp); !st)
        return st;
      if (auto st = get_float(*t, source, t == jt ? path : "defaults.", "kd", &j.kd); !st)
        return st;
    }
    if (auto st = get_float(*jt, source, path, "sign", &j.sign); !st) return st;
    if (j.sign != 1.f && j.sign != -1.f)
      return error(Errc::kInvalidArgument,
                   std::string(source) + ": " + path + "sign must be 1 or -1");
    if (auto st = get_float(*jt, source, path, "offset", &j.offset); !st) return st;
    j.sim_inertia = sim_inertia;
    j.sim_friction = sim_friction;
    if (auto st = get_float(*jt, source, path, "sim_inertia", &j.sim_inertia); !st) return st;
    if (auto st = get_float(*jt, source, path, "sim_friction", &j.sim_friction); !st) return st;
    const std::string bus =
        (*jt)["bus"].value_or((*defaults)["bus"].value_or(c.buses.front().first));
    const int bi = c.bus_index(bus);
    if (bi < 0)
      return error(Errc::kInvalidArgument, std::string(source) + ": " + path + "bus '" + bus +
                                               "' is not defined in [buses]");
    j.bus = static_cast<std::size_t>(bi);
    if (j.kp < j.ranges.kp_min || j.kp > j.ranges.kp_max || j.kd < j.ranges.kd_min ||
        j.kd > j.ranges.kd_max)
      return error(Errc::kInvalidArgument, std::string(source) + ": joint '" + j.name +
                                               "': kp/kd outside the motor's kp/kd range");
    if (c.joint_for_command(j.bus, j.can_id) >= 0)
      return error(Errc::kInvalidArgument, std::string(source) + ": joint '" + j.name +
                                               "': CAN id " + std::to_string(j.can_id) +
                                               " already used on bus '" + bus + "'");
    c.joints.push_back(std::move(j));
  }
  // A reply id that equals a command id would make motors read each other's status as commands.
  for (const auto& j : c.joints) {
    const std::uint32_t rid = c.protocol == MitVariant::kDamiao ? j.reply_id : c.master_id;
    const int other = c.joint_for_command(j.bus, rid);
    if (other >= 0)
      return error(Errc::kInvalidArgument,
                   std::string(source) + ": joint '" + j.name + "': reply id " +
                       std::to_string(rid) + " collides with the command id of joint '" +
                       c.joints[static_cast<std::size_t>(other)].name + "'");
  }
  return c;
}

Result<RobotCanConfig> load_robot_can_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) return error(Errc::kNotFound, "cannot open robot CAN config '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_robot_can_config(ss.str(), path);
}

}  // namespace anim::transports::can
