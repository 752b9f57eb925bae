#include "transports/zmq/pose_sink.hpp"

namespace anim::zmqt {

ZmqPoseSink::ZmqPoseSink(zmq::context_t& ctx, PubParams p, PoseTopics topics)
    : ctx_(ctx), p_(std::move(p)), topics_(std::move(topics)), name_("zmq:" + p_.endpoint) {}

Status ZmqPoseSink::open() {
  auto s = PubSocket::bind(ctx_, p_);
  if (!s) return s.status();
  sock_ = std::move(*s);
  name_ = "zmq:" + sock_->endpoint();
  return Status::ok();
}

transports::SendResult ZmqPoseSink::send(const transports::OutputFrame& f) noexcept {
  if (!sock_) return transports::SendResult::kClosed;
  mpk::PoseView v;
  v.seq = f.seq;
  v.t_mono_ns = f.t_mono_ns;
  v.t_wall_ns = f.t_wall_ns;
  v.segment_id = f.segment_id;
  v.text = f.segment_text;
  v.holding = f.has_flag(transports::kFlagHold);
  v.root_pos = f.root_position.data();
  v.root_quat = f.root_orientation_xyzw.data();
  v.joints = f.human_joints.data();
  v.joint_count = f.human_joint_count();
  v.frame = frame_hint_;
  const std::string_view payload = enc_.pose(v);
  if (!sock_->send(topics_.pose, payload)) return counters_.count(transports::SendResult::kDropped);
  counters_.messages_sent.fetch_add(1, std::memory_order_relaxed);
  counters_.bytes_sent.fetch_add(payload.size(), std::memory_order_relaxed);
  return counters_.count(transports::SendResult::kSent);
}

bool ZmqPoseSink::send_model_frame(const mpk::ModelFrameView& f) noexcept {
  if (!sock_) return false;
  const std::string_view payload = enc_.model_frame(f);
  const bool ok = sock_->send(topics_.frame, payload);
  if (ok) {
    counters_.messages_sent.fetch_add(1, std::memory_order_relaxed);
    counters_.bytes_sent.fetch_add(payload.size(), std::memory_order_relaxed);
  }
  return ok;
}

bool ZmqPoseSink::send_raw(const std::string& topic, std::string_view payload) noexcept {
  if (!sock_) return false;
  const bool ok = sock_->send(topic, payload);
  if (ok) counters_.messages_sent.fetch_add(1, std::memory_order_relaxed);
  return ok;
}

transports::SinkStats ZmqPoseSink::stats() const {
  auto s = counters_.snapshot();
  s.detail = sock_ ? "bound " + sock_->endpoint() : "closed";
  return s;
}

void ZmqPoseSink::close() noexcept { sock_.reset(); }

}  // namespace anim::zmqt
