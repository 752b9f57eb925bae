#pragma once
// Test helper for replays that drive motors: simulated motors on a simulated bus, answering on
// their own thread (so a replay can read feedback), and recording every frame they receive with
// the sender's send time, i.e. what real motors would see on the wire and when.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "transports/can/bus.hpp"
#include "transports/can/can_config.hpp"
#include "transports/can/sim_motor.hpp"

namespace anim::test {

class MotorRig {
 public:
  struct Rx {
    std::int64_t t_sent_ns = 0;
    transports::can::CanFrame frame;
  };

  // Motors for the config's first bus, attached to `spec`; start_q: joint-frame start positions
  // by joint name (others start at joint zero).
  MotorRig(const transports::can::RobotCanConfig& cfg, const std::string& spec,
           const std::vector<std::pair<std::string, double>>& start_q = {})
      : motors_(cfg, 0) {
    auto b = transports::can::open_bus(spec);
    EXPECT_TRUE(b) << b.message();
    if (!b) return;
    bus_ = std::move(*b);
    for (const auto& [name, q] : start_q) {
      const int j = cfg.joint_index(name);
      EXPECT_GE(j, 0) << name;
      if (j < 0) continue;
      const auto& jc = cfg.joints[static_cast<std::size_t>(j)];
      for (auto& m : motors_.motors())
        if (m.can_id() == jc.can_id) m.set_position(jc.sign * q + jc.offset);
    }
    thread_ = std::thread([this] { run(); });
  }
  ~MotorRig() { stop(); }
  MotorRig(const MotorRig&) = delete;
  MotorRig& operator=(const MotorRig&) = delete;

  // Ends the motor thread; afterwards received() and motors() may be read.
  void stop() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  const std::vector<Rx>& received() const { return rx_; }
  const transports::can::SimMotorGroup& motors() const { return motors_; }
  std::uint64_t rx_gaps() const { return bus_ ? bus_->stats().rx_gaps : 0; }

 private:
  void run() {
    std::int64_t last = transports::can::now_mono_ns();
    std::vector<transports::can::CanFrame> replies;
    while (!stop_.load()) {
      bus_->wait(std::chrono::milliseconds(1));
      const std::int64_t now = transports::can::now_mono_ns();
      motors_.step(static_cast<double>(now - last) * 1e-9);
      last = now;
      transports::can::CanFrame f, r;
      transports::can::RxMeta m;
      replies.clear();
      while (bus_->receive(f, &m)) {
        rx_.push_back({m.t_sent_mono_ns, f});
        if (motors_.handle(f, &r)) replies.push_back(r);
      }
      if (!replies.empty()) bus_->send(replies);
    }
  }

  transports::can::SimMotorGroup motors_;
  std::unique_ptr<transports::can::CanBus> bus_;
  std::vector<Rx> rx_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace anim::test
