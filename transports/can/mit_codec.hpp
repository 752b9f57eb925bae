#pragma once
// MIT mini-cheetah / CubeMars AK / Damiao MIT-mode codec (ecosystem-conventions.md §1.1, §1.2).
//
// Command: 8 bytes, big-endian bit packing p16 v12 kp12 kd12 t12, each value mapped linearly onto
// [min, max] with u = (clamp(x) - min) * ((1 << bits) - 1) / (max - min), truncated - the formula
// of Ben Katz's firmware, computed in float as it does. Out-of-range inputs saturate at the range
// ends and set a bit in the returned mask; they are never wrapped. Non-finite inputs encode as the
// clamped 0 and set kSatNonFinite, so callers can refuse them.
#include <cstdint>
#include <optional>
#include <string>

#include "transports/can/can_frame.hpp"

namespace anim::transports::can {

// Per-motor value ranges; they must match the motor firmware (PMAX/VMAX/TMAX registers).
struct MitRanges {
  float p_min = -12.5f, p_max = 12.5f;
  float v_min = -50.f, v_max = 50.f;
  float kp_min = 0.f, kp_max = 500.f;
  float kd_min = 0.f, kd_max = 5.f;
  float t_min = -18.f, t_max = 18.f;
};

struct MitCommand {
  float p = 0.f;     // rad
  float v = 0.f;     // rad/s
  float kp = 0.f;    // Nm/rad
  float kd = 0.f;    // Nm*s/rad
  float t_ff = 0.f;  // Nm
};

enum SaturationBits : std::uint8_t {
  kSatP = 1u << 0,
  kSatV = 1u << 1,
  kSatKp = 1u << 2,
  kSatKd = 1u << 3,
  kSatT = 1u << 4,
  kSatNonFinite = 1u << 5,
};

struct EncodedCommand {
  CanFrame frame;
  std::uint8_t saturated = 0;  // SaturationBits
};

// Reply layouts.
enum class MitVariant : std::uint8_t {
  kKatz,      // 6-byte reply [id][p16][v12 i12] to the master id
  kCubeMars,  // same 6 bytes + [6] temperature, [7] error code
  kDamiao,    // [id | status<<4][p16][v12 t12][MOS temp][rotor temp] on the motor's master id
};

struct MitReply {
  std::uint8_t motor_id = 0;  // from data[0] (low nibble only for Damiao)
  float p = 0.f, v = 0.f, t = 0.f;
  bool has_temperature = false;
  std::int16_t temperature = 0;        // degC: CubeMars data[6] / Damiao MOS temperature
  std::int16_t rotor_temperature = 0;  // Damiao only
  std::uint8_t error = 0;              // CubeMars error code / Damiao status nibble
};

// Special frames (same CAN id as commands).
enum class MitSpecial : std::uint8_t { kEnter = 0xFC, kExit = 0xFD, kSetZero = 0xFE };

std::uint32_t float_to_uint(float x, float x_min, float x_max, int bits, bool* saturated);
float uint_to_float(std::uint32_t u, float x_min, float x_max, int bits);
// One quantisation step of a field (for tolerance checks).
float quantum(float x_min, float x_max, int bits);

EncodedCommand encode_command(std::uint32_t can_id, const MitCommand& c, const MitRanges& r);
// Decodes an 8-byte command frame; nullopt for wrong length or for a special frame.
std::optional<MitCommand> decode_command(const CanFrame& f, const MitRanges& r);

CanFrame special_frame(std::uint32_t can_id, MitSpecial s);
// Which special frame this is, if any.
std::optional<MitSpecial> as_special(const CanFrame& f);

// Reply encode (used by the simulated motors) / parse. Parse returns nullopt when the length does
// not fit the variant (6 or 8 bytes for Katz/CubeMars, 8 for Damiao).
CanFrame encode_reply(std::uint32_t reply_can_id, MitVariant variant, const MitReply& r,
                      const MitRanges& ranges);
std::optional<MitReply> parse_reply(const CanFrame& f, MitVariant variant, const MitRanges& r);

// What a reply's error field (MitReply::error) means under `variant` (ecosystem-conventions.md
// §1.1, §1.2). CubeMars error code: 0 none, 1 over-temperature, 2 over-current, 3 over-voltage,
// 4 under-voltage, 5 encoder fault, 6 phase-current unbalance; any other non-zero code is an
// unknown fault. Damiao status nibble: 0 disabled and 1 enabled are states, not faults; 8
// over-voltage, 9 under-voltage, A over-current, B MOS over-temperature, C coil over-temperature,
// D communication lost, E overload; the undefined values are treated as faults too (a status the
// motor does not document is no reason to keep driving it). Katz/plain MIT replies have no error
// field: never a fault, whatever the byte holds.
struct MotorError {
  bool fault = false;
  const char* meaning = nullptr;  // "over-current", "enabled", ...; nullptr for undefined codes
};
MotorError motor_error(MitVariant variant, std::uint8_t error) noexcept;
// For status text, e.g. "CubeMars error code 2 (over-current)", "Damiao status 0xA
// (over-current)", "Damiao status 0xF (unknown status 15)". Allocates.
std::string motor_error_text(MitVariant variant, std::uint8_t error);

}  // namespace anim::transports::can
