#pragma once
// The motor bring-up of every robot pipeline (motiond's robot path, the candump replay and the
// pose replay), written once:
//   1. wait until every joint that has a motor has reported its position,
//   2. start the safety layer's limiter there (joints without a motor: at the first target), so
//      that enabling never commands a step from wherever the robot stands to the first pose,
//   3. request enable (unless the caller knows it must not),
//   4. then SafetyLayer::update() once per frame, in the caller's own loop.
// Where the positions come from is a MotorFeedback: the CAN sink's reply table
// (CanSinkFeedback) or a replay's own probe of raw buses. BringUp::try_start() neither
// allocates nor blocks, so the daemon's publisher thread calls it frame by frame until it
// starts; the replays, which may block before their first frame, call wait_for_feedback() first.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::safety {
class SafetyLayer;
class EStopInput;
class EnableOutput;
}  // namespace anim::safety
namespace anim::transports::can {
class CanSink;
}  // namespace anim::transports::can

namespace anim::robot {

// Measured motor positions, indexed in the safety layer's joint order.
class MotorFeedback {
 public:
  virtual ~MotorFeedback() = default;
  virtual std::size_t size() const noexcept = 0;
  // Joint j has a motor that must report before the start. Joints without one are never
  // commanded and start at the first target.
  virtual bool has_motor(std::size_t j) const noexcept = 0;
  // The motor's last reported position (joint frame); false while it has not replied.
  virtual bool position(std::size_t j, double* q) const noexcept = 0;
};

// Motors that have not replied: how many, and the first of them (-1 if none).
struct Missing {
  int count = 0;
  int first = -1;
};
Missing missing_feedback(const MotorFeedback& fb) noexcept;

// The CAN sink's reply table: joint j's motor is CAN config joint cfg_index[j] (-1: none). A
// null sink has no motors (no CAN path). Reads the sink's atomics: any thread.
class CanSinkFeedback final : public MotorFeedback {
 public:
  CanSinkFeedback() = default;
  CanSinkFeedback(const transports::can::CanSink* sink, std::vector<int> cfg_index);
  std::size_t size() const noexcept override { return cfg_index_.size(); }
  bool has_motor(std::size_t j) const noexcept override;
  bool position(std::size_t j, double* q) const noexcept override;

 private:
  const transports::can::CanSink* sink_ = nullptr;
  std::vector<int> cfg_index_;
};

class BringUp {
 public:
  enum class Phase { kWaiting, kStarted, kTimedOut };
  // Non-RT: sizes the start buffer for `joints` joints (the safety layer's size). wait_ns: how
  // long try_start() may find a motor silent, from the first frame it did, before the phase
  // becomes kTimedOut for the run; < 0 = no limit.
  void configure(std::size_t joints, std::int64_t wait_ns);
  // Steps 1-3, once per frame while kWaiting, with that frame's targets (safety order;
  // nullptr = no usable frame: nothing happens). When every motor has replied, the start
  // positions (measured for motors, the targets for the rest) go to SafetyLayer::set_positions,
  // enable is requested if `enable`, and the phase becomes kStarted. A set_positions that fails
  // leaves kWaiting (the next frame tries again) and is stored in *err when given. Allocates
  // nothing unless *err is written.
  Phase try_start(safety::SafetyLayer& layer, const MotorFeedback& fb, const double* targets,
                  std::int64_t now_ns, bool enable, Status* err = nullptr) noexcept;
  Phase phase() const noexcept { return phase_; }
  bool started() const noexcept { return phase_ == Phase::kStarted; }
  Missing missing() const noexcept { return missing_; }  // as of the last try_start()
  std::size_t from_feedback() const noexcept { return from_feedback_; }  // measured starts

 private:
  std::vector<double> start_;  // preallocated: filled on the RT path
  std::int64_t wait_ns_ = -1;
  std::int64_t wait_start_ns_ = -1;  // first frame that found a motor silent (-1 = none yet)
  Phase phase_ = Phase::kWaiting;
  Missing missing_;
  std::size_t from_feedback_ = 0;
};

// Step 1 for a caller that may block (the replays, before their first frame): runs poll() (reads
// replies, sends probes; may block briefly) and checks `fb` until every motor has replied
// (true), or timeout_ms passed or *stop was set (false). sleep_us between rounds.
bool wait_for_feedback(const MotorFeedback& fb, const std::function<void()>& poll, int timeout_ms,
                       int sleep_us, const std::atomic<bool>* stop);

// The replays' e-stop, before anything is sent, as the daemon does: `estop` and `enable` (tests,
// hardware-less runs) are opened and attached when given, else the layer's [safety.gpio] is
// opened when enabled, and a GPIO that cannot be opened refuses the replay. Messages start with
// `who` ("replay"); `where` (" in FILE", or empty) names the config after "enabled".
Status attach_estop(safety::SafetyLayer& layer, safety::EStopInput* estop,
                    safety::EnableOutput* enable, const std::string& who, const std::string& where);

}  // namespace anim::robot
