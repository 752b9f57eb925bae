#include "transports/msgpack/joints_codec.hpp"

#include <limits>

#include "transports/msgpack/value.hpp"

namespace anim::mpk {

void encode_joints(const JointsView& j, msgpack::sbuffer& out) {
  out.clear();
  msgpack::packer<msgpack::sbuffer> pk(out);
  pk.pack_map(10);
  pk.pack("v"), pk.pack(1);
  pk.pack("seq"), pk.pack(j.seq);
  pk.pack("t_mono_ns"), pk.pack(j.t_mono_ns);
  pk.pack("t_wall_ns"), pk.pack(j.t_wall_ns);
  pk.pack("state"), pk.pack(j.state);
  pk.pack("motors_enabled"), pk.pack(j.motors_enabled);
  pk.pack("flags"), pk.pack(j.flags);
  pk.pack("position");
  pk.pack_array(static_cast<uint32_t>(j.position.size()));
  for (float v : j.position) pk.pack_float(v);
  pk.pack("velocity");
  pk.pack_array(static_cast<uint32_t>(j.velocity.size()));
  for (float v : j.velocity) pk.pack_float(v);
  pk.pack("root");
  pk.pack_array(7);
  for (int k = 0; k < 3; ++k) pk.pack_float(j.root_pos[k]);
  for (int k = 0; k < 4; ++k) pk.pack_float(j.root_quat[k]);
}

namespace {

Status missing(const char* key, const char* what) {
  return error(Errc::kParseError, std::string("joints: \"") + key + "\" " + what);
}

template <class T>
Status get_int(const Value& m, const char* key, T* out) {
  const Value* v = m.find(key);
  if (v == nullptr) return missing(key, "missing");
  if (const auto* i = std::get_if<int64_t>(&v->v)) {
    if (*i < static_cast<int64_t>(std::numeric_limits<T>::min()) ||
        (*i > 0 &&
         static_cast<uint64_t>(*i) > static_cast<uint64_t>(std::numeric_limits<T>::max())))
      return missing(key, "out of range");
    *out = static_cast<T>(*i);
    return Status::ok();
  }
  if (const auto* u = std::get_if<uint64_t>(&v->v)) {
    if (*u > static_cast<uint64_t>(std::numeric_limits<T>::max()))
      return missing(key, "out of range");
    *out = static_cast<T>(*u);
    return Status::ok();
  }
  return missing(key, "is not an integer");
}

Status get_floats(const Value& m, const char* key, std::vector<float>* out) {
  const Value* v = m.find(key);
  if (v == nullptr) return missing(key, "missing");
  const Array* a = v->as_array();
  if (a == nullptr) return missing(key, "is not an array");
  out->clear();
  for (const Value& x : *a) {
    if (!x.is_number()) return missing(key, "holds a non-number");
    out->push_back(static_cast<float>(x.as_double()));
  }
  return Status::ok();
}

}  // namespace

Result<DecodedJoints> decode_joints(std::string_view bytes) {
  auto v = decode(bytes);
  if (!v) return v.status();
  if (!v->is_map()) return error(Errc::kParseError, "joints: not a map");
  DecodedJoints d;
  int version = 0;
  if (Status st = get_int(*v, "v", &version); !st) return st;
  if (version != 1) return error(Errc::kParseError, "joints: unknown version");
  if (Status st = get_int(*v, "seq", &d.seq); !st) return st;
  if (Status st = get_int(*v, "t_mono_ns", &d.t_mono_ns); !st) return st;
  if (Status st = get_int(*v, "t_wall_ns", &d.t_wall_ns); !st) return st;
  const Value* s = v->find("state");
  if (s == nullptr || !s->is_string()) return missing("state", "missing or not a string");
  d.state = *s->as_string();
  const Value* e = v->find("motors_enabled");
  if (e == nullptr || !std::holds_alternative<bool>(e->v))
    return missing("motors_enabled", "missing or not a bool");
  d.motors_enabled = std::get<bool>(e->v);
  if (Status st = get_int(*v, "flags", &d.flags); !st) return st;
  if (Status st = get_floats(*v, "position", &d.position); !st) return st;
  if (Status st = get_floats(*v, "velocity", &d.velocity); !st) return st;
  if (d.position.size() != d.velocity.size())
    return error(Errc::kParseError, "joints: position and velocity differ in length");
  if (Status st = get_floats(*v, "root", &d.root); !st) return st;
  if (d.root.size() != 7) return missing("root", "does not hold 7 values");
  return d;
}

}  // namespace anim::mpk
