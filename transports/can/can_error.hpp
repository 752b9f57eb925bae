#pragma once
// Decoding of SocketCAN error frames (linux/can/error.h layout) and the resulting bus state.
#include <cstdint>
#include <string>

#include "transports/can/can_frame.hpp"

namespace anim::transports::can {

enum class BusState : std::uint8_t { kActive, kWarning, kPassive, kBusOff };
const char* to_string(BusState s);

struct CanErrorInfo {
  std::uint32_t classes = 0;  // CAN_ERR_* class bits from the id
  std::uint8_t lost_arb_bit = 0;
  std::uint8_t controller = 0;  // data[1] CAN_ERR_CRTL_*
  std::uint8_t prot_type = 0, prot_location = 0;
  std::uint8_t transceiver = 0;
  bool has_counters = false;
  std::uint8_t tx_errors = 0, rx_errors = 0;  // data[6], data[7] with CAN_ERR_CNT
};

// nullopt-like: returns false if f is not an error frame.
bool decode_error_frame(const CanFrame& f, CanErrorInfo* out);
// "bus-off", "controller: tx-passive rx-warning", ... for logs.
std::string describe(const CanErrorInfo& e);
// State after this error frame, starting from `prev`.
BusState next_state(BusState prev, const CanErrorInfo& e);
// The mask we subscribe to: timeouts, controller, ACK, bus-off, restarted; not bus-error /
// protocol / lost-arbitration, which flood on a bad bus (openarm's choice).
std::uint32_t default_error_mask();

}  // namespace anim::transports::can
