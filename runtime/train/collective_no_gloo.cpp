// The build without Gloo (libgloo-dev missing at configure time): single-process training only.
#include "runtime/train/collective.hpp"

namespace anim::train {

bool gloo_available() { return false; }

Result<std::unique_ptr<Collective>> connect_gloo(const DistOptions& o) {
  if (o.world_size == 1 && o.rank == 0)
    return error(Errc::kInvalidArgument, "a group of one needs no collective");
  return error(Errc::kUnsupported,
               "this build has no Gloo: data-parallel training (--world-size > 1) needs "
               "Debian's libgloo-dev at configure time (scripts/install-deps.sh installs it); "
               "rebuild after installing it");
}

}  // namespace anim::train
