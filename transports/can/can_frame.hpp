#pragma once
// A CAN / CAN FD frame independent of the OS headers, so codecs, logs and the simulated bus build
// and test on machines without SocketCAN. The id uses Linux canid_t semantics (flags in the top
// bits) so conversion to struct can_frame is a copy.
#include <array>
#include <cstdint>
#include <span>

namespace anim::transports::can {

inline constexpr std::uint32_t kEffFlag = 0x80000000U;  // extended 29-bit id
inline constexpr std::uint32_t kRtrFlag = 0x40000000U;  // remote transmission request
inline constexpr std::uint32_t kErrFlag = 0x20000000U;  // error frame (SocketCAN)
inline constexpr std::uint32_t kSffMask = 0x000007FFU;
inline constexpr std::uint32_t kEffMask = 0x1FFFFFFFU;
inline constexpr std::uint8_t kFdBrs = 0x01;  // CAN FD bit-rate switch
inline constexpr std::uint8_t kFdEsi = 0x02;  // CAN FD error state indicator
// CANFD_FDF: Linux (6.x) sets it on every received CAN FD frame and candump prints it ("##5").
// It only says "this is FD", which CanFrame::fd already does, so readers strip it from fd_flags.
inline constexpr std::uint8_t kFdFdf = 0x04;

struct CanFrame {
  std::uint32_t id = 0;       // arbitration id | kEffFlag/kRtrFlag/kErrFlag
  std::uint8_t len = 0;       // payload bytes: 0..8 classic, 0..64 (FD lengths) for FD
  bool fd = false;            // CAN FD frame
  std::uint8_t fd_flags = 0;  // kFdBrs | kFdEsi, only meaningful when fd
  std::array<std::uint8_t, 64> data{};

  std::uint32_t arbitration_id() const { return id & (extended() ? kEffMask : kSffMask); }
  bool extended() const { return (id & kEffFlag) != 0; }
  bool rtr() const { return (id & kRtrFlag) != 0; }
  bool error() const { return (id & kErrFlag) != 0; }
  std::span<const std::uint8_t> payload() const { return {data.data(), len}; }

  static CanFrame standard(std::uint32_t sid, std::span<const std::uint8_t> bytes) {
    CanFrame f;
    f.id = sid & kSffMask;
    f.len = static_cast<std::uint8_t>(bytes.size() > 8 ? 8 : bytes.size());
    for (std::uint8_t i = 0; i < f.len; ++i) f.data[i] = bytes[i];
    return f;
  }
};

inline bool operator==(const CanFrame& a, const CanFrame& b) {
  if (a.id != b.id || a.len != b.len || a.fd != b.fd || (a.fd && a.fd_flags != b.fd_flags))
    return false;
  for (std::uint8_t i = 0; i < a.len; ++i)
    if (a.data[i] != b.data[i]) return false;
  return true;
}

// CAN FD allows only these payload lengths.
constexpr bool valid_fd_len(unsigned n) {
  return n <= 8 || n == 12 || n == 16 || n == 20 || n == 24 || n == 32 || n == 48 || n == 64;
}

}  // namespace anim::transports::can
