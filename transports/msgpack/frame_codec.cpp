#include "transports/msgpack/frame_codec.hpp"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <variant>

#include "transports/msgpack/command_codec.hpp"

namespace anim::mpk {
namespace {

using Packer = msgpack::packer<msgpack::sbuffer>;

void key(Packer& pk, std::string_view k) {
  pk.pack_str(static_cast<uint32_t>(k.size()));
  pk.pack_str_body(k.data(), static_cast<uint32_t>(k.size()));
}
void str(Packer& pk, std::string_view s) { key(pk, s); }
// Raw float32/float64 (msgpack-c's pack_float/pack_double turn integral values into ints).
void f32(msgpack::sbuffer& sb, float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  const char b[5] = {static_cast<char>(0xca), static_cast<char>(u >> 24),
                     static_cast<char>(u >> 16), static_cast<char>(u >> 8), static_cast<char>(u)};
  sb.write(b, 5);
}
void f64(msgpack::sbuffer& sb, double d) {
  uint64_t u;
  std::memcpy(&u, &d, 8);
  char b[9];
  b[0] = static_cast<char>(0xcb);
  for (int i = 0; i < 8; ++i) b[1 + i] = static_cast<char>(u >> (8 * (7 - i)));
  sb.write(b, 9);
}
void floats(msgpack::sbuffer& sb, Packer& pk, const float* p, size_t n) {
  pk.pack_array(static_cast<uint32_t>(n));
  for (size_t i = 0; i < n; ++i) f32(sb, p ? p[i] : 0.f);
}

}  // namespace

std::string_view FrameEncoder::pose(const PoseView& p) {
  sb_.clear();
  Packer pk(sb_);
  pk.pack_map(11);
  key(pk, "v"), pk.pack_int(kProtocolVersion);
  key(pk, "seq"), pk.pack_uint64(p.seq);
  key(pk, "t_mono_ns"), pk.pack_int64(p.t_mono_ns);
  key(pk, "t_wall_ns"), pk.pack_int64(p.t_wall_ns);
  key(pk, "frame"), f64(sb_, p.frame);
  key(pk, "segment_id"), pk.pack_uint64(p.segment_id);
  key(pk, "text"), str(pk, p.text);
  key(pk, "holding"), p.holding ? pk.pack_true() : pk.pack_false();
  key(pk, "root_pos"), floats(sb_, pk, p.root_pos, 3);
  key(pk, "root_quat"), floats(sb_, pk, p.root_quat, 4);
  key(pk, "joints"), floats(sb_, pk, p.joints, p.joint_count * 3);
  return {sb_.data(), sb_.size()};
}

std::string_view FrameEncoder::model_frame(const ModelFrameView& f) {
  sb_.clear();
  Packer pk(sb_);
  pk.pack_map(8);
  key(pk, "v"), pk.pack_int(kProtocolVersion);
  key(pk, "index"), pk.pack_int64(f.index);
  key(pk, "t_mono_ns"), pk.pack_int64(f.t_mono_ns);
  key(pk, "segment_id"), pk.pack_uint64(f.segment_id);
  key(pk, "text"), str(pk, f.text);
  key(pk, "root_pos"), floats(sb_, pk, f.root_pos, 3);
  key(pk, "root_yaw"), f32(sb_, f.root_yaw);
  key(pk, "joints"), floats(sb_, pk, f.joints, f.joint_count * 3);
  return {sb_.data(), sb_.size()};
}

Result<DecodedFrame> decode_frame(std::string_view bytes) {
  DecodeLimits lim;
  lim.max_bytes = 4 << 20;
  lim.max_items = 1 << 16;
  auto v = decode(bytes, lim);
  if (!v) return v.status();
  if (!v->is_map()) return error(Errc::kParseError, "frame payload is not a map");
  DecodedFrame d;
  auto num = [&](const char* k, double dflt = 0) {
    const Value* x = v->find(k);
    return x && x->is_number() ? x->as_double() : dflt;
  };
  auto arr = [&](const char* k, std::vector<float>& out) {
    const Value* x = v->find(k);
    if (!x || !x->as_array()) return;
    for (const auto& e : *x->as_array()) out.push_back(static_cast<float>(e.as_double()));
  };
  if (const Value* ver = v->find("v"); !ver || ver->as_double() != kProtocolVersion)
    return error(Errc::kUnsupported, "frame has no \"v\": 1");
  // Counters are read exactly when they are integers; a float from another encoder is
  // saturated, because casting a NaN or out-of-range double to an integer is undefined.
  auto u64 = [&](const char* k) -> uint64_t {
    const Value* x = v->find(k);
    if (!x) return 0;
    if (const auto* u = std::get_if<uint64_t>(&x->v)) return *u;
    if (const auto* i = std::get_if<int64_t>(&x->v)) return *i < 0 ? 0 : static_cast<uint64_t>(*i);
    const double f = x->as_double();
    if (!(f > 0)) return 0;
    return f >= 18446744073709551616.0 ? UINT64_MAX : static_cast<uint64_t>(f);
  };
  auto sat_i64 = [](double f) -> int64_t {
    if (std::isnan(f)) return 0;
    if (f >= 9223372036854775807.0) return INT64_MAX;
    if (f <= -9223372036854775808.0) return INT64_MIN;
    return static_cast<int64_t>(f);
  };
  auto i64 = [&](const char* k) -> int64_t {
    const Value* x = v->find(k);
    if (!x) return 0;
    if (const auto* i = std::get_if<int64_t>(&x->v)) return *i;
    if (const auto* u = std::get_if<uint64_t>(&x->v))
      return *u > static_cast<uint64_t>(INT64_MAX) ? INT64_MAX : static_cast<int64_t>(*u);
    return sat_i64(x->as_double());
  };
  d.seq = u64("seq");
  d.frame = num("frame", num("index"));
  d.index = v->find("index") ? i64("index") : sat_i64(d.frame + 0.5);
  d.t_mono_ns = i64("t_mono_ns");
  d.segment_id = u64("segment_id");
  if (const Value* t = v->find("text"); t && t->as_string()) d.text = *t->as_string();
  if (const Value* h = v->find("holding"); h && std::holds_alternative<bool>(h->v))
    d.holding = std::get<bool>(h->v);
  d.root_yaw = static_cast<float>(num("root_yaw"));
  arr("root_pos", d.root_pos);
  arr("root_quat", d.root_quat);
  arr("joints", d.joints);
  return d;
}

}  // namespace anim::mpk
