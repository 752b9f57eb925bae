#pragma once
// What a SIGHUP reload can apply to a running daemon, and what it cannot. Only [stream], the
// meta/status periods, settle_s and max_request_bytes are applied live; everything else is
// bound at start (sockets, threads, the sampler, the robot path). A changed key that is not
// applied must be named to the operator, never silently dropped.
#include <string>
#include <vector>

#include "runtime/engine/params.hpp"

namespace anim::engine {

// Config keys ("[table] key") whose value differs between `running` and `loaded` and that only
// take effect after a restart, in config-file order.
std::vector<std::string> keys_needing_restart(const RuntimeParams& running,
                                              const RuntimeParams& loaded);

}  // namespace anim::engine
