// VMC sender: OSC bytes, and real receivers - liblo's `oscdump` as a subprocess and a liblo
// lo_server in-process - decode exactly the addresses, type tags and values we meant.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <lo/lo.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <thread>

#include "transports/vmc/osc.hpp"
#include "transports/vmc/vmc_sink.hpp"

extern char** environ;

namespace anim::transports::vmc {
namespace {

int free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in sa{};
  sa.sin_family = AF_INET;
  sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&sa), sizeof sa);
  socklen_t len = sizeof sa;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&sa), &len);
  ::close(fd);
  return ntohs(sa.sin_port);
}

TEST(Osc, EncodesMessageBytes) {
  const OscArg args[] = {OscArg::Str("Hips"), OscArg::Float(1.0f), OscArg::Int(-2)};
  char buf[64];
  const std::size_t n = osc_encode_message(buf, sizeof buf, "/a", args, 3);
  // "/a\0\0" ",sfi\0\0\0\0" "Hips\0\0\0\0" 3f800000 fffffffe
  const unsigned char expect[] = {'/',  'a',  0,   0,   ',',  's',  'f',  'i', 0, 0,
                                  0,    0,    'H', 'i', 'p',  's',  0,    0,   0, 0,
                                  0x3f, 0x80, 0,   0,   0xff, 0xff, 0xff, 0xfe};
  ASSERT_EQ(n, sizeof expect);
  EXPECT_EQ(std::memcmp(buf, expect, n), 0);
  EXPECT_EQ(osc_message_size("/a", args, 3), n);
  EXPECT_EQ(osc_encode_message(buf, 10, "/a", args, 3), 0u);  // does not fit
  char b[16];
  ASSERT_EQ(osc_encode_bundle_header(b, 16), 16u);
  EXPECT_EQ(std::memcmp(b, "#bundle\0\0\0\0\0\0\0\0\1", 16), 0);
}

std::vector<VmcBone> sample_bones() {
  return {{"Hips", {0.1f, 0.9f, -0.2f}, {0.f, 0.3826834f, 0.f, 0.9238795f}},
          {"Spine", {0.f, 0.1f, 0.f}, {0.1f, 0.f, 0.f, 0.9949874f}},
          {"LeftUpperArm", {-0.1f, 0.f, 0.f}, {0.f, 0.f, 0.5f, 0.8660254f}}};
}

// Spawns `timeout 20 oscdump -L port` with stdout to `out`; returns its pid.
pid_t spawn_oscdump(int port, const std::string& out) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const std::string p = std::to_string(port);
  const char* argv[] = {"timeout", "20", "oscdump", "-L", p.c_str(), nullptr};
  pid_t pid = -1;
  if (posix_spawnp(&pid, "timeout", &fa, nullptr, const_cast<char**>(argv), environ) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

TEST(VmcOscdump, RealReceiverSeesAllMessages) {
  if (std::system("command -v oscdump > /dev/null 2>&1") != 0) GTEST_SKIP() << "oscdump missing";
  for (bool bundle : {true, false}) {
    const int port = free_udp_port();
    const std::string out = "/tmp/anim_vmc_oscdump_" + std::to_string(getpid()) + ".txt";
    const pid_t pid = spawn_oscdump(port, out);
    ASSERT_GT(pid, 0);
    VmcSinkConfig cfg;
    cfg.port = port;
    cfg.bundle = bundle;
    VmcSink sink(cfg);
    ASSERT_TRUE(sink.open().is_ok());
    const auto bones = sample_bones();
    std::string text;
    // oscdump needs a moment to bind; resend until it has printed a whole frame (bounded).
    for (int i = 0; i < 100 && text.find("/VMC/Ext/T") == std::string::npos; ++i) {
      EXPECT_EQ(sink.send_unity(bones), SendResult::kSent);
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      text = slurp(out);
    }
    kill(pid, SIGTERM);
    int st = 0;
    waitpid(pid, &st, 0);
    std::remove(out.c_str());
    ASSERT_NE(text.find("/VMC/Ext/T f "), std::string::npos) << text;
    EXPECT_NE(text.find("/VMC/Ext/Root/Pos sfffffff \"root\" 0.000000 0.000000 0.000000 0.000000 "
                        "0.000000 0.000000 1.000000"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("/VMC/Ext/Bone/Pos sfffffff \"Hips\" 0.100000 0.900000 -0.200000 "
                        "0.000000 0.382683 0.000000 0.923880"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("/VMC/Ext/Bone/Pos sfffffff \"LeftUpperArm\" -0.100000 0.000000 0.000000 "
                        "0.000000 0.000000 0.500000 0.866025"),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("/VMC/Ext/OK i 1"), std::string::npos) << text;
  }
}

struct Capture {
  int bundles = 0;
  std::vector<std::string> paths;
  std::vector<std::string> types;
  std::vector<std::vector<float>> floats;
  std::vector<std::string> names;
};

int on_message(const char* path, const char* types, lo_arg** argv, int argc, lo_message,
               void* user) {
  auto* c = static_cast<Capture*>(user);
  c->paths.push_back(path);
  c->types.push_back(types);
  std::vector<float> f;
  std::string name;
  // liblo points argv into the packet, which OSC aligns to 4 bytes only, while lo_arg has 8-byte
  // members: reading through the union is misaligned (UBSan), so copy the bytes out instead.
  for (int i = 0; i < argc; ++i) {
    const auto* raw = reinterpret_cast<const char*>(argv[i]);
    if (types[i] == 'f') {
      float v = 0;
      std::memcpy(&v, raw, sizeof v);
      f.push_back(v);
    }
    if (types[i] == 's') name = raw;
  }
  c->floats.push_back(f);
  c->names.push_back(name);
  return 0;
}
int on_bundle_start(lo_timetag, void* user) {
  ++static_cast<Capture*>(user)->bundles;
  return 0;
}
int on_bundle_end(void*) { return 0; }

// Receives everything the sink sends for `frames` frames with a liblo server; `before_send`
// runs before each frame (after open()).
Capture receive_with_liblo(VmcSinkConfig cfg, const OutputFrame* frame,
                           const std::vector<VmcBone>* bones, int frames,
                           const std::function<void(int)>& before_send = {}) {
  Capture cap;
  const int port = free_udp_port();
  lo_server s = lo_server_new_with_proto(std::to_string(port).c_str(), LO_UDP, nullptr);
  EXPECT_NE(s, nullptr);
  if (!s) return cap;
  lo_server_add_method(s, nullptr, nullptr, on_message, &cap);
  lo_server_add_bundle_handlers(s, on_bundle_start, on_bundle_end, &cap);
  cfg.port = port;
  VmcSink sink(cfg);
  const Status os = sink.open();
  EXPECT_TRUE(os.is_ok()) << os.message();
  for (int f = 0; f < frames; ++f) {
    if (before_send) before_send(f);
    const SendResult r = frame ? sink.send(*frame) : sink.send_unity(*bones);
    EXPECT_EQ(r, SendResult::kSent);
  }
  while (lo_server_recv_noblock(s, 200) > 0) {
  }
  const SinkStats st = sink.stats();
  EXPECT_EQ(st.frames_sent, static_cast<uint64_t>(frames));
  lo_server_free(s);
  return cap;
}

TEST(VmcLiblo, BundlingOnOffAndSplitting) {
  const auto bones = sample_bones();
  VmcSinkConfig cfg;
  cfg.bundle = true;
  Capture a = receive_with_liblo(cfg, nullptr, &bones, 2);
  EXPECT_EQ(a.bundles, 2);             // one bundle per frame (fits in 1400 bytes)
  ASSERT_EQ(a.paths.size(), 2u * 6u);  // root + 3 bones + OK + T, twice
  EXPECT_EQ(a.paths[0], "/VMC/Ext/Root/Pos");
  EXPECT_EQ(a.types[1], "sfffffff");
  EXPECT_EQ(a.names[1], "Hips");
  EXPECT_EQ(a.paths[4], "/VMC/Ext/OK");
  EXPECT_EQ(a.types[4], "i");
  EXPECT_EQ(a.paths[5], "/VMC/Ext/T");
  EXPECT_EQ(a.types[5], "f");

  cfg.bundle = false;
  Capture b = receive_with_liblo(cfg, nullptr, &bones, 1);
  EXPECT_EQ(b.bundles, 0);
  EXPECT_EQ(b.paths.size(), 6u);

  // 21 bones do not fit one 300-byte datagram: several bundles, nothing lost.
  std::vector<VmcBone> many;
  static const char* kNames[] = {"Hips",      "Spine",         "Chest",         "Neck",
                                 "Head",      "LeftShoulder",  "LeftUpperArm",  "LeftLowerArm",
                                 "LeftHand",  "RightShoulder", "RightUpperArm", "RightLowerArm",
                                 "RightHand", "LeftUpperLeg",  "LeftLowerLeg",  "LeftFoot",
                                 "LeftToes",  "RightUpperLeg", "RightLowerLeg", "RightFoot",
                                 "RightToes"};
  for (const char* n : kNames) many.push_back({n, {0, 0, 0}, {0, 0, 0, 1}});
  cfg.bundle = true;
  cfg.max_datagram = 300;
  Capture c = receive_with_liblo(cfg, nullptr, &many, 1);
  EXPECT_GE(c.bundles, 5);  // 21 * ~68 bytes
  EXPECT_EQ(c.paths.size(), 21u + 3u);
}

TEST(VmcLiblo, OutputFrameIsMirroredToUnity) {
  const std::vector<std::string> names = {"Hips", "LeftUpperArm"};
  const std::vector<float> rot = {0.1f, 0.2f, 0.3f, 0.927362f, 0.f, 0.f, 0.f, 1.f};
  OutputFrame f;
  f.root_position = {0.5f, 0.9f, 1.5f};
  f.avatar_bone_names = names;
  f.avatar_bone_rotations_xyzw = rot;
  VmcSinkConfig cfg;
  cfg.send_root = false;
  Capture c = receive_with_liblo(cfg, &f, nullptr, 1);
  ASSERT_EQ(c.paths.size(), 4u);  // 2 bones + OK + T
  EXPECT_EQ(c.names[0], "Hips");
  const std::vector<float> hips = {-0.5f, 0.9f, 1.5f, 0.1f, -0.2f, -0.3f, 0.927362f};
  ASSERT_EQ(c.floats[0].size(), 7u);
  for (size_t i = 0; i < 7; ++i) EXPECT_FLOAT_EQ(c.floats[0][i], hips[i]) << i;
  // Non-hips bones carry the built-in T-pose offset (left arm toward Unity -x).
  EXPECT_FLOAT_EQ(c.floats[1][0], -0.10f);
}

std::atomic<std::int64_t> g_fake_ns{0};
std::int64_t fake_clock() { return g_fake_ns.load(); }

constexpr std::int64_t kTickNs = 20'000'000;  // 50 Hz
constexpr std::int64_t kThreeDaysNs = 3LL * 86400 * 1'000'000'000;

// /VMC/Ext/T is a float32: after days of uptime consecutive 50 Hz frames must still carry
// distinct times 20 ms apart (as plain seconds since open they step by 15.6 or 31.3 ms).
TEST(VmcLiblo, TimeKeepsTickResolutionAfterDaysOfUptime) {
  const auto bones = sample_bones();
  VmcSinkConfig cfg;
  cfg.send_root = false;
  cfg.clock_ns = fake_clock;
  g_fake_ns = 123'456'789'000;  // the clock's origin is not the sink's
  const std::int64_t opened = g_fake_ns.load();
  Capture c = receive_with_liblo(cfg, nullptr, &bones, 8,
                                 [&](int f) { g_fake_ns = opened + kThreeDaysNs + f * kTickNs; });
  std::vector<float> t;
  for (size_t i = 0; i < c.paths.size(); ++i)
    if (c.paths[i] == "/VMC/Ext/T" && c.floats[i].size() == 1) t.push_back(c.floats[i][0]);
  ASSERT_EQ(t.size(), 8u);
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_GE(t[i], 0.f);
    EXPECT_LT(t[i], static_cast<float>(VmcSink::kTimeWrapSeconds));
    if (i > 0) {
      EXPECT_NEAR(t[i] - t[i - 1], 0.020, 0.0005) << i;
    }
  }
}

TEST(VmcSink, WireTimeWrapsAndKeepsSubMillisecondSteps) {
  int wraps = 0;
  float prev = VmcSink::wire_time(0);
  EXPECT_EQ(prev, 0.f);
  for (std::int64_t ns = kTickNs; ns <= kThreeDaysNs; ns += kTickNs) {
    const float t = VmcSink::wire_time(ns);
    ASSERT_GE(t, 0.f);
    ASSERT_LT(t, static_cast<float>(VmcSink::kTimeWrapSeconds));
    if (t < prev) {
      ++wraps;  // restarts at (about) 0, never somewhere in between
      ASSERT_LT(t, 0.021f) << ns;
    } else {
      ASSERT_NEAR(t - prev, 0.020, 0.0005) << ns;
    }
    prev = t;
  }
  EXPECT_EQ(wraps, static_cast<int>(kThreeDaysNs / (VmcSink::kTimeWrapSeconds * 1'000'000'000)));
}

TEST(VmcSinkContract, ClosedSkippedAndBadConfig) {
  VmcSink sink(VmcSinkConfig{});
  OutputFrame f;
  EXPECT_EQ(sink.send(f), SendResult::kClosed);
  ASSERT_TRUE(sink.open().is_ok());
  EXPECT_EQ(sink.send(f), SendResult::kSkipped);  // no avatar bones
  EXPECT_EQ(sink.stats().frames_skipped, 1u);
  sink.close();
  sink.close();  // idempotent
  EXPECT_EQ(sink.send(f), SendResult::kClosed);
  VmcSinkConfig bad;
  bad.port = 0;
  EXPECT_FALSE(make_vmc_sink(bad).ok());
  bad.port = 39539;
  bad.host = "no.such.host.invalid";
  auto r = make_vmc_sink(bad);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("no.such.host.invalid"), std::string::npos);
  EXPECT_EQ(sink.name(), "vmc:127.0.0.1:39539");
}

}  // namespace
}  // namespace anim::transports::vmc
