// The avatar path (human joints -> AvatarRetargeter -> VmcSink) runs once per tick on the daemon's
// SCHED_FIFO publisher thread (runtime/engine/robot_path.cpp), where a malloc can block on the
// allocator's lock or fault in fresh pages: after warm-up it must not allocate.
//
// Scope of the count: everything between the counter's start and stop, i.e. our code plus the
// libc/kernel calls it makes (sendto, recv, clock_gettime). None of those allocate in user
// space, so nothing is excluded; liblo is not on the send path (transports/vmc/osc.hpp).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

#include "retarget/avatar/avatar.hpp"
#include "runtime/skeleton/fk.hpp"
#include "tests/support/malloc_counter.hpp"
#include "tests/support/tpose_skeleton.hpp"
#include "transports/vmc/vmc_sink.hpp"

namespace anim::avatar {
namespace {

using test::AllocationCounter;
using test::kMallocCounting;
using test::kNoMallocCounter;
using test::tpose_skeleton;
namespace vmc = transports::vmc;

TEST(AvatarAlloc, CounterSeesNewAndEigen) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  volatile int n = 100;
  long count = 0;
  {
    AllocationCounter c;
    {
      std::vector<int> v(static_cast<size_t>(n));
      test::escape(v.data());
      Eigen::VectorXd x(n);
      test::escape(x.data());
      std::string s(static_cast<size_t>(n), 'x');
      test::escape(s.data());
    }
    count = c.stop();
  }
  EXPECT_EQ(count, 3);
}

// Precomputed motion (allocated before counting): local rotations/translations and the float
// world positions the daemon feeds from_positions(). Some frames fold the left elbow back onto
// the upper arm (the antiparallel branch of FromTwoVectors) or give the left hand zero length
// (the degenerate-bone branch).
struct Motion {
  int joints = 0;
  std::vector<std::vector<Eigen::Quaterniond>> rotations;
  std::vector<std::vector<Eigen::Vector3d>> translations;
  std::vector<std::vector<float>> positions;
};

Motion make_motion(const skeleton::Skeleton& sk, int frames) {
  Motion m;
  m.joints = sk.num_joints();
  const auto J = static_cast<size_t>(m.joints);
  const int elbow = sk.index_of("LowerArm_L"), hand = sk.index_of("Hand_L");
  std::vector<Eigen::Vector3d> world(J);
  for (int f = 0; f < frames; ++f) {
    const double t = f / 50.0;
    std::vector<Eigen::Quaterniond> r(J);
    std::vector<Eigen::Vector3d> tr(J);
    for (size_t j = 0; j < J; ++j) {
      const double k = static_cast<double>(j);
      const Eigen::Vector3d axis =
          Eigen::Vector3d(std::sin(k + 0.3), std::cos(2.0 * k), 0.5 + 0.1 * k).normalized();
      r[j] = Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * std::sin(2 * M_PI * 0.7 * t + k), axis));
      tr[j] = sk.offsets[j];
    }
    tr[0] = Eigen::Vector3d(0.1 * std::sin(t), 0.0, 0.8 * t);
    if (f % 37 == 5)
      r[static_cast<size_t>(elbow)] = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY());
    skeleton::forward_kinematics_frame(sk, r.data(), tr.data(), world.data(), nullptr);
    std::vector<float> p;
    for (const auto& v : world)
      for (int a = 0; a < 3; ++a) p.push_back(static_cast<float>(v[a]));
    if (f % 41 == 9)
      for (int a = 0; a < 3; ++a)
        p[static_cast<size_t>(3 * hand + a)] = p[static_cast<size_t>(3 * elbow + a)];
    m.rotations.push_back(std::move(r));
    m.translations.push_back(std::move(tr));
    m.positions.push_back(std::move(p));
  }
  return m;
}

constexpr int kWarmup = 10, kFrames = 400;

TEST(AvatarAlloc, FromPositionsSteadyStateDoesNotAllocate) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  const auto sk = tpose_skeleton();
  auto r = AvatarRetargeter::create(sk);
  ASSERT_TRUE(r.ok()) << r.message();
  const Motion m = make_motion(sk, kWarmup + kFrames);
  AvatarPose pose;
  for (int f = 0; f < kWarmup; ++f)
    ASSERT_TRUE(r->from_positions(m.positions[static_cast<size_t>(f)].data(), pose).is_ok());
  int failed = 0;
  long count = 0;
  {
    AllocationCounter c;
    for (int f = kWarmup; f < kWarmup + kFrames; ++f)
      failed += r->from_positions(m.positions[static_cast<size_t>(f)].data(), pose).is_ok() ? 0 : 1;
    count = c.stop();
  }
  EXPECT_EQ(failed, 0);
  EXPECT_EQ(count, 0) << "allocations in " << kFrames << " frames ("
                      << static_cast<double>(count) / kFrames << " per frame)";
}

TEST(AvatarAlloc, FromRotationsSteadyStateDoesNotAllocate) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  const auto sk = tpose_skeleton();
  auto r = AvatarRetargeter::create(sk);
  ASSERT_TRUE(r.ok()) << r.message();
  const Motion m = make_motion(sk, kWarmup + kFrames);
  AvatarPose pose;
  auto step = [&](int f) {
    return r
        ->from_rotations(m.rotations[static_cast<size_t>(f)].data(),
                         m.translations[static_cast<size_t>(f)].data(), pose)
        .is_ok();
  };
  for (int f = 0; f < kWarmup; ++f) ASSERT_TRUE(step(f));
  int failed = 0;
  long count = 0;
  {
    AllocationCounter c;
    for (int f = kWarmup; f < kWarmup + kFrames; ++f) failed += step(f) ? 0 : 1;
    count = c.stop();
  }
  EXPECT_EQ(failed, 0);
  EXPECT_EQ(count, 0) << "allocations in " << kFrames << " frames ("
                      << static_cast<double>(count) / kFrames << " per frame)";
}

// A pose sized by prepare() (non-RT, at startup) makes even the first frame allocation-free.
TEST(AvatarAlloc, PreparedPoseFirstFrameDoesNotAllocate) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  const auto sk = tpose_skeleton();
  auto r = AvatarRetargeter::create(sk);
  ASSERT_TRUE(r.ok()) << r.message();
  const Motion m = make_motion(sk, 2);
  AvatarPose a, b;
  r->prepare(a);
  r->prepare(b);
  long count = 0;
  {
    AllocationCounter c;
    EXPECT_TRUE(r->from_positions(m.positions[0].data(), a).is_ok());
    EXPECT_TRUE(r->from_rotations(m.rotations[1].data(), m.translations[1].data(), b).is_ok());
    count = c.stop();
  }
  EXPECT_EQ(count, 0);
  EXPECT_EQ(a.local_rotations.size(), static_cast<size_t>(r->num_bones()));
}

// A receiver on 127.0.0.1 (ephemeral port) that the test drains, so sends never hit a full
// socket buffer.
class Receiver {
 public:
  Receiver() {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    sockaddr_in sa{};
    sa.sin_family = AF_INET;
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = fd_ >= 0 && ::bind(fd_, reinterpret_cast<sockaddr*>(&sa), sizeof sa) == 0;
    socklen_t len = sizeof sa;
    ok_ = ok_ && ::getsockname(fd_, reinterpret_cast<sockaddr*>(&sa), &len) == 0;
    port_ = ntohs(sa.sin_port);
  }
  ~Receiver() {
    if (fd_ >= 0) ::close(fd_);
  }
  Receiver(const Receiver&) = delete;
  Receiver& operator=(const Receiver&) = delete;
  bool ok() const { return ok_; }
  int port() const { return port_; }
  // Datagrams read (into a fixed buffer: the drain itself must not allocate).
  long drain() {
    long n = 0;
    while (::recv(fd_, buf_, sizeof buf_, MSG_DONTWAIT) > 0) ++n;
    return n;
  }

 private:
  int fd_ = -1;
  int port_ = 0;
  bool ok_ = false;
  char buf_[65536];
};

// The daemon's tick (robot_path.cpp process() + the Runtime handing the frame to the VMC sink):
// positions -> AvatarPose it keeps -> float rotations back in the model frame -> OutputFrame
// spans -> VmcSink::send(). Also cmd_vmc's path: the pose straight to send_unity().
struct AvatarTick {
  AvatarRetargeter& av;
  AvatarPose pose;
  std::vector<float> rot;
  std::vector<vmc::VmcBone> bones;

  explicit AvatarTick(AvatarRetargeter& a)
      : av(a),
        rot(static_cast<size_t>(a.num_bones()) * 4, 0.f),
        bones(static_cast<size_t>(a.num_bones())) {
    av.prepare(pose);
  }
  bool to_frame(const float* joints, transports::OutputFrame& o) {
    if (!av.from_positions(joints, pose).is_ok()) return false;
    for (size_t b = 0; b < pose.local_rotations.size(); ++b) {
      const Eigen::Quaterniond q = to_unity(pose.local_rotations[b]);
      rot[b * 4 + 0] = static_cast<float>(q.x());
      rot[b * 4 + 1] = static_cast<float>(q.y());
      rot[b * 4 + 2] = static_cast<float>(q.z());
      rot[b * 4 + 3] = static_cast<float>(q.w());
    }
    o.root_position = {joints[3], joints[4], joints[5]};
    o.avatar_bone_names = av.bone_names();
    o.avatar_bone_rotations_xyzw = rot;
    return true;
  }
  void to_unity_bones() {
    for (size_t b = 0; b < bones.size(); ++b) {
      bones[b].name = av.bone_names()[b];
      const Eigen::Vector3d p = b == 0 ? pose.hips_position : pose.local_positions[b];
      const Eigen::Quaterniond& q = pose.local_rotations[b];
      bones[b].position = {static_cast<float>(p.x()), static_cast<float>(p.y()),
                           static_cast<float>(p.z())};
      bones[b].rotation_xyzw = {static_cast<float>(q.x()), static_cast<float>(q.y()),
                                static_cast<float>(q.z()), static_cast<float>(q.w())};
    }
  }
};

struct SinkCase {
  const char* what;
  bool bundle;
  std::size_t max_datagram;
};

TEST(AvatarAlloc, AvatarToVmcSendSteadyStateDoesNotAllocate) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  const auto sk = tpose_skeleton();
  auto r = AvatarRetargeter::create(sk);
  ASSERT_TRUE(r.ok()) << r.message();
  const Motion m = make_motion(sk, kWarmup + kFrames);
  // Default bundles, one datagram per message, and bundles split across datagrams.
  for (const SinkCase sc : {SinkCase{"bundled", true, 1400}, SinkCase{"unbundled", false, 1400},
                            SinkCase{"split bundles", true, 300}}) {
    SCOPED_TRACE(sc.what);
    Receiver rx;
    ASSERT_TRUE(rx.ok());
    vmc::VmcSinkConfig cfg;
    cfg.port = rx.port();
    cfg.bundle = sc.bundle;
    cfg.max_datagram = sc.max_datagram;
    vmc::VmcSink sink(cfg);
    ASSERT_TRUE(sink.open().is_ok());
    AvatarTick tick(*r);
    int not_sent = 0;
    long received = 0;
    // Counted per stage, so a failure names the stage that allocates.
    long in_avatar = 0, in_send = 0, in_send_unity = 0;
    auto run = [&](int f, bool count) {
      auto stage = [&](long& total, auto&& fn) {
        if (!count) return fn();
        AllocationCounter c;
        const bool ok = fn();
        total += c.stop();
        return ok;
      };
      transports::OutputFrame o;
      if (!stage(in_avatar,
                 [&] { return tick.to_frame(m.positions[static_cast<size_t>(f)].data(), o); })) {
        ++not_sent;
        return;
      }
      not_sent +=
          stage(in_send, [&] { return sink.send(o) == transports::SendResult::kSent; }) ? 0 : 1;
      tick.to_unity_bones();
      not_sent +=
          stage(in_send_unity,
                [&] { return sink.send_unity(tick.bones) == transports::SendResult::kSent; })
              ? 0
              : 1;
      received += rx.drain();
    };
    for (int f = 0; f < kWarmup; ++f) run(f, false);
    for (int f = kWarmup; f < kWarmup + kFrames; ++f) run(f, true);
    EXPECT_EQ(not_sent, 0);
    EXPECT_GE(received, 2L * (kWarmup + kFrames));  // the datagrams really went out
    EXPECT_EQ(in_avatar, 0) << "allocations in " << kFrames << " ticks' avatar retarget";
    EXPECT_EQ(in_send, 0) << "allocations in " << kFrames << " VmcSink::send()";
    EXPECT_EQ(in_send_unity, 0) << "allocations in " << kFrames << " VmcSink::send_unity()";
  }
}

// After open() the sink needs no warm-up: the first frame (which resolves the bone offsets)
// already runs in the preallocated buffers.
TEST(AvatarAlloc, VmcFirstSendAfterOpenDoesNotAllocate) {
  if (!kMallocCounting) GTEST_SKIP() << kNoMallocCounter;
  const auto sk = tpose_skeleton();
  auto r = AvatarRetargeter::create(sk);
  ASSERT_TRUE(r.ok()) << r.message();
  const Motion m = make_motion(sk, 1);
  Receiver rx;
  ASSERT_TRUE(rx.ok());
  vmc::VmcSinkConfig cfg;
  cfg.port = rx.port();
  vmc::VmcSink sink(cfg);
  ASSERT_TRUE(sink.open().is_ok());
  AvatarTick tick(*r);
  transports::OutputFrame o;
  long count = 0;
  {
    AllocationCounter c;
    ASSERT_TRUE(tick.to_frame(m.positions[0].data(), o));
    EXPECT_EQ(sink.send(o), transports::SendResult::kSent);
    count = c.stop();
  }
  EXPECT_EQ(count, 0);
  EXPECT_GE(rx.drain(), 1);
}

}  // namespace
}  // namespace anim::avatar
