// CURVE on the command and stream sockets: key files (parsing, the 0600 rule, keygen round
// trip), the bind rule for non-local endpoints, and the ZAP allowlist end to end over tcp.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>
#include <zmq_addon.hpp>

#include "transports/zmq/command_server.hpp"
#include "transports/zmq/curve_keys.hpp"
#include "transports/zmq/pub_socket.hpp"
#include "transports/zmq/security.hpp"

using namespace anim;
using namespace anim::zmqt;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path dir;
  TempDir() {
    dir = fs::temp_directory_path() /
          ("anim-curve-" + std::to_string(getpid()) + "-" + std::to_string(counter()++));
    fs::create_directories(dir);
  }
  ~TempDir() { fs::remove_all(dir); }
  static int& counter() {
    static int c = 0;
    return c;
  }
  std::string write(const std::string& name, const std::string& text, mode_t mode) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << text;
    chmod(p.c_str(), mode);
    return p;
  }
};

CurveKeyPair pair() {
  auto kp = generate_keypair();
  EXPECT_TRUE(kp) << kp.message();
  return *kp;
}

std::string line(const char* name, const std::string& key) {
  return std::string(name) + " = \"" + key + "\"\n";
}

}  // namespace

TEST(CurveKeys, GeneratedPairsAreZ85AndDerivable) {
  const CurveKeyPair a = pair(), b = pair();
  EXPECT_TRUE(is_z85_key(a.public_key));
  EXPECT_TRUE(is_z85_key(a.secret_key));
  EXPECT_NE(a.secret_key, b.secret_key);
  auto pub = public_key_of(a.secret_key);
  ASSERT_TRUE(pub) << pub.message();
  EXPECT_EQ(*pub, a.public_key);
  EXPECT_FALSE(is_z85_key(a.public_key.substr(1)));
  EXPECT_FALSE(is_z85_key(std::string(40, '"')));
  // Five Z85 digits of 84 spell more than 2^32: not the encoding of any 4 bytes.
  EXPECT_FALSE(is_z85_key(std::string(40, '#')));
}

TEST(CurveKeys, ParsesWhatKeygenWrites) {
  const CurveKeyPair kp = pair();
  auto s = parse_secret_key_text(secret_key_text(kp), "a.key");
  ASSERT_TRUE(s) << s.message();
  EXPECT_EQ(s->secret_key, kp.secret_key);
  EXPECT_EQ(s->public_key, kp.public_key);
  auto p = parse_public_key_text(public_key_text(kp.public_key), "a.pub");
  ASSERT_TRUE(p) << p.message();
  EXPECT_EQ(*p, kp.public_key);
  // A secret file without its public line still gives the public key.
  auto only = parse_secret_key_text(line("secret-key", kp.secret_key), "b.key");
  ASSERT_TRUE(only) << only.message();
  EXPECT_EQ(only->public_key, kp.public_key);
  // Comments, blank lines, CRLF, spaces and a trailing comment are fine.
  auto loose = parse_public_key_text(
      "# c\r\n\r\n  public-key   =  \"" + kp.public_key + "\"   # laptop\r\n", "c.pub");
  ASSERT_TRUE(loose) << loose.message();
  EXPECT_EQ(*loose, kp.public_key);
}

TEST(CurveKeys, AllowlistCollectsPublicKeys) {
  const CurveKeyPair a = pair(), b = pair();
  // `cat a.pub b.pub a.pub > clients.allow` is a valid allowlist (duplicates kept once).
  const std::string text =
      public_key_text(a.public_key) + public_key_text(b.public_key) + public_key_text(a.public_key);
  auto l = parse_allowlist_text(text, "clients.allow");
  ASSERT_TRUE(l) << l.message();
  ASSERT_EQ(l->size(), 2u);
  EXPECT_EQ((*l)[0], a.public_key);
  EXPECT_EQ((*l)[1], b.public_key);
}

TEST(CurveKeys, BadTextGivesClearErrorsWithoutEchoingKeys) {
  const CurveKeyPair kp = pair();
  struct Case {
    std::string text;
    std::string expect;  // part of the message
  };
  const std::vector<Case> secret_cases = {
      {"", "no secret-key line"},
      {line("public-key", kp.public_key), "no secret-key line"},
      {"secret-key \"" + kp.secret_key + "\"\n", "expected '='"},
      {"secret-key = " + kp.secret_key + "\n", "double quotes"},
      {"secret-key = \"" + kp.secret_key + "\n", "no closing double quote"},
      {"secret-key = \"" + kp.secret_key + "\" x\n", "unexpected text after the key"},
      {"secret-key = \"" + kp.secret_key.substr(0, 39) + "\"\n", "this one has 39"},
      {"secret-key = \"" + std::string(40, '~') + "\"\n", "not a Z85-encoded key"},
      {kp.secret_key + "\n", "expected a comment"},
      {line("secret-key", kp.secret_key) + line("secret-key", kp.secret_key), "a second"},
      {line("secret-key", kp.secret_key) + line("public-key", pair().public_key),
       "does not belong"},
      {std::string(kMaxKeyFileBytes + 1, '#'), "larger than"},
  };
  for (const auto& c : secret_cases) {
    auto r = parse_secret_key_text(c.text, "s.key");
    ASSERT_FALSE(r) << c.text;
    EXPECT_EQ(r.message().rfind("s.key", 0), 0u) << r.message();
    EXPECT_NE(r.message().find(c.expect), std::string::npos) << r.message();
    EXPECT_EQ(r.message().find(kp.secret_key.substr(0, 39)), std::string::npos) << r.message();
  }
  auto line_no = parse_secret_key_text("# ok\n\nsecret-key = \"short\"\n", "s.key");
  ASSERT_FALSE(line_no);
  EXPECT_EQ(line_no.message().rfind("s.key:3:", 0), 0u) << line_no.message();

  auto pub_with_secret = parse_public_key_text(secret_key_text(kp), "p.pub");
  ASSERT_FALSE(pub_with_secret);
  EXPECT_NE(pub_with_secret.message().find("secret-key line in a public key file"),
            std::string::npos);
  EXPECT_FALSE(parse_public_key_text("# nothing\n", "p.pub"));
  auto allow_secret = parse_allowlist_text(secret_key_text(kp), "a.allow");
  ASSERT_FALSE(allow_secret);
  EXPECT_NE(allow_secret.message().find("secret-key line in the client allowlist"),
            std::string::npos);
  auto empty = parse_allowlist_text("# nobody yet\n", "a.allow");
  ASSERT_FALSE(empty);
  EXPECT_NE(empty.message().find("would refuse every client"), std::string::npos);
}

TEST(CurveKeys, SecretFileMustBe0600OrStricter) {
  TempDir t;
  const CurveKeyPair kp = pair();
  for (mode_t ok : {0600, 0400}) {
    const std::string p = t.write("ok.key", secret_key_text(kp), ok);
    auto r = load_secret_key_file(p);
    ASSERT_TRUE(r) << std::oct << ok << ": " << r.message();
    EXPECT_EQ(r->secret_key, kp.secret_key);
    fs::remove(p);
  }
  for (mode_t bad : {0644, 0640, 0604, 0660}) {
    const std::string p = t.write("bad.key", secret_key_text(kp), bad);
    auto r = load_secret_key_file(p);
    ASSERT_FALSE(r) << std::oct << bad;
    EXPECT_NE(r.message().find(p), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("chmod 600 " + p), std::string::npos) << r.message();
    fs::remove(p);
  }
  // Public keys and allowlists are not secret: any mode.
  const std::string pub = t.write("a.pub", public_key_text(kp.public_key), 0644);
  EXPECT_TRUE(load_public_key_file(pub));
  EXPECT_TRUE(load_allowlist_file(pub));
  auto missing = load_secret_key_file((t.dir / "none.key").string());
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.message().find("cannot open"), std::string::npos);
  auto dir = load_allowlist_file(t.dir.string());
  ASSERT_FALSE(dir);
  EXPECT_NE(dir.message().find("not a regular file"), std::string::npos);
}

TEST(CurveKeys, KeygenFilesRoundTrip) {
  TempDir t;
  const std::string base = (t.dir / "server").string();
  const CurveKeyPair kp = pair();
  const mode_t old_umask = umask(0);  // the secret must be 0600 whatever the umask
  Status st = write_keypair_files(base, kp, false);
  umask(old_umask);
  ASSERT_TRUE(st) << st.message();
  struct stat s {};
  ASSERT_EQ(stat((base + ".key").c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0600u);
  ASSERT_EQ(stat((base + ".pub").c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0644u);
  auto sec = load_secret_key_file(base + ".key");
  ASSERT_TRUE(sec) << sec.message();
  EXPECT_EQ(sec->secret_key, kp.secret_key);
  EXPECT_EQ(sec->public_key, kp.public_key);
  auto pub = load_public_key_file(base + ".pub");
  ASSERT_TRUE(pub) << pub.message();
  EXPECT_EQ(*pub, kp.public_key);
  // No silent replacement; --force replaces both and narrows a widened secret back to 0600.
  const CurveKeyPair kp2 = pair();
  Status again = write_keypair_files(base, kp2, false);
  ASSERT_FALSE(again);
  EXPECT_NE(again.message().find("--force"), std::string::npos);
  EXPECT_EQ(load_secret_key_file(base + ".key")->secret_key, kp.secret_key);
  chmod((base + ".key").c_str(), 0644);
  ASSERT_TRUE(write_keypair_files(base, kp2, true));
  ASSERT_EQ(stat((base + ".key").c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0600u);
  EXPECT_EQ(load_secret_key_file(base + ".key")->secret_key, kp2.secret_key);
  EXPECT_EQ(*load_public_key_file(base + ".pub"), kp2.public_key);
}

TEST(BindRule, LocalEndpointsNeedNoKeys) {
  for (const char* ep :
       {"tcp://127.0.0.1:5560", "tcp://127.1.2.3:5560", "tcp://[::1]:5560", "tcp://localhost:5560",
        "tcp://127.0.0.1:*", "ipc:///tmp/x", "inproc://x"}) {
    EXPECT_TRUE(is_local_endpoint(ep)) << ep;
    std::string w;
    EXPECT_TRUE(check_bind(ep, false, false, "[zmq] command", &w)) << ep;
    EXPECT_TRUE(w.empty()) << ep;
  }
}

TEST(BindRule, RemoteWithoutCurveIsRefusedNamingTheKeys) {
  for (const char* ep : {"tcp://0.0.0.0:5560", "tcp://*:5560", "tcp://192.168.1.20:5560",
                         "tcp://eth0:5560", "tcp://[::]:5560", "tcp://128.0.0.1:5560",
                         "tcp://localhost.example.com:1", "udp://127.0.0.1:5", "ws://x:1"}) {
    EXPECT_FALSE(is_local_endpoint(ep)) << ep;
    Status st = check_bind(ep, false, false, "[zmq] stream", nullptr);
    ASSERT_FALSE(st) << ep;
    for (const char* k : {"[zmq] stream", "curve_secret_key_file", "curve_clients_file",
                          "allow_insecure_remote = true", "motionctl keygen"})
      EXPECT_NE(st.message().find(k), std::string::npos) << k << " in " << st.message();
    EXPECT_NE(st.message().find(ep), std::string::npos);
    // CURVE on: allowed, no warning. allow_insecure_remote: allowed with a loud warning.
    std::string w;
    EXPECT_TRUE(check_bind(ep, true, false, "[zmq] stream", &w));
    EXPECT_TRUE(w.empty());
    EXPECT_TRUE(check_bind(ep, false, true, "[zmq] stream", &w));
    EXPECT_NE(w.find("ZMQ OPEN TO THE NETWORK"), std::string::npos) << w;
  }
  // The sockets themselves enforce it, whoever binds them.
  zmq::context_t ctx(1);
  CommandServerParams cp;
  cp.endpoint = "tcp://0.0.0.0:*";
  auto srv = CommandServer::bind(ctx, cp);
  ASSERT_FALSE(srv);
  EXPECT_NE(srv.message().find("allow_insecure_remote"), std::string::npos) << srv.message();
  PubParams pp;
  pp.endpoint = "tcp://0.0.0.0:*";
  auto pub = PubSocket::bind(ctx, pp);
  ASSERT_FALSE(pub);
  EXPECT_NE(pub.message().find("[zmq] stream"), std::string::npos) << pub.message();
  cp.security.allow_insecure_remote = true;
  EXPECT_TRUE(CommandServer::bind(ctx, cp));
}

TEST(SecurityConfig, BothFilesOrNeither) {
  SecurityConfig s;
  EXPECT_TRUE(check_security_config(s));
  s.secret_key_file = "server.key";
  Status st = check_security_config(s);
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("curve_clients_file"), std::string::npos);
  s = {};
  s.clients_file = "clients.allow";
  EXPECT_FALSE(check_security_config(s));
}

// The whole path over tcp: ZAP handler, CURVE ROUTER and PUB, and clients with and without the
// right keys. A refused client must get nothing and reach nothing.
class CurveEndToEnd : public ::testing::Test {
 protected:
  void SetUp() override {
    server_ = pair();
    good_ = pair();
    stranger_ = pair();
    auto zap = ZapHandler::start(ctx_, {good_.public_key});
    ASSERT_TRUE(zap) << zap.message();
    zap_ = std::move(*zap);
    CommandServerParams cp;
    cp.endpoint = "tcp://127.0.0.1:*";
    cp.security.curve_secret_key = server_.secret_key;
    cp.security.zap = zap_.get();  // as motiond: the handler also watches the handshakes
    auto srv = CommandServer::bind(ctx_, cp);
    ASSERT_TRUE(srv) << srv.message();
    srv_ = std::move(*srv);
    PubParams pp;
    pp.endpoint = "tcp://127.0.0.1:*";
    pp.security.curve_secret_key = server_.secret_key;
    pp.security.zap = zap_.get();
    auto pub = PubSocket::bind(ctx_, pp);
    ASSERT_TRUE(pub) << pub.message();
    pub_ = std::move(*pub);
    thread_ = std::thread([this] {
      while (!stop_) {
        srv_->poll_once(
            10,
            [this](std::string_view r) {
              handled_.fetch_add(1);
              return "echo:" + std::string(r);
            },
            [](const std::string& w) { return "framing:" + w; });
        pub_->send("pose", "p");  // the test's "publisher thread"
      }
    });
  }
  void TearDown() override {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  // The monitors are read on the handler's thread, a moment after the handshake: waits up to
  // 3 s for `done` to hold of the handler's counters, and returns them.
  template <class Pred>
  ZapStats wait_stats(Pred done) {
    ZapStats z = zap_->stats();
    for (int i = 0; i < 300 && !done(z); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      z = zap_->stats();
    }
    return z;
  }
  ClientCurve client(const CurveKeyPair& kp, const std::string& server_pub) const {
    return {server_pub, kp.public_key, kp.secret_key};
  }
  // Poses received within timeout_ms by a subscriber with `c`.
  int poses(const ClientCurve& c, int timeout_ms) {
    zmq::socket_t sub(ctx_, zmq::socket_type::sub);
    apply_client_curve(sub, c);
    sub.set(zmq::sockopt::linger, 0);
    sub.set(zmq::sockopt::rcvtimeo, 50);
    sub.set(zmq::sockopt::subscribe, "pose");
    sub.connect(pub_->endpoint());
    int n = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < until && n < 5) {
      std::vector<zmq::message_t> parts;
      if (zmq::recv_multipart(sub, std::back_inserter(parts))) ++n;
    }
    return n;
  }

  zmq::context_t ctx_{1};
  std::unique_ptr<ZapHandler> zap_;  // before the sockets: outlives them
  std::unique_ptr<CommandServer> srv_;
  std::unique_ptr<PubSocket> pub_;
  CurveKeyPair server_, good_, stranger_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<int> handled_{0};
};

TEST_F(CurveEndToEnd, AllowlistedClientGetsRepliesAndPoses) {
  auto r = request(ctx_, srv_->endpoint(), "hello", 3000, client(good_, server_.public_key));
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(*r, "echo:hello");
  EXPECT_EQ(poses(client(good_, server_.public_key), 3000), 5);
  EXPECT_GE(zap_->accepted(), 2u);
  EXPECT_EQ(zap_->refused(), 0u);
  // Both sockets' monitors saw the handshakes succeed, and nothing fail.
  const ZapStats z = wait_stats([](const ZapStats& s) { return s.handshake_succeeded >= 2; });
  EXPECT_GE(z.handshake_succeeded, 2u);
  EXPECT_EQ(z.handshake_failed, 0u);
  EXPECT_EQ(z.handshake_failed_auth, 0u);
  EXPECT_EQ(zap_->take_refusal_report(), "");
}

// Clients that fail before ZAP is asked, on both sockets: each cause raises its own counter,
// the ZAP counters stay as they were, nothing is answered or delivered.
TEST_F(CurveEndToEnd, HandshakesFailingBeforeZapAreCountedByCause) {
  const ClientCurve none{};
  const ClientCurve wrong_server = client(good_, pair().public_key);
  // The command socket first, then the stream: the sums grow at each, so both are watched.
  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "inject", 700, none));
  ZapStats z = wait_stats([](const ZapStats& s) { return s.handshake_failed_mechanism >= 1; });
  EXPECT_GE(z.handshake_failed_mechanism, 1u);
  EXPECT_EQ(z.handshake_failed_crypto, 0u);
  const uint64_t mechanism_command = z.handshake_failed_mechanism;
  EXPECT_EQ(poses(none, 700), 0);
  z = wait_stats(
      [&](const ZapStats& s) { return s.handshake_failed_mechanism > mechanism_command; });
  EXPECT_GT(z.handshake_failed_mechanism, mechanism_command) << "stream socket not watched";

  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "inject", 700, wrong_server));
  z = wait_stats([](const ZapStats& s) { return s.handshake_failed_crypto >= 1; });
  EXPECT_GE(z.handshake_failed_crypto, 1u);
  const uint64_t crypto_command = z.handshake_failed_crypto;
  EXPECT_EQ(poses(wrong_server, 700), 0);
  z = wait_stats([&](const ZapStats& s) { return s.handshake_failed_crypto > crypto_command; });
  EXPECT_GT(z.handshake_failed_crypto, crypto_command) << "stream socket not watched";

  EXPECT_EQ(handled_.load(), 0) << "a refused client's request reached the handler";
  EXPECT_EQ(z.handshake_failed, z.handshake_failed_mechanism + z.handshake_failed_crypto +
                                    z.handshake_failed_protocol + z.handshake_failed_other);
  // ZAP was never asked: no refusal, no admission, no handshake completed.
  EXPECT_EQ(z.refused, 0u);
  EXPECT_EQ(z.accepted, 0u);
  EXPECT_EQ(z.handshake_failed_auth, 0u);
  EXPECT_EQ(z.handshake_succeeded, 0u);
  const std::string report = zap_->take_refusal_report();
  EXPECT_EQ(report.find("refused"), std::string::npos) << report;
  EXPECT_NE(report.find("failed before the allowlist check"), std::string::npos) << report;
  EXPECT_NE(report.find(" without CURVE, "), std::string::npos) << report;
  EXPECT_NE(report.find(" undecryptable (wrong server key?)"), std::string::npos) << report;
  EXPECT_NE(report.find("on [zmq] stream tcp://127.0.0.1:"), std::string::npos) << report;
  EXPECT_EQ(zap_->take_refusal_report(), "");
}

// A key ZAP refuses: counted by ZAP (refused_unknown_key) and by the socket as an AUTH failure,
// which stays out of both sums.
TEST_F(CurveEndToEnd, ZapRefusalsAreNotCountedAsFailedHandshakes) {
  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "x", 700, client(stranger_, server_.public_key)));
  const ZapStats z = wait_stats([](const ZapStats& s) {
    return s.refused_unknown_key >= 1 && s.handshake_failed_auth == s.refused;
  });
  EXPECT_GE(z.refused_unknown_key, 1u);
  EXPECT_EQ(z.refused, z.refused_unknown_key + z.refused_mechanism + z.refused_other);
  EXPECT_EQ(z.handshake_failed_auth, z.refused);
  EXPECT_EQ(z.handshake_failed_mechanism, 0u);
  EXPECT_EQ(z.handshake_failed_crypto, 0u);
  EXPECT_EQ(z.handshake_failed_protocol, 0u);
  EXPECT_EQ(z.handshake_succeeded, 0u);
}

TEST_F(CurveEndToEnd, ClientsWithoutTheRightKeysGetNothing) {
  // No CURVE at all, a key not on the allowlist, and the allowlisted key with a wrong server
  // key: no reply, the handler never runs, no pose arrives.
  const ClientCurve none{};
  const ClientCurve stranger = client(stranger_, server_.public_key);
  const ClientCurve wrong_server = client(good_, pair().public_key);
  for (const ClientCurve* c : {&none, &stranger, &wrong_server}) {
    auto r = request(ctx_, srv_->endpoint(), "inject", 700, *c);
    EXPECT_FALSE(r) << "got a reply: " << *r;
    EXPECT_EQ(poses(*c, 700), 0);
  }
  EXPECT_EQ(handled_.load(), 0) << "a refused client's request reached the handler";
  // Only the stranger gets as far as ZAP (the others fail the CURVE handshake itself).
  EXPECT_GE(zap_->refused(), 2u);
  EXPECT_EQ(zap_->accepted(), 0u);
  const std::string report = zap_->take_refusal_report();
  EXPECT_NE(report.find(stranger_.public_key + " is not on the allowlist"), std::string::npos)
      << report;
  EXPECT_NE(report.find("from 127.0.0.1"), std::string::npos) << report;
  EXPECT_EQ(zap_->take_refusal_report(), "");
  // And the right client still works afterwards.
  auto ok = request(ctx_, srv_->endpoint(), "after", 3000, client(good_, server_.public_key));
  ASSERT_TRUE(ok) << ok.message();
  EXPECT_EQ(handled_.load(), 1);
}

// SIGHUP's allowlist reload, on the handler: a key added is admitted from the next handshake
// on, a key removed is refused, and a file that cannot be read or parsed keeps the old set.
TEST_F(CurveEndToEnd, ReloadedAllowlistAppliesToNewHandshakes) {
  TempDir t;
  const ClientCurve good = client(good_, server_.public_key);
  const ClientCurve stranger = client(stranger_, server_.public_key);
  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "before", 700, stranger));
  // (At least one: a refused client reconnects and retries every 100 ms.)
  const uint64_t refused_before = zap_->stats().refused_unknown_key;
  EXPECT_GE(refused_before, 1u);

  const std::string allow =
      t.write("clients.allow",
              public_key_text(good_.public_key) + public_key_text(stranger_.public_key), 0644);
  auto added = zap_->reload_clients_file(allow);
  ASSERT_TRUE(added) << added.message();
  EXPECT_EQ(added->clients, 2u);
  EXPECT_EQ(added->added, 1u);
  EXPECT_EQ(added->removed, 0u);
  auto r = request(ctx_, srv_->endpoint(), "after", 3000, stranger);
  ASSERT_TRUE(r) << r.message();
  EXPECT_EQ(*r, "echo:after");

  // The good key removed: refused from its next connection on; the stranger stays admitted.
  t.write("clients.allow", public_key_text(stranger_.public_key), 0644);
  auto removed = zap_->reload_clients_file(allow);
  ASSERT_TRUE(removed) << removed.message();
  EXPECT_EQ(removed->clients, 1u);
  EXPECT_EQ(removed->removed, 1u);
  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "revoked", 700, good));
  EXPECT_GT(zap_->stats().refused_unknown_key, refused_before);
  EXPECT_TRUE(request(ctx_, srv_->endpoint(), "still", 3000, stranger));

  // Malformed, empty, missing: each an error naming the problem; the set in force stays.
  for (const char* text : {"public-key = \"not a key\"\n", "# nobody\n"}) {
    t.write("clients.allow", text, 0644);
    auto bad = zap_->reload_clients_file(allow);
    ASSERT_FALSE(bad) << text;
    EXPECT_NE(bad.message().find(allow), std::string::npos) << bad.message();
  }
  EXPECT_FALSE(zap_->reload_clients_file((t.dir / "missing.allow").string()));
  EXPECT_FALSE(zap_->replace_clients({}));
  EXPECT_EQ(zap_->clients(), 1u);
  EXPECT_TRUE(request(ctx_, srv_->endpoint(), "kept", 3000, stranger));
  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "still revoked", 700, good));

  const ZapStats z = zap_->stats();
  EXPECT_EQ(z.clients, 1u);
  EXPECT_EQ(z.reloads, 2u);
  EXPECT_EQ(z.reload_errors, 4u);
  EXPECT_GE(z.refused_unknown_key, 3u);  // before, revoked, still revoked
  EXPECT_EQ(z.accepted, 3u);
  EXPECT_EQ(z.refused, z.refused_unknown_key + z.refused_mechanism + z.refused_other);
  EXPECT_EQ(handled_.load(), 3);  // after, still, kept
}

// The refusal counters by cause: a NULL-mechanism socket and a CURVE socket of another ZAP
// domain in the same context also ask this handler (libzmq consults ZAP for NULL when a domain
// is set), and are refused under their own counters.
TEST_F(CurveEndToEnd, RefusalsAreCountedByCause) {
  auto listen = [&](bool curve, const char* domain) {
    auto s = std::make_unique<zmq::socket_t>(ctx_, zmq::socket_type::router);
    s->set(zmq::sockopt::linger, 0);
    s->set(zmq::sockopt::rcvtimeo, 700);
    if (curve) {
      s->set(zmq::sockopt::curve_server, true);
      s->set(zmq::sockopt::curve_secretkey, server_.secret_key);
    }
    s->set(zmq::sockopt::zap_domain, std::string(domain));
    s->bind("tcp://127.0.0.1:*");
    return s;
  };
  auto reaches = [&](zmq::socket_t& server, const ClientCurve& c) {
    zmq::socket_t d(ctx_, zmq::socket_type::dealer);
    apply_client_curve(d, c);
    d.set(zmq::sockopt::linger, 0);
    d.connect(server.get(zmq::sockopt::last_endpoint));
    d.send(zmq::str_buffer("x"), zmq::send_flags::dontwait);
    std::vector<zmq::message_t> parts;
    return zmq::recv_multipart(server, std::back_inserter(parts)).has_value();
  };
  auto null_socket = listen(false, kZapDomain);
  EXPECT_FALSE(reaches(*null_socket, ClientCurve{}));
  auto other_domain = listen(true, "elsewhere");
  EXPECT_FALSE(reaches(*other_domain, client(good_, server_.public_key)));
  EXPECT_FALSE(request(ctx_, srv_->endpoint(), "x", 700, client(stranger_, server_.public_key)));
  const ZapStats z = zap_->stats();
  EXPECT_GE(z.refused_mechanism, 1u);
  EXPECT_GE(z.refused_other, 1u);
  EXPECT_GE(z.refused_unknown_key, 1u);
  EXPECT_EQ(z.refused, z.refused_unknown_key + z.refused_mechanism + z.refused_other);
  EXPECT_EQ(z.accepted, 0u);
  EXPECT_NE(zap_->take_refusal_report().find("is not on the allowlist"), std::string::npos);
}

TEST(ZapHandler, OnePerContextAndBadKeysRefused) {
  zmq::context_t ctx(1);
  auto a = ZapHandler::start(ctx, {pair().public_key});
  ASSERT_TRUE(a) << a.message();
  auto b = ZapHandler::start(ctx, {pair().public_key});
  ASSERT_FALSE(b);
  EXPECT_NE(b.message().find("zeromq.zap.01"), std::string::npos);
  zmq::context_t ctx2(1);
  EXPECT_FALSE(ZapHandler::start(ctx2, {"not a key"}));
}

TEST(ClientCurve, BothFilesOrNeither) {
  auto none = load_client_curve("", "");
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->enabled());
  auto half = load_client_curve("server.pub", "");
  ASSERT_FALSE(half);
  EXPECT_NE(half.message().find("--key"), std::string::npos);
  TempDir t;
  const CurveKeyPair s = pair(), c = pair();
  const std::string sp = t.write("s.pub", public_key_text(s.public_key), 0644);
  const std::string ck = t.write("c.key", secret_key_text(c), 0644);
  auto loose = load_client_curve(sp, ck);
  ASSERT_FALSE(loose);
  EXPECT_NE(loose.message().find("chmod 600"), std::string::npos) << loose.message();
  chmod(ck.c_str(), 0600);
  auto ok = load_client_curve(sp, ck);
  ASSERT_TRUE(ok) << ok.message();
  EXPECT_EQ(ok->server_key, s.public_key);
  EXPECT_EQ(ok->public_key, c.public_key);
  EXPECT_EQ(ok->secret_key, c.secret_key);
}
