#pragma once
// The pose stream as a transports::Sink: each OutputFrame goes out on the PUB socket as
// [pose_topic, msgpack map] (docs/protocol.md "pose"). The runtime also uses the extra,
// ZeroMQ-only channels: model frames ("frame"), periodic "meta" and "status" messages.
// send()/send_* are called from the publisher thread only; stats() from any thread.
#include <memory>
#include <string>

#include "transports/msgpack/frame_codec.hpp"
#include "transports/sink.hpp"
#include "transports/zmq/pub_socket.hpp"

namespace anim::zmqt {

struct PoseTopics {
  std::string pose = "pose";
  std::string frame = "frame";
  std::string meta = "meta";
  std::string status = "status";
};

class ZmqPoseSink final : public transports::Sink {
 public:
  ZmqPoseSink(zmq::context_t& ctx, PubParams p, PoseTopics topics);
  std::string_view name() const override { return name_; }
  Status open() override;
  transports::SendResult send(const transports::OutputFrame& f) noexcept override;
  transports::SinkStats stats() const override;
  void close() noexcept override;

  // Model-time position [frames] of the next send(); OutputFrame has no such field and the
  // "pose" message carries it (same thread as send()).
  void set_model_time(double frames) noexcept { frame_hint_ = frames; }
  // Extra channels (same socket, same thread as send()).
  bool send_model_frame(const mpk::ModelFrameView& f) noexcept;
  bool send_raw(const std::string& topic, std::string_view payload) noexcept;
  const PoseTopics& topics() const { return topics_; }
  std::string endpoint() const { return sock_ ? sock_->endpoint() : std::string(); }

 private:
  zmq::context_t& ctx_;
  PubParams p_;
  PoseTopics topics_;
  std::string name_;
  std::unique_ptr<PubSocket> sock_;
  mpk::FrameEncoder enc_;
  transports::SinkCounters counters_;
  double frame_hint_ = 0.0;
};

}  // namespace anim::zmqt
