#include "transports/can/mit_codec.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace anim::transports::can {

std::uint32_t float_to_uint(float x, float x_min, float x_max, int bits, bool* saturated) {
  bool sat = false;
  if (!std::isfinite(x)) {
    sat = true;
    x = std::clamp(0.f, x_min, x_max);
  } else if (x < x_min) {
    sat = true;
    x = x_min;
  } else if (x > x_max) {
    sat = true;
    x = x_max;
  }
  if (saturated != nullptr) *saturated = sat;
  const float span = x_max - x_min;
  const auto top = static_cast<std::uint32_t>((1u << bits) - 1u);
  if (!(span > 0.f)) return 0;
  // Katz's formula, evaluated in float like the firmware; the clamp below only guards rounding.
  float u = (x - x_min) * static_cast<float>(top) / span;
  // A span near FLT_MAX overflows the product (config loading refuses such ranges, but the codec
  // is public API); the ratio in double is always finite and in [0, top].
  if (!std::isfinite(u))
    u = static_cast<float>((static_cast<double>(x) - x_min) / (static_cast<double>(x_max) - x_min) *
                           static_cast<double>(top));
  return static_cast<std::uint32_t>(std::clamp(u, 0.f, static_cast<float>(top)));
}

float uint_to_float(std::uint32_t u, float x_min, float x_max, int bits) {
  const float span = x_max - x_min;
  const float top = static_cast<float>((1u << bits) - 1u);
  const float x = static_cast<float>(u) * span / top + x_min;
  if (std::isfinite(x)) return x;
  // See float_to_uint; the span itself may overflow float here.
  return static_cast<float>(static_cast<double>(u) / top *
                                (static_cast<double>(x_max) - static_cast<double>(x_min)) +
                            x_min);
}

float quantum(float x_min, float x_max, int bits) {
  return (x_max - x_min) / static_cast<float>((1u << bits) - 1u);
}

EncodedCommand encode_command(std::uint32_t can_id, const MitCommand& c, const MitRanges& r) {
  EncodedCommand out;
  bool s = false;
  std::uint8_t sat = 0;
  const bool nonfinite = !std::isfinite(c.p) || !std::isfinite(c.v) || !std::isfinite(c.kp) ||
                         !std::isfinite(c.kd) || !std::isfinite(c.t_ff);
  const std::uint32_t p = float_to_uint(c.p, r.p_min, r.p_max, 16, &s);
  if (s) sat |= kSatP;
  const std::uint32_t v = float_to_uint(c.v, r.v_min, r.v_max, 12, &s);
  if (s) sat |= kSatV;
  const std::uint32_t kp = float_to_uint(c.kp, r.kp_min, r.kp_max, 12, &s);
  if (s) sat |= kSatKp;
  const std::uint32_t kd = float_to_uint(c.kd, r.kd_min, r.kd_max, 12, &s);
  if (s) sat |= kSatKd;
  const std::uint32_t t = float_to_uint(c.t_ff, r.t_min, r.t_max, 12, &s);
  if (s) sat |= kSatT;
  if (nonfinite) sat |= kSatNonFinite;

  CanFrame& f = out.frame;
  f.id = can_id & (can_id > kSffMask ? kEffMask : kSffMask);
  if (can_id > kSffMask) f.id |= kEffFlag;
  f.len = 8;
  f.data[0] = static_cast<std::uint8_t>(p >> 8);
  f.data[1] = static_cast<std::uint8_t>(p & 0xFF);
  f.data[2] = static_cast<std::uint8_t>(v >> 4);
  f.data[3] = static_cast<std::uint8_t>(((v & 0xF) << 4) | (kp >> 8));
  f.data[4] = static_cast<std::uint8_t>(kp & 0xFF);
  f.data[5] = static_cast<std::uint8_t>(kd >> 4);
  f.data[6] = static_cast<std::uint8_t>(((kd & 0xF) << 4) | (t >> 8));
  f.data[7] = static_cast<std::uint8_t>(t & 0xFF);
  out.saturated = sat;
  return out;
}

std::optional<MitSpecial> as_special(const CanFrame& f) {
  if (f.len != 8 || f.fd) return std::nullopt;
  for (int i = 0; i < 7; ++i)
    if (f.data[i] != 0xFF) return std::nullopt;
  switch (f.data[7]) {
    case 0xFC:
      return MitSpecial::kEnter;
    case 0xFD:
      return MitSpecial::kExit;
    case 0xFE:
      return MitSpecial::kSetZero;
    default:
      return std::nullopt;
  }
}

std::optional<MitCommand> decode_command(const CanFrame& f, const MitRanges& r) {
  if (f.len != 8 || f.rtr() || f.error() || as_special(f)) return std::nullopt;
  const auto& d = f.data;
  const std::uint32_t p = (std::uint32_t{d[0]} << 8) | d[1];
  const std::uint32_t v = (std::uint32_t{d[2]} << 4) | (d[3] >> 4);
  const std::uint32_t kp = ((std::uint32_t{d[3]} & 0xF) << 8) | d[4];
  const std::uint32_t kd = (std::uint32_t{d[5]} << 4) | (d[6] >> 4);
  const std::uint32_t t = ((std::uint32_t{d[6]} & 0xF) << 8) | d[7];
  MitCommand c;
  c.p = uint_to_float(p, r.p_min, r.p_max, 16);
  c.v = uint_to_float(v, r.v_min, r.v_max, 12);
  c.kp = uint_to_float(kp, r.kp_min, r.kp_max, 12);
  c.kd = uint_to_float(kd, r.kd_min, r.kd_max, 12);
  c.t_ff = uint_to_float(t, r.t_min, r.t_max, 12);
  return c;
}

CanFrame special_frame(std::uint32_t can_id, MitSpecial s) {
  CanFrame f;
  f.id = can_id > kSffMask ? ((can_id & kEffMask) | kEffFlag) : can_id;
  f.len = 8;
  for (int i = 0; i < 7; ++i) f.data[i] = 0xFF;
  f.data[7] = static_cast<std::uint8_t>(s);
  return f;
}

CanFrame encode_reply(std::uint32_t reply_can_id, MitVariant variant, const MitReply& r,
                      const MitRanges& ranges) {
  CanFrame f;
  f.id = reply_can_id > kSffMask ? ((reply_can_id & kEffMask) | kEffFlag) : reply_can_id;
  const std::uint32_t p = float_to_uint(r.p, ranges.p_min, ranges.p_max, 16, nullptr);
  const std::uint32_t v = float_to_uint(r.v, ranges.v_min, ranges.v_max, 12, nullptr);
  const std::uint32_t t = float_to_uint(r.t, ranges.t_min, ranges.t_max, 12, nullptr);
  f.data[0] = variant == MitVariant::kDamiao
                  ? static_cast<std::uint8_t>((r.motor_id & 0x0F) | ((r.error & 0x0F) << 4))
                  : r.motor_id;
  f.data[1] = static_cast<std::uint8_t>(p >> 8);
  f.data[2] = static_cast<std::uint8_t>(p & 0xFF);
  f.data[3] = static_cast<std::uint8_t>(v >> 4);
  f.data[4] = static_cast<std::uint8_t>(((v & 0xF) << 4) | (t >> 8));
  f.data[5] = static_cast<std::uint8_t>(t & 0xFF);
  auto clamp8 = [](int x) { return static_cast<std::uint8_t>(std::clamp(x, 0, 255)); };
  switch (variant) {
    case MitVariant::kKatz:
      f.len = 6;
      break;
    case MitVariant::kCubeMars:
      f.len = 8;
      f.data[6] = clamp8(r.temperature);
      f.data[7] = r.error;
      break;
    case MitVariant::kDamiao:
      f.len = 8;
      f.data[6] = clamp8(r.temperature);
      f.data[7] = clamp8(r.rotor_temperature);
      break;
  }
  return f;
}

std::optional<MitReply> parse_reply(const CanFrame& f, MitVariant variant, const MitRanges& r) {
  if (f.rtr() || f.error()) return std::nullopt;
  if (variant == MitVariant::kDamiao ? f.len != 8 : (f.len != 6 && f.len != 8)) return std::nullopt;
  const auto& d = f.data;
  MitReply out;
  const std::uint32_t p = (std::uint32_t{d[1]} << 8) | d[2];
  const std::uint32_t v = (std::uint32_t{d[3]} << 4) | (d[4] >> 4);
  const std::uint32_t t = ((std::uint32_t{d[4]} & 0xF) << 8) | d[5];
  out.p = uint_to_float(p, r.p_min, r.p_max, 16);
  out.v = uint_to_float(v, r.v_min, r.v_max, 12);
  out.t = uint_to_float(t, r.t_min, r.t_max, 12);
  if (variant == MitVariant::kDamiao) {
    out.motor_id = d[0] & 0x0F;
    out.error = d[0] >> 4;
    out.has_temperature = true;
    out.temperature = d[6];
    out.rotor_temperature = d[7];
  } else {
    out.motor_id = d[0];
    if (f.len == 8) {
      out.has_temperature = true;
      out.temperature = d[6];
      out.error = d[7];
    }
  }
  return out;
}

MotorError motor_error(MitVariant variant, std::uint8_t error) noexcept {
  switch (variant) {
    case MitVariant::kKatz:
      return {false, nullptr};
    case MitVariant::kCubeMars:
      switch (error) {
        case 0:
          return {false, "no error"};
        case 1:
          return {true, "over-temperature"};
        case 2:
          return {true, "over-current"};
        case 3:
          return {true, "over-voltage"};
        case 4:
          return {true, "under-voltage"};
        case 5:
          return {true, "encoder fault"};
        case 6:
          return {true, "phase-current unbalance"};
        default:
          return {true, nullptr};
      }
    case MitVariant::kDamiao:
      switch (error) {
        case 0x0:
          return {false, "disabled"};
        case 0x1:
          return {false, "enabled"};
        case 0x8:
          return {true, "over-voltage"};
        case 0x9:
          return {true, "under-voltage"};
        case 0xA:
          return {true, "over-current"};
        case 0xB:
          return {true, "MOS over-temperature"};
        case 0xC:
          return {true, "coil over-temperature"};
        case 0xD:
          return {true, "communication lost"};
        case 0xE:
          return {true, "overload"};
        default:
          return {true, nullptr};
      }
  }
  return {false, nullptr};
}

std::string motor_error_text(MitVariant variant, std::uint8_t error) {
  const MotorError e = motor_error(variant, error);
  const std::string n = std::to_string(error);
  switch (variant) {
    case MitVariant::kKatz:
      return "Katz/MIT reply (no error field)";
    case MitVariant::kCubeMars:
      return "CubeMars error code " + n + " (" +
             (e.meaning ? e.meaning : "unknown error code " + n) + ")";
    case MitVariant::kDamiao: {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%X", static_cast<unsigned>(error));
      return std::string("Damiao status ") + hex + " (" +
             (e.meaning ? e.meaning : "unknown status " + n) + ")";
    }
  }
  return "error " + n;
}

}  // namespace anim::transports::can
