// motiond as a process: start it (fake generator, ipc:// endpoints in /tmp), drive it with
// commands, watch the stream, record with motionctl, then SIGHUP, SIGTERM (exit 0) and the
// "shutdown" op.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>
#include <zmq_addon.hpp>

#include "runtime/core/npy.hpp"
#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"
#include "transports/zmq/command_server.hpp"

extern char** environ;
using namespace anim;

namespace {

const std::string kBin = ANIM_BINARY_DIR;

pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) != 0) return -1;
  return pid;
}

// Exit code, or -1 on timeout / signal death.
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

struct Daemon {
  std::string cmd, stream;
  pid_t pid = -1;
  zmq::context_t ctx{1};
  explicit Daemon(const std::string& tag) {
    const std::string base = "ipc:///tmp/anim-test-" + std::to_string(getpid()) + "-" + tag;
    cmd = base + "-cmd";
    stream = base + "-pose";
    pid = spawn({kBin + "/runtime/app/motiond/motiond", "--config",
                 std::string(ANIM_SOURCE_DIR) + "/config/motiond.toml", "--fake", "--command", cmd,
                 "--stream", stream});
  }
  ~Daemon() {
    if (pid > 0 && kill(pid, 0) == 0) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
  }
  std::optional<mpk::Value> call(mpk::Map m, int timeout_ms = 1000) {
    auto r = zmqt::request(ctx, cmd, mpk::encode(mpk::Value(std::move(m))), timeout_ms);
    if (!r) return std::nullopt;
    auto v = mpk::decode(
        *r, {.max_bytes = 1 << 20, .max_depth = 16, .max_items = 1 << 16, .max_string = 1 << 16});
    if (!v) return std::nullopt;
    return *v;
  }
  bool wait_ready() {
    for (int i = 0; i < 100; ++i) {
      if (call(op("status"), 300)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }
  static mpk::Map op(const char* o) {
    mpk::Map m;
    m.emplace_back("v", mpk::Value(1));
    m.emplace_back("op", mpk::Value(o));
    return m;
  }
};

}  // namespace

TEST(Motiond, CommandsStreamRecordAndSigterm) {
  Daemon d("a");
  ASSERT_GT(d.pid, 0);
  ASSERT_TRUE(d.wait_ready()) << "motiond did not answer status";
  zmq::socket_t sub(d.ctx, zmq::socket_type::sub);
  sub.set(zmq::sockopt::subscribe, "pose");
  sub.set(zmq::sockopt::subscribe, "meta");
  sub.set(zmq::sockopt::rcvtimeo, 3000);
  sub.connect(d.stream);
  mpk::Map say = Daemon::op("say");
  say.emplace_back("text", mpk::Value("wave"));
  auto rep = d.call(say);
  ASSERT_TRUE(rep);
  ASSERT_TRUE(std::get<bool>(rep->find("ok")->v)) << mpk::to_json(*rep);
  const uint64_t seg = static_cast<uint64_t>(rep->find("segment_id")->as_double());
  bool meta = false, new_seg = false;
  for (int i = 0; i < 600 && !(meta && new_seg); ++i) {
    std::vector<zmq::message_t> parts;
    if (!zmq::recv_multipart(sub, std::back_inserter(parts))) break;
    ASSERT_EQ(parts.size(), 2u);
    const std::string_view body(static_cast<const char*>(parts[1].data()), parts[1].size());
    if (parts[0].to_string() == "meta") {
      auto v = mpk::decode(body);
      ASSERT_TRUE(v);
      meta = v->find("joint_names") && !v->find("joint_names")->as_array()->empty();
    } else {
      auto f = mpk::decode_frame(body);
      ASSERT_TRUE(f);
      if (f->segment_id == seg) new_seg = true;
    }
  }
  EXPECT_TRUE(meta) << "no meta message within the run";
  EXPECT_TRUE(new_seg) << "the new segment never reached the stream";

  const std::string out = "/tmp/anim-test-" + std::to_string(getpid()) + "-rec";
  const pid_t rec = spawn({kBin + "/runtime/app/motionctl/motionctl", "--stream", d.stream,
                           "record", out, "--frames", "45"});
  ASSERT_EQ(wait_exit(rec, 20000), 0);
  auto arr = npy::read(out + ".npy");
  ASSERT_TRUE(arr) << arr.message();
  ASSERT_EQ(arr->shape.size(), 3u);
  EXPECT_GE(arr->shape[0], 45);
  EXPECT_EQ(arr->shape[2], 3);
  std::ifstream js(out + ".json");
  std::string json((std::istreambuf_iterator<char>(js)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("\"segments\""), std::string::npos);
  EXPECT_NE(json.find("\"joint_names\""), std::string::npos);
  std::filesystem::remove(out + ".npy");
  std::filesystem::remove(out + ".json");

  // An output folder that cannot be written is refused at once, not after the recording.
  const pid_t bad_dir = spawn({kBin + "/runtime/app/motionctl/motionctl", "--stream", d.stream,
                               "record", "/nonexistent-anim-dir/rec"});
  EXPECT_EQ(wait_exit(bad_dir, 3000), 1);

  // Ctrl-C is the documented way to end an open-ended recording: it must exit 0 and keep what
  // it recorded (cppzmq throws on the interrupted receive; uncaught, that aborted and lost it).
  const pid_t rec2 =
      spawn({kBin + "/runtime/app/motionctl/motionctl", "--stream", d.stream, "record", out});
  ASSERT_GT(rec2, 0);
  // 3 s, not less: on a loaded 2-core machine start-up and the subscription can take a second.
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  ASSERT_EQ(kill(rec2, SIGINT), 0);
  ASSERT_EQ(wait_exit(rec2, 10000), 0);
  auto arr2 = npy::read(out + ".npy");
  ASSERT_TRUE(arr2) << arr2.message();
  EXPECT_GT(arr2->shape[0], 10) << "3 s of a 30 fps stream";
  std::filesystem::remove(out + ".npy");
  std::filesystem::remove(out + ".json");

  ASSERT_EQ(kill(d.pid, SIGHUP), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(d.call(Daemon::op("status"))) << "no status after SIGHUP";
  ASSERT_EQ(kill(d.pid, SIGTERM), 0);
  EXPECT_EQ(wait_exit(d.pid, 10000), 0);
  d.pid = -1;
}

TEST(Motiond, ShutdownOpExitsZero) {
  Daemon d("b");
  ASSERT_GT(d.pid, 0);
  ASSERT_TRUE(d.wait_ready());
  auto rep = d.call(Daemon::op("shutdown"));
  ASSERT_TRUE(rep);
  EXPECT_TRUE(std::get<bool>(rep->find("ok")->v));
  EXPECT_EQ(wait_exit(d.pid, 10000), 0);
  d.pid = -1;
}

// --check-config loads the model and the robot-path files, so a config that cannot start is
// refused there and not only when the daemon starts (here: the G1 waist override of the default
// safety file names a joint the H1 lacks).
TEST(Motiond, CheckConfigLoadsTheRobotPathFiles) {
  const std::string src = ANIM_SOURCE_DIR;
  if (!std::filesystem::exists(std::string(ANIM_SHARED_DIR) + "/data/robots/unitree/h1.urdf"))
    GTEST_SKIP() << "no H1 URDF in " << ANIM_SHARED_DIR;
  if (!std::filesystem::exists(src + "/models/default/bundle.toml")) GTEST_SKIP() << "no model";
  const std::string cfg = "/tmp/anim-test-" + std::to_string(getpid()) + "-h1.toml";
  auto check = [&](const std::string& safety) {
    std::ofstream(cfg) << "[model]\nbundle = \"" << src
                       << "/models/default\"\n[robot]\nretarget = \"" << src
                       << "/config/robots/h1.toml\"\n[safety]\nconfig = \"" << src
                       << "/config/safety/" << safety << "\"\n";
    return wait_exit(
        spawn({kBin + "/runtime/app/motiond/motiond", "--config", cfg, "--check-config"}), 60000);
  };
  EXPECT_EQ(check("default.toml"), 2);
  EXPECT_EQ(check("h1.toml"), 0);
  std::filesystem::remove(cfg);
}

TEST(Motiond, BadConfigFailsWithTheLine) {
  const std::string cfg = "/tmp/anim-test-" + std::to_string(getpid()) + "-bad.toml";
  std::ofstream(cfg) << "[stream]\nsteps = \"many\"\n";
  const pid_t p =
      spawn({kBin + "/runtime/app/motiond/motiond", "--config", cfg, "--fake", "--check-config"});
  EXPECT_EQ(wait_exit(p, 10000), 2);
  std::filesystem::remove(cfg);
}
