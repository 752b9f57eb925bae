#pragma once
// Who may talk to motiond's ZeroMQ sockets (docs/protocol.md "Security").
//
// - Without keys both sockets use ZeroMQ's NULL mechanism (no authentication, no encryption),
//   which check_bind() allows only on local endpoints (ipc://, inproc://, tcp on a loopback
//   address) unless allow_insecure_remote says otherwise.
// - With a server secret key both sockets are CURVE servers: traffic is encrypted, and every
//   handshake is decided by the ZapHandler (RFC 27 ZAP on inproc://zeromq.zap.01) against an
//   allowlist of client public keys. The handler runs on its own thread; the handshakes and the
//   encryption run on libzmq's I/O thread, so the publisher thread's non-blocking send is
//   unchanged. Handshakes that fail before ZAP is asked (no CURVE, the wrong server key) are
//   seen only by the sockets themselves: the handler reads their libzmq socket monitors
//   (ZapHandler::watch) on the same thread and counts those too.
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "runtime/core/status.hpp"

namespace anim::zmqt {

// The ZAP domain both server sockets announce; the handler refuses any other.
inline constexpr const char* kZapDomain = "motiond";

// [zmq] keys of the daemon: curve_secret_key_file, curve_clients_file, allow_insecure_remote.
struct SecurityConfig {
  std::string secret_key_file;  // server secret key (motionctl keygen's .key); empty: no CURVE
  std::string clients_file;     // allowlist of client public keys (required with CURVE)
  bool allow_insecure_remote = false;
  bool curve() const { return !secret_key_file.empty(); }
};

class ZapHandler;

// What a server socket needs at bind time.
struct BindSecurity {
  std::string curve_secret_key;  // Z85; empty: NULL mechanism
  bool allow_insecure_remote = false;
  // With CURVE: the handler of the socket's context, which then also counts the socket's
  // handshakes that fail before ZAP (ZapHandler::watch). Null: not counted.
  ZapHandler* zap = nullptr;
  bool curve() const { return !curve_secret_key.empty(); }
};

// True for endpoints only this machine can reach: ipc://, inproc://, and tcp:// bound to
// 127.0.0.0/8, ::1 or "localhost". Everything else (0.0.0.0, *, an interface name, another
// address, pgm/udp/ws transports) counts as remote.
bool is_local_endpoint(const std::string& endpoint);

// The bind rule. `key` names the config key of the endpoint ("[zmq] command"). A remote
// endpoint without CURVE is refused (the message names the keys to set) unless
// allow_insecure_remote, in which case *warning (when given) gets a loud line for the log.
Status check_bind(const std::string& endpoint, bool curve, bool allow_insecure_remote,
                  const std::string& key, std::string* warning);

// Checks a SecurityConfig as the config loader can without reading files.
Status check_security_config(const SecurityConfig& s);

// The daemon's keys: its secret (and public) key and the allowlist, read and checked.
struct ServerKeys {
  std::string secret_key, public_key;  // Z85
  std::vector<std::string> clients;    // Z85 public keys
};
Result<ServerKeys> load_server_keys(const SecurityConfig& s);

// Sets CURVE server options (before bind) when s.curve(), and has s.zap watch the socket's
// handshakes under `name` ("[zmq] command"). Throws zmq::error_t as the options do.
void apply_server_security(zmq::socket_t& sock, const BindSecurity& s,
                           const std::string& name = "");

// A client's CURVE settings: the server's public key and the client's own pair.
struct ClientCurve {
  std::string server_key, public_key, secret_key;  // Z85; all empty: NULL mechanism
  bool enabled() const { return !server_key.empty(); }
};
// From motionctl's --server-key / --key files: both or neither (empty paths: NULL mechanism).
Result<ClientCurve> load_client_curve(const std::string& server_key_file,
                                      const std::string& client_key_file);
void apply_client_curve(zmq::socket_t& sock, const ClientCurve& c);

// The ZAP handler's counters since it started (status.security, docs/protocol.md).
struct ZapStats {
  uint64_t clients = 0;              // keys on the allowlist now
  uint64_t accepted = 0;             // handshakes answered 200
  uint64_t refused = 0;              // all refusals (the three below)
  uint64_t refused_unknown_key = 0;  // CURVE with a key not on the allowlist
  uint64_t refused_mechanism = 0;    // a mechanism other than CURVE (NULL, PLAIN)
  uint64_t refused_other = 0;        // another ZAP domain, malformed request or credentials
  uint64_t reloads = 0;              // allowlist replacements (SIGHUP)
  uint64_t reload_errors = 0;        // reloads refused (the old allowlist stayed)
  // What the watched sockets' monitors saw, summed over them. A handshake refused by ZAP is in
  // `refused` above and in handshake_failed_auth, never in handshake_failed.
  uint64_t handshake_succeeded = 0;         // CURVE handshakes completed (each also `accepted`)
  uint64_t handshake_failed = 0;            // failed before ZAP: the sum of the four below
  uint64_t handshake_failed_mechanism = 0;  // the client does not speak CURVE (NULL, PLAIN)
  uint64_t handshake_failed_crypto = 0;     // a box did not open: mostly a wrong server key
  uint64_t handshake_failed_protocol = 0;   // another ZMTP/CURVE protocol error
  uint64_t handshake_failed_other = 0;      // closed or timed out during the handshake
  uint64_t handshake_failed_auth = 0;       // ZAP said no: `refused`, as the sockets saw it
};

// What an allowlist reload changed.
struct AllowlistChange {
  size_t clients = 0, added = 0, removed = 0;
};

// RFC 27 ZAP handler: a REP socket on inproc://zeromq.zap.01 of one context, answering 200 for
// CURVE clients whose public key is on the allowlist and 400 for everything else. It must be
// started before the CURVE sockets bind and outlive them: libzmq lets every client through when
// no handler is bound (ZMQ_ZAP_ENFORCE_DOMAIN is a draft option Debian's libzmq lacks).
// The allowlist can be replaced while it runs (SIGHUP): the new set is built on the caller's
// thread and swapped in under the handler's lock, which the handler thread holds only to copy
// the set's pointer at each request; connections already admitted stay (ZAP runs once per
// handshake), new handshakes see the new set.
class ZapHandler {
 public:
  static Result<std::unique_ptr<ZapHandler>> start(zmq::context_t& ctx,
                                                   const std::vector<std::string>& clients_z85,
                                                   std::string domain = kZapDomain);
  ~ZapHandler();
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;

  uint64_t accepted() const { return accepted_.load(); }
  // All refusals: the sum of the per-cause counters (kept by cause only, so the sum holds).
  uint64_t refused() const {
    return refused_unknown_key_.load() + refused_mechanism_.load() + refused_other_.load();
  }
  size_t clients() const { return allowed()->size(); }
  ZapStats stats() const;  // any thread

  // Any thread: replaces the allowlist with these Z85 public keys. Invalid keys or an empty
  // list: an error, and the old allowlist stays.
  Result<AllowlistChange> replace_clients(const std::vector<std::string>& clients_z85);
  // Any thread: reads an allowlist file (load_allowlist_file) and replaces the allowlist with
  // it. A file that cannot be read or parsed: an error naming it, and the old allowlist stays.
  Result<AllowlistChange> reload_clients_file(const std::string& path);
  // Refusals since the last call as one log line ("" when none): a client retrying a refused
  // handshake reconnects every 100 ms, so the daemon logs a summary, not every attempt.
  // Handshakes that failed before ZAP, included in the same report.
  std::string take_refusal_report();

  // Has this handler count the handshakes of `sock`, a CURVE server socket of the same context,
  // through a libzmq socket monitor read on the handler's thread (ZapStats handshake_*). Call
  // on the socket's thread, before bind; `name` names the socket in the refusal report. The
  // handler must outlive the socket, as for ZAP, and more strictly: libzmq sends monitor events
  // blocking, so with the reader gone the I/O thread would hang at the socket's next handshake.
  // Throws zmq::error_t.
  void watch(zmq::socket_t& sock, std::string name);

 private:
  using Key = std::array<uint8_t, 32>;
  using KeySet = std::set<Key>;
  // The reading end (a PAIR) of one watched socket's monitor.
  struct Monitor {
    zmq::socket_t reader;
    std::string name;
  };
  ZapHandler(zmq::context_t& ctx, zmq::socket_t s, std::shared_ptr<const KeySet> allowed,
             std::string domain)
      : ctx_(ctx), sock_(std::move(s)), allowed_(std::move(allowed)), domain_(std::move(domain)) {}
  void run();
  void handle(std::vector<zmq::message_t>& req);
  // Reads what the monitor has queued; false once the watched socket has closed.
  bool drain(Monitor& m);
  std::shared_ptr<const KeySet> allowed() const {
    std::lock_guard<std::mutex> l(allowed_mu_);
    return allowed_;
  }

  zmq::context_t& ctx_;
  zmq::socket_t sock_;  // used by the handler thread only once started
  mutable std::mutex allowed_mu_;
  std::shared_ptr<const KeySet> allowed_;  // replaced whole, never modified
  const std::string domain_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> accepted_{0};
  std::atomic<uint64_t> refused_unknown_key_{0}, refused_mechanism_{0}, refused_other_{0};
  std::atomic<uint64_t> reloads_{0}, reload_errors_{0};
  std::atomic<uint64_t> succeeded_{0}, failed_mechanism_{0}, failed_crypto_{0}, failed_protocol_{0},
      failed_other_{0}, failed_auth_{0};
  std::mutex watch_mu_;
  std::vector<Monitor> pending_;   // watched, not yet taken over by the handler thread
  uint64_t watched_ = 0;           // names the monitors' inproc endpoints
  std::vector<Monitor> monitors_;  // handler thread only (then the destructor, after the join)
  std::mutex report_mu_;
  uint64_t reported_ = 0;
  std::array<uint64_t, 4> reported_failed_{};  // mechanism, crypto, protocol, other
  std::string last_refused_;                   // "client key K from ADDRESS (reason)"
  std::string last_failed_;                    // "REASON on NAME ENDPOINT"
  std::thread thread_;
};

}  // namespace anim::zmqt
