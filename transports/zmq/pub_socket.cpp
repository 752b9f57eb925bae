#include "transports/zmq/pub_socket.hpp"

namespace anim::zmqt {

Result<std::unique_ptr<PubSocket>> PubSocket::bind(zmq::context_t& ctx, const PubParams& p) {
  if (Status st = check_bind(p.endpoint, p.security.curve(), p.security.allow_insecure_remote,
                             "[zmq] stream", nullptr);
      !st)
    return st;
  try {
    zmq::socket_t s(ctx, zmq::socket_type::pub);
    apply_server_security(s, p.security);
    s.set(zmq::sockopt::linger, 0);
    s.set(zmq::sockopt::sndhwm, p.sndhwm);
    s.bind(p.endpoint);
    std::string ep = s.get(zmq::sockopt::last_endpoint);
    return std::unique_ptr<PubSocket>(new PubSocket(std::move(s), std::move(ep)));
  } catch (const zmq::error_t& e) {
    return error(Errc::kUnavailable, "stream socket: cannot bind " + p.endpoint + ": " + e.what() +
                                         " (change [zmq] stream in the config)");
  }
}

bool PubSocket::send(std::string_view topic, std::string_view payload) noexcept {
  try {
    if (!sock_.send(zmq::buffer(topic.data(), topic.size()),
                    zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
      dropped_.fetch_add(1);
      return false;
    }
    // Once the first part is queued the second always is (ZMQ multipart is atomic).
    sock_.send(zmq::buffer(payload.data(), payload.size()), zmq::send_flags::dontwait);
    sent_.fetch_add(1);
    return true;
  } catch (const zmq::error_t&) {
    // Not EAGAIN (that returns empty): e.g. ETERM at shutdown. zmq::buffer() does not allocate.
    dropped_.fetch_add(1);
    return false;
  }
}

}  // namespace anim::zmqt
