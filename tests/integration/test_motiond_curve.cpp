// motiond with CURVE, as processes: keys from `motionctl keygen`, a daemon with a server key
// and an allowlist, clients with and without the right keys on both sockets, and the refusals
// (non-loopback without CURVE, a secret key file readable by others).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <zmq_addon.hpp>

#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"
#include "transports/zmq/command_server.hpp"
#include "transports/zmq/security.hpp"

extern char** environ;
using namespace anim;
namespace fs = std::filesystem;

namespace {

const std::string kBin = ANIM_BINARY_DIR;
const std::string kMotiond = kBin + "/runtime/app/motiond/motiond";
const std::string kMotionctl = kBin + "/runtime/app/motionctl/motionctl";

// stdout and stderr of the child go to `out` when given.
pid_t spawn(const std::vector<std::string>& args, const std::string& out = "") {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!out.empty()) {
    posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
  }
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  return rc == 0 ? pid : -1;
}

int wait_exit(pid_t pid, int timeout_ms) {
  for (int i = 0; i < timeout_ms / 20; ++i) {
    int st = 0;
    if (waitpid(pid, &st, WNOHANG) == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  return -1;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A folder with three key pairs (server, client, stranger), the allowlist (client only) and a
// config naming them.
struct Keys {
  fs::path dir;
  std::string config;
  Keys() {
    dir = fs::temp_directory_path() / ("anim-curve-it-" + std::to_string(getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    for (const char* who : {"server", "client", "stranger"})
      EXPECT_EQ(wait_exit(spawn({kMotionctl, "keygen", base(who)}), 10000), 0) << who;
    std::ofstream(dir / "clients.allow") << "# who may connect\n" << slurp(base("client") + ".pub");
    config = (dir / "motiond.toml").string();
    write_config("");
  }
  ~Keys() { fs::remove_all(dir); }
  std::string base(const std::string& who) const { return (dir / who).string(); }
  void write_config(const std::string& extra) const {
    std::ofstream(config) << "[zmq]\ncurve_secret_key_file = \"" << base("server")
                          << ".key\"\ncurve_clients_file = \"" << (dir / "clients.allow").string()
                          << "\"\n"
                          << extra;
  }
  zmqt::ClientCurve curve(const std::string& who) const {
    auto c = zmqt::load_client_curve(base("server") + ".pub", base(who) + ".key");
    EXPECT_TRUE(c) << c.message();
    return c ? *c : zmqt::ClientCurve{};
  }
};

struct Daemon {
  std::string cmd, stream, log;
  pid_t pid = -1;
  zmq::context_t ctx{1};
  Daemon(const std::string& config, const std::string& tag) {
    const std::string base = "/tmp/anim-curve-" + std::to_string(getpid()) + "-" + tag;
    cmd = "ipc://" + base + "-cmd";
    stream = "ipc://" + base + "-pose";
    log = base + ".log";
    pid =
        spawn({kMotiond, "--config", config, "--fake", "--command", cmd, "--stream", stream}, log);
  }
  ~Daemon() {
    if (pid > 0 && kill(pid, 0) == 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    fs::remove(log);
  }
  std::optional<mpk::Value> call(mpk::Map m, const zmqt::ClientCurve& c, int timeout_ms = 1500) {
    auto r = zmqt::request(ctx, cmd, mpk::encode(mpk::Value(std::move(m))), timeout_ms, c);
    if (!r) return std::nullopt;
    auto v = mpk::decode(
        *r, {.max_bytes = 1 << 20, .max_depth = 16, .max_items = 1 << 16, .max_string = 1 << 16});
    if (!v) return std::nullopt;
    return *v;
  }
  bool wait_ready(const zmqt::ClientCurve& c) {
    for (int i = 0; i < 100; ++i) {
      if (call(op("status"), c, 300)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  // Pose messages a subscriber with `c` receives within timeout_ms (stops at 3).
  int poses(const zmqt::ClientCurve& c, int timeout_ms) {
    zmq::socket_t sub(ctx, zmq::socket_type::sub);
    zmqt::apply_client_curve(sub, c);
    sub.set(zmq::sockopt::linger, 0);
    sub.set(zmq::sockopt::rcvtimeo, 100);
    sub.set(zmq::sockopt::subscribe, "pose");
    sub.connect(stream);
    int n = 0;
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (n < 3 && std::chrono::steady_clock::now() < until) {
      std::vector<zmq::message_t> parts;
      if (zmq::recv_multipart(sub, std::back_inserter(parts)) && parts.size() == 2 &&
          mpk::decode_frame(
              std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size())))
        ++n;
    }
    return n;
  }
  static mpk::Map op(const char* o) {
    mpk::Map m;
    m.emplace_back("v", mpk::Value(1));
    m.emplace_back("op", mpk::Value(o));
    return m;
  }
  static mpk::Map say(const char* text) {
    mpk::Map m = op("say");
    m.emplace_back("text", mpk::Value(text));
    return m;
  }
};

// The texts of the status timeline (and the current segment).
std::string timeline_texts(const mpk::Value& status_reply) {
  std::string out;
  const mpk::Value* st = status_reply.find("status");
  const mpk::Value* tl = st ? st->find("timeline") : nullptr;
  if (tl && tl->as_array())
    for (const auto& s : *tl->as_array())
      if (const mpk::Value* t = s.find("text"); t && t->as_string()) out += *t->as_string() + ";";
  const mpk::Value* cur = st ? st->find("current") : nullptr;
  if (const mpk::Value* t = cur ? cur->find("text") : nullptr; t && t->as_string())
    out += "current:" + *t->as_string();
  return out;
}

}  // namespace

TEST(MotiondCurve, KeygenWritesWhatTheDaemonAndClientsRead) {
  Keys k;
  struct stat s {};
  ASSERT_EQ(stat((k.base("server") + ".key").c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0600u);
  ASSERT_EQ(stat((k.base("server") + ".pub").c_str(), &s), 0);
  EXPECT_EQ(s.st_mode & 0777, 0644u);
  const std::string before = slurp(k.base("server") + ".key");
  // A second keygen on the same name is refused and changes nothing.
  const std::string out = (k.dir / "again.txt").string();
  EXPECT_EQ(wait_exit(spawn({kMotionctl, "keygen", k.base("server")}, out), 10000), 1);
  EXPECT_NE(slurp(out).find("--force"), std::string::npos) << slurp(out);
  EXPECT_EQ(slurp(k.base("server") + ".key"), before);
  // --check-config reads the key files and names the server's public key.
  const std::string check = (k.dir / "check.txt").string();
  EXPECT_EQ(
      wait_exit(spawn({kMotiond, "--config", k.config, "--fake", "--check-config"}, check), 20000),
      0)
      << slurp(check);
  const std::string pub = slurp(k.base("server") + ".pub");
  const size_t q = pub.find('"');
  ASSERT_NE(q, std::string::npos);
  EXPECT_NE(slurp(check).find("CURVE (server public key " + pub.substr(q + 1, 40) +
                              ", 1 allowed clients)"),
            std::string::npos)
      << slurp(check);
}

TEST(MotiondCurve, OnlyTheAllowlistedClientCommandsAndWatches) {
  Keys k;
  Daemon d(k.config, "a");
  ASSERT_GT(d.pid, 0);
  const zmqt::ClientCurve good = k.curve("client"), stranger = k.curve("stranger");
  ASSERT_TRUE(d.wait_ready(good)) << "no status with the client key: " << slurp(d.log);
  auto walk = d.call(Daemon::say("walk forward"), good);
  ASSERT_TRUE(walk);
  ASSERT_TRUE(std::get<bool>(walk->find("ok")->v)) << mpk::to_json(*walk);
  const double walk_id = walk->find("segment_id")->as_double();

  // No CURVE at all, and a CURVE client whose key is not on the allowlist: no reply, and the
  // command never reaches the daemon.
  EXPECT_FALSE(d.call(Daemon::say("wave right hand"), zmqt::ClientCurve{}));
  EXPECT_FALSE(d.call(Daemon::say("bow"), stranger));
  const std::string out = "/tmp/anim-curve-" + std::to_string(getpid()) + "-ctl.txt";
  EXPECT_EQ(
      wait_exit(spawn({kMotionctl, "--command", d.cmd, "--timeout-ms", "1500", "say", "kick"}, out),
                10000),
      2);
  EXPECT_EQ(wait_exit(spawn({kMotionctl, "--command", d.cmd, "--timeout-ms", "1500", "--server-key",
                             k.base("server") + ".pub", "--key", k.base("stranger") + ".key", "say",
                             "kick"},
                            out),
                      10000),
            2);
  EXPECT_NE(slurp(out).find("allowlist"), std::string::npos) << slurp(out);

  // The state is what the allowlisted client made it: walking, none of the other texts, and
  // the next accepted command gets the very next segment id.
  auto st = d.call(Daemon::op("status"), good);
  ASSERT_TRUE(st);
  const std::string texts = timeline_texts(*st);
  EXPECT_NE(texts.find("walk forward"), std::string::npos) << texts;
  for (const char* injected : {"wave right hand", "bow", "kick"})
    EXPECT_EQ(texts.find(injected), std::string::npos) << injected << " in " << texts;
  auto next = d.call(Daemon::say("run"), good);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->find("segment_id")->as_double(), walk_id + 1) << mpk::to_json(*next);

  // The stream: poses for the allowlisted key only.
  EXPECT_EQ(d.poses(good, 5000), 3);
  EXPECT_EQ(d.poses(zmqt::ClientCurve{}, 1500), 0);
  EXPECT_EQ(d.poses(stranger, 1500), 0);

  // The clients without keys and one with the wrong server key fail before ZAP is asked:
  // status.security counts them by cause, apart from ZAP's refusals (docs/protocol.md).
  zmqt::ClientCurve wrong_server = good;
  wrong_server.server_key = stranger.public_key;
  EXPECT_FALSE(d.call(Daemon::op("status"), wrong_server));
  auto sst = d.call(Daemon::op("status"), good);
  ASSERT_TRUE(sst);
  const mpk::Value* sec = sst->find("status") ? sst->find("status")->find("security") : nullptr;
  ASSERT_NE(sec, nullptr) << mpk::to_json(*sst);
  auto count = [&](const char* key) {
    const mpk::Value* v = sec->find(key);
    return v ? static_cast<uint64_t>(v->as_double()) : uint64_t{999999};
  };
  // One keyless client per socket. A client that hangs up before the server has read its
  // greeting counts as "other" (seen under load), so only the sum is certain per socket.
  EXPECT_GE(count("handshake_failed_mechanism"), 1u) << mpk::to_json(*sec);
  EXPECT_GE(count("handshake_failed_mechanism") + count("handshake_failed_other"), 2u)
      << mpk::to_json(*sec);
  EXPECT_GE(count("handshake_failed_crypto"), 1u) << mpk::to_json(*sec);
  EXPECT_EQ(count("handshake_failed"),
            count("handshake_failed_mechanism") + count("handshake_failed_crypto") +
                count("handshake_failed_protocol") + count("handshake_failed_other"));
  EXPECT_EQ(count("refused_mechanism"), 0u);
  EXPECT_EQ(count("refused"),
            count("refused_unknown_key") + count("refused_mechanism") + count("refused_other"));
  EXPECT_EQ(count("handshake_failed_auth"), count("refused")) << mpk::to_json(*sec);
  EXPECT_GE(count("handshake_succeeded"), 1u);

  // motionctl with the client's keys: commands and the stream.
  EXPECT_EQ(
      wait_exit(spawn({kMotionctl, "--command", d.cmd, "--stream", d.stream, "--server-key",
                       k.base("server") + ".pub", "--key", k.base("client") + ".key", "status"},
                      out),
                10000),
      0)
      << slurp(out);
  EXPECT_EQ(
      wait_exit(spawn({kMotionctl, "--stream", d.stream, "--server-key", k.base("server") + ".pub",
                       "--key", k.base("client") + ".key", "watch", "-n", "3", "--every", "0"},
                      out),
                15000),
      0)
      << slurp(out);
  EXPECT_NE(slurp(out).find("seq"), std::string::npos) << slurp(out);
  fs::remove(out);

  // The refused attempts are logged (as a summary, within the 2 s status period).
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  ASSERT_EQ(kill(d.pid, SIGTERM), 0);
  EXPECT_EQ(wait_exit(d.pid, 10000), 0);
  d.pid = -1;
  const std::string log = slurp(d.log);
  EXPECT_NE(log.find("CURVE on both sockets: server public key"), std::string::npos) << log;
  EXPECT_NE(log.find("is not on the allowlist"), std::string::npos) << log;
  EXPECT_NE(log.find("failed before the allowlist check"), std::string::npos) << log;
}

// The allowlist is re-read on SIGHUP without a restart: a key appended to the file gets replies
// after the signal and not before, a key taken out is refused after it, a malformed or missing
// file keeps the allowlist in force (and says so in the log); status.security counts it all.
TEST(MotiondCurve, SighupReloadsTheAllowlist) {
  Keys k;
  Daemon d(k.config, "hup");
  ASSERT_GT(d.pid, 0);
  const zmqt::ClientCurve good = k.curve("client"), stranger = k.curve("stranger");
  ASSERT_TRUE(d.wait_ready(good)) << slurp(d.log);
  const std::string allow = (k.dir / "clients.allow").string();
  auto security = [&](const zmqt::ClientCurve& c) -> std::optional<mpk::Value> {
    auto st = d.call(Daemon::op("status"), c);
    if (!st || !st->find("status") || !st->find("status")->find("security")) return std::nullopt;
    return *st->find("status")->find("security");
  };
  auto count = [](const mpk::Value& sec, const char* key) {
    const mpk::Value* v = sec.find(key);
    return v ? static_cast<uint64_t>(v->as_double()) : uint64_t{999999};
  };
  // Sends SIGHUP and waits for the n-th allowlist line (reloaded or failed) in the log.
  int hups = 0;
  auto hup = [&] {
    ++hups;
    ASSERT_EQ(kill(d.pid, SIGHUP), 0);
    for (int i = 0; i < 100; ++i) {
      const std::string log = slurp(d.log);
      size_t n = 0;
      for (size_t p = log.find("CURVE allowlist reload"); p != std::string::npos;
           p = log.find("CURVE allowlist reload", p + 1))
        ++n;
      if (static_cast<int>(n) >= hups) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    FAIL() << "no allowlist line in the log after SIGHUP " << hups << ": " << slurp(d.log);
  };

  EXPECT_FALSE(d.call(Daemon::op("status"), stranger)) << "a stranger got a reply";
  auto sec = security(good);
  ASSERT_TRUE(sec);
  EXPECT_EQ(count(*sec, "allowed_clients"), 1u);
  EXPECT_GE(count(*sec, "refused_unknown_key"), 1u);
  EXPECT_EQ(count(*sec, "refused_mechanism"), 0u);

  // Added to the file, but no signal yet: still refused.
  std::ofstream(allow, std::ios::app) << slurp(k.base("stranger") + ".pub");
  EXPECT_FALSE(d.call(Daemon::op("status"), stranger)) << "admitted before the SIGHUP";
  hup();
  EXPECT_NE(slurp(d.log).find("2 client keys (1 added, 0 removed)"), std::string::npos)
      << slurp(d.log);
  auto st = d.call(Daemon::say("wave right hand"), stranger);
  ASSERT_TRUE(st) << "no reply after the SIGHUP: " << slurp(d.log);
  EXPECT_TRUE(std::get<bool>(st->find("ok")->v)) << mpk::to_json(*st);
  EXPECT_EQ(d.poses(stranger, 5000), 3);

  // The first client taken out: refused from its next connection on.
  std::ofstream(allow) << slurp(k.base("stranger") + ".pub");
  hup();
  EXPECT_FALSE(d.call(Daemon::op("status"), good)) << "a removed key still gets replies";
  EXPECT_EQ(d.poses(good, 1500), 0);
  ASSERT_TRUE(d.call(Daemon::op("status"), stranger));

  // A malformed file, then a missing one: the error is logged, the allowlist in force stays.
  std::ofstream(allow) << "public-key = \"" << std::string(40, '#') << "\"\n";
  hup();
  fs::remove(allow);
  hup();
  const std::string log = slurp(d.log);
  EXPECT_NE(
      log.find("CURVE allowlist reload failed, keeping the 1 client keys loaded before: " + allow),
      std::string::npos)
      << log;
  EXPECT_TRUE(d.call(Daemon::op("status"), stranger)) << "the kept allowlist lost the stranger";
  EXPECT_FALSE(d.call(Daemon::op("status"), good)) << "the failed reload restored an old key";
  sec = security(stranger);
  ASSERT_TRUE(sec);
  EXPECT_EQ(count(*sec, "allowed_clients"), 1u);
  EXPECT_EQ(count(*sec, "allowlist_reloads"), 2u);
  EXPECT_EQ(count(*sec, "allowlist_reload_errors"), 2u);
  EXPECT_GE(count(*sec, "refused_unknown_key"), 4u);  // 2 stranger + 2 good attempts, at least
  EXPECT_EQ(count(*sec, "refused"), count(*sec, "refused_unknown_key") +
                                        count(*sec, "refused_mechanism") +
                                        count(*sec, "refused_other"));
  EXPECT_GE(count(*sec, "accepted"), 5u);

  // The daemon kept streaming through the reloads and stops cleanly.
  ASSERT_EQ(kill(d.pid, SIGTERM), 0);
  EXPECT_EQ(wait_exit(d.pid, 10000), 0);
  d.pid = -1;
}

TEST(MotiondCurve, NonLoopbackWithoutCurveIsRefused) {
  const std::string dir = "/tmp/anim-curve-bind-" + std::to_string(getpid());
  fs::create_directories(dir);
  const std::string cfg = dir + "/plain.toml", out = dir + "/out.txt";
  std::ofstream(cfg) << "[zmq]\ncommand = \"tcp://0.0.0.0:5560\"\n";
  for (bool check : {true, false}) {
    std::vector<std::string> args = {kMotiond, "--config", cfg, "--fake"};
    if (check) args.push_back("--check-config");
    EXPECT_EQ(wait_exit(spawn(args, out), 20000), 2);
    const std::string msg = slurp(out);
    for (const char* key : {"[zmq] command", "tcp://0.0.0.0:5560", "curve_secret_key_file",
                            "curve_clients_file", "allow_insecure_remote = true"})
      EXPECT_NE(msg.find(key), std::string::npos) << key << " in: " << msg;
  }
  // The override is checked too (the endpoint actually bound).
  std::ofstream(cfg) << "";
  EXPECT_EQ(wait_exit(spawn({kMotiond, "--config", cfg, "--fake", "--stream",
                             "tcp://192.168.7.7:5561", "--check-config"},
                            out),
                      20000),
            2);
  EXPECT_NE(slurp(out).find("[zmq] stream"), std::string::npos) << slurp(out);
  // allow_insecure_remote = true: accepted, with the loud warning (checked, not bound here).
  std::ofstream(cfg) << "[zmq]\ncommand = \"tcp://0.0.0.0:5560\"\nallow_insecure_remote = true\n";
  EXPECT_EQ(wait_exit(spawn({kMotiond, "--config", cfg, "--fake", "--check-config"}, out), 20000),
            0)
      << slurp(out);
  EXPECT_NE(slurp(out).find("ZMQ OPEN TO THE NETWORK"), std::string::npos) << slurp(out);
  fs::remove_all(dir);
}

TEST(MotiondCurve, SecretKeyReadableByOthersIsRefused) {
  Keys k;
  const std::string key = k.base("server") + ".key";
  ASSERT_EQ(chmod(key.c_str(), 0644), 0);
  const std::string out = (k.dir / "out.txt").string();
  EXPECT_EQ(
      wait_exit(spawn({kMotiond, "--config", k.config, "--fake", "--check-config"}, out), 20000),
      2);
  EXPECT_NE(slurp(out).find("chmod 600 " + key), std::string::npos) << slurp(out);
  // A start is refused the same way (before any socket binds).
  Daemon d(k.config, "mode");
  ASSERT_GT(d.pid, 0);
  EXPECT_NE(wait_exit(d.pid, 20000), 0);
  d.pid = -1;
  EXPECT_NE(slurp(d.log).find("chmod 600 " + key), std::string::npos) << slurp(d.log);
  // Client side: motionctl refuses its own key file the same way.
  ASSERT_EQ(chmod(key.c_str(), 0600), 0);
  const std::string ck = k.base("client") + ".key";
  ASSERT_EQ(chmod(ck.c_str(), 0640), 0);
  EXPECT_EQ(wait_exit(spawn({kMotionctl, "--server-key", k.base("server") + ".pub", "--key", ck,
                             "status"},
                            out),
                      10000),
            2);
  EXPECT_NE(slurp(out).find("chmod 600 " + ck), std::string::npos) << slurp(out);
}
