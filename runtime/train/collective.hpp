#pragma once
// Data-parallel training across processes and machines on PyTorch's own engine: c10d's TCPStore
// for the rendezvous and ProcessGroupGloo for the collectives (what PyTorch DDP runs on CPU).
// Every rank calls the collectives in the same order; a peer that fails or stops answering makes
// the caller's collective throw (after `timeout`), which the trainer turns into a clean stop.
#include <torch/torch.h>

#include <chrono>
#include <memory>
#include <string>

#include "runtime/core/status.hpp"

namespace anim::train {

struct DistOptions {
  int world_size = 1;
  int rank = 0;
  std::string store_host = "127.0.0.1";  // rank 0 serves the TCPStore here; the others connect
  int store_port = 29500;
  // Network interface Gloo's sockets bind to ("" = the address of store_host when it is
  // loopback, else the one the host name resolves to). Set it on multi-homed machines.
  std::string iface;
  std::chrono::seconds timeout{300};  // rendezvous and every collective
};

// Parses "HOST:PORT" (PORT 1-65535) into opts.store_host / store_port.
Status parse_store_address(const std::string& s, DistOptions* opts);

class Collective {
 public:
  virtual ~Collective() = default;
  virtual int rank() const = 0;
  virtual int world_size() const = 0;
  // In place: every rank ends with the element-wise sum over ranks. `flat` is contiguous float
  // in host memory: the trainer stages device tensors there (docs/training.md, "Devices").
  virtual void all_reduce_sum(torch::Tensor& flat) = 0;
  // In place: every rank ends with rank 0's values.
  virtual void broadcast_from_root(torch::Tensor& flat) = 0;
};

// Joins the group (blocks until all world_size ranks have joined or the timeout passes).
// Fails clearly when this build has no Gloo (libgloo-dev missing at configure time).
Result<std::unique_ptr<Collective>> connect_gloo(const DistOptions& opts);

// Whether connect_gloo can work in this build.
bool gloo_available();

}  // namespace anim::train
