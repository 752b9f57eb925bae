// Built only when Gloo's headers were found (libgloo-dev; runtime/train/CMakeLists.txt):
// Debian's LibTorch ships ProcessGroupGloo, whose header includes Gloo's own.
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "runtime/core/strings.hpp"
#include "runtime/train/collective.hpp"

namespace anim::train {

namespace {

bool is_loopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

class GlooCollective final : public Collective {
 public:
  GlooCollective(c10::intrusive_ptr<c10d::Store> store,
                 c10::intrusive_ptr<c10d::ProcessGroupGloo> pg, int rank, int world,
                 std::chrono::milliseconds timeout)
      : store_(std::move(store)),
        pg_(std::move(pg)),
        rank_(rank),
        world_(world),
        timeout_(timeout) {}
  int rank() const override { return rank_; }
  int world_size() const override { return world_; }
  void all_reduce_sum(torch::Tensor& flat) override {
    std::vector<at::Tensor> v{flat};
    pg_->allreduce(v)->wait(timeout_);
  }
  void broadcast_from_root(torch::Tensor& flat) override {
    std::vector<at::Tensor> v{flat};
    c10d::BroadcastOptions o;
    o.rootRank = 0;
    pg_->broadcast(v, o)->wait(timeout_);
  }

 private:
  c10::intrusive_ptr<c10d::Store> store_;  // the group's rendezvous; kept for the group's life
  c10::intrusive_ptr<c10d::ProcessGroupGloo> pg_;
  int rank_, world_;
  std::chrono::milliseconds timeout_;
};

}  // namespace

bool gloo_available() { return true; }

Result<std::unique_ptr<Collective>> connect_gloo(const DistOptions& o) {
  if (o.world_size < 1) return error(Errc::kInvalidArgument, "--world-size must be at least 1");
  if (o.rank < 0 || o.rank >= o.world_size)
    return error(Errc::kInvalidArgument, "--rank " + std::to_string(o.rank) + " outside 0.." +
                                             std::to_string(o.world_size - 1));
  const std::string where = o.store_host + ":" + std::to_string(o.store_port);
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<uint16_t>(o.store_port);
    so.isServer = o.rank == 0;
    so.numWorkers = static_cast<size_t>(o.world_size);
    so.waitWorkers = true;
    so.timeout = o.timeout;
    auto store = c10::make_intrusive<c10d::TCPStore>(o.store_host, so);
    auto popts = c10d::ProcessGroupGloo::Options::create(
        std::chrono::duration_cast<std::chrono::milliseconds>(o.timeout));
    if (!o.iface.empty())
      popts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(o.iface));
    else if (is_loopback(o.store_host))
      popts->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname(o.store_host));
    else
      popts->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    popts->threads = 1;  // one collective at a time; the step's compute owns the cores
    auto pg = c10::make_intrusive<c10d::ProcessGroupGloo>(store, o.rank, o.world_size, popts);
    return std::unique_ptr<Collective>(std::make_unique<GlooCollective>(
        store, pg, o.rank, o.world_size,
        std::chrono::duration_cast<std::chrono::milliseconds>(o.timeout)));
  } catch (const std::exception& e) {
    return error(Errc::kUnavailable,
                 "rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size) +
                     ": cannot join the training group at " + where + ": " + first_line(e.what()));
  }
}

}  // namespace anim::train
