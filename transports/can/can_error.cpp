#include "transports/can/can_error.hpp"

namespace anim::transports::can {
namespace {
// Values from linux/can/error.h (UAPI, stable); repeated so this file builds without it.
constexpr std::uint32_t kTxTimeout = 0x001, kLostArb = 0x002, kCrtl = 0x004, kProt = 0x008,
                        kTrx = 0x010, kAck = 0x020, kBusOff = 0x040, kBusError = 0x080,
                        kRestarted = 0x100, kCnt = 0x200;
constexpr std::uint8_t kRxOverflow = 0x01, kTxOverflow = 0x02, kRxWarn = 0x04, kTxWarn = 0x08,
                       kRxPassive = 0x10, kTxPassive = 0x20, kActive = 0x40;
}  // namespace

const char* to_string(BusState s) {
  switch (s) {
    case BusState::kActive:
      return "error-active";
    case BusState::kWarning:
      return "error-warning";
    case BusState::kPassive:
      return "error-passive";
    case BusState::kBusOff:
      return "bus-off";
  }
  return "?";
}

bool decode_error_frame(const CanFrame& f, CanErrorInfo* out) {
  if (!f.error()) return false;
  CanErrorInfo e;
  e.classes = f.id & kEffMask;
  const auto& d = f.data;
  if (f.len >= 1) e.lost_arb_bit = d[0];
  if (f.len >= 2) e.controller = d[1];
  if (f.len >= 4) {
    e.prot_type = d[2];
    e.prot_location = d[3];
  }
  if (f.len >= 5) e.transceiver = d[4];
  if ((e.classes & kCnt) && f.len >= 8) {
    e.has_counters = true;
    e.tx_errors = d[6];
    e.rx_errors = d[7];
  }
  if (out != nullptr) *out = e;
  return true;
}

std::string describe(const CanErrorInfo& e) {
  std::string s;
  auto add = [&](const char* t) {
    if (!s.empty()) s += ' ';
    s += t;
  };
  if (e.classes & kBusOff) add("bus-off");
  if (e.classes & kRestarted) add("restarted");
  if (e.classes & kTxTimeout) add("tx-timeout");
  if (e.classes & kAck) add("no-ack");
  if (e.classes & kLostArb) add("lost-arbitration");
  if (e.classes & kProt) add("protocol-violation");
  if (e.classes & kTrx) add("transceiver");
  if (e.classes & kBusError) add("bus-error");
  if (e.classes & kCrtl) {
    add("controller:");
    if (e.controller == 0) s += " unspecified";
    if (e.controller & kRxOverflow) s += " rx-overflow";
    if (e.controller & kTxOverflow) s += " tx-overflow";
    if (e.controller & kRxWarn) s += " rx-warning";
    if (e.controller & kTxWarn) s += " tx-warning";
    if (e.controller & kRxPassive) s += " rx-passive";
    if (e.controller & kTxPassive) s += " tx-passive";
    if (e.controller & kActive) s += " active";
  }
  if (e.has_counters)
    s += " tec=" + std::to_string(e.tx_errors) + " rec=" + std::to_string(e.rx_errors);
  return s.empty() ? "error frame (no class bits)" : s;
}

BusState next_state(BusState prev, const CanErrorInfo& e) {
  if (e.classes & kBusOff) return BusState::kBusOff;
  if (e.classes & kRestarted) return BusState::kActive;
  if (e.classes & kCrtl) {
    if (e.controller & (kRxPassive | kTxPassive)) return BusState::kPassive;
    if (e.controller & (kRxWarn | kTxWarn)) return BusState::kWarning;
    if (e.controller & kActive) return BusState::kActive;
  }
  return prev;
}

std::uint32_t default_error_mask() { return kTxTimeout | kCrtl | kAck | kBusOff | kRestarted; }

}  // namespace anim::transports::can
