#pragma once
// systemd notification (sd_notify(3)): READY=1, STATUS=..., RELOADING=1, STOPPING=1,
// WATCHDOG=1. Uses libsystemd when the build found it, else the datagram protocol by hand.
// No-op when not started by systemd ($NOTIFY_SOCKET unset).
#include <cstdint>
#include <string>

namespace anim::motiond {

void notify(const std::string& state);
// Watchdog interval [us] requested by the unit (WatchdogSec=), 0 when disabled.
uint64_t watchdog_usec();

}  // namespace anim::motiond
