// A recorded pose stream (motionctl record format: BASE.npy [N, J, 3] + BASE.json with fps and
// joint_names) replayed through G1 retargeting and the safety layer onto a simulated bus, with
// simulated motors answering on another thread.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include "retarget/robot/retargeter.hpp"
#include "runtime/core/npy.hpp"
#include "runtime/robot/pose_replay.hpp"
#include "runtime/safety/fake_gpio.hpp"
#include "tests/retarget/robot/bandai_clip.hpp"
#include "tests/runtime/robot/replay_rig.hpp"
#include "transports/can/sim_bus.hpp"
#include "transports/can/sim_motor.hpp"

using namespace anim::transports::can;
using namespace anim::robot;
using namespace std::chrono_literals;

TEST(PoseReplay, BandaiClipThroughG1RetargetAndSafetyOntoSimMotors) {
  anim::test::Clip clip;
  if (!anim::test::load_bandai("dataset-1_walk_normal_001", clip))
    GTEST_SKIP() << "Bandai data not available";
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("anim_posereplay_" + std::to_string(::getpid())))
          .string();
  std::filesystem::create_directories(dir);
  const std::size_t J = clip.names.size();
  const int frames = std::min(clip.frames, static_cast<int>(clip.fps * 2.0));
  // The recording goes to the build tree (kept: handy for trying `motion replay --retarget`).
  const std::string rec = std::string(ANIM_BINARY_DIR) + "/tests/runtime/robot/pose_rec";
  ASSERT_TRUE(anim::npy::write(rec + ".npy", {frames, static_cast<std::int64_t>(J), 3},
                               clip.positions.data()));
  {
    std::ofstream js(rec + ".json");
    js << "{\"format\":\"flowmotion.stream_record\",\"fps\":" << clip.fps << ",\"joint_names\":[";
    for (std::size_t j = 0; j < J; ++j) js << (j ? "," : "") << "\"" << clip.names[j] << "\"";
    js << "]}\n";
  }
  auto cfg = load_robot_can_config(std::string(ANIM_SOURCE_DIR) + "/config/robots/g1_can.toml");
  ASSERT_TRUE(cfg) << cfg.message();
  const std::string spec = "sim:pose?dir=" + dir;

  auto motor_bus = open_bus(spec);
  ASSERT_TRUE(motor_bus);
  SimMotorGroup motors(*cfg, 0);
  std::atomic<bool> stop{false};
  std::thread motor_thread([&] {
    std::int64_t last = now_mono_ns();
    std::vector<CanFrame> replies;
    while (!stop.load()) {
      (*motor_bus)->wait(1ms);
      const std::int64_t now = now_mono_ns();
      motors.step(static_cast<double>(now - last) * 1e-9);
      last = now;
      CanFrame f, r;
      replies.clear();
      while ((*motor_bus)->receive(f, nullptr))
        if (motors.handle(f, &r)) replies.push_back(r);
      if (!replies.empty()) (*motor_bus)->send(replies);
    }
  });

  PoseReplayOptions o;
  o.base = rec;
  o.retarget_config = std::string(ANIM_SOURCE_DIR) + "/config/robots/g1.toml";
  o.safety_config = std::string(ANIM_SOURCE_DIR) + "/config/safety/default.toml";
  o.bus = spec;
  o.speed = 1.0;
  auto rep = replay_pose_recording(o, *cfg);
  std::this_thread::sleep_for(50ms);
  stop.store(true);
  motor_thread.join();
  ASSERT_TRUE(rep) << rep.message();
  std::uint64_t cmds = 0;
  double worst_rms = 0;
  for (const auto& m : motors.motors()) {
    cmds += m.stats().commands;
    worst_rms = std::max(worst_rms, m.stats().rms_error());
  }
  std::printf(
      "pose replay: %llu frames at %.0f fps x%.1f, %zu/%zu joints mapped, %llu CAN frames, %llu "
      "limited, "
      "motor commands %llu, worst per-joint rms tracking error %.4f rad, safety %s\n",
      static_cast<unsigned long long>(rep->frames), rep->fps, o.speed, rep->mapped_joints,
      rep->robot_joints, static_cast<unsigned long long>(rep->can_frames),
      static_cast<unsigned long long>(rep->frames_limited), static_cast<unsigned long long>(cmds),
      worst_rms, rep->safety_state.c_str());
  EXPECT_EQ(rep->frames, static_cast<std::uint64_t>(frames));
  EXPECT_EQ(rep->retarget_failures, 0u);
  EXPECT_EQ(rep->mapped_joints, 29u);
  EXPECT_EQ(rep->joints_from_feedback, 29u);  // the limiter started where the motors were
  EXPECT_GE(cmds, static_cast<std::uint64_t>(frames - 10) * 29);
  EXPECT_LT(worst_rms, 0.2);
  EXPECT_EQ(rep->safety_state, "running");
  std::filesystem::remove_all(dir);
}

TEST(PoseReplay, BadSidecarsAreRejectedNamingTheFile) {
  const std::string base = std::string(ANIM_BINARY_DIR) + "/tests/runtime/robot/bad_sidecar";
  const RobotCanConfig robot;
  const std::pair<const char*, const char*> cases[] = {
      {"{\"fps\": 30, \"joint_names\": [\"a\",", "parse error"},
      {"[1, 2]", "top level"},
      {"{\"joint_names\": [\"a\"]}", "\"fps\""},
      {"{\"fps\": \"fast\", \"joint_names\": [\"a\"]}", "bad \"fps\""},
      {"{\"fps\": 30, \"joint_names\": \"a\"}", "not an array"},
      {"{\"fps\": 30, \"joint_names\": [1]}", "strings"},
      {"{\"fps\": 30, \"joint_names\": []}", "empty"}};
  for (const auto& [text, want] : cases) {
    std::ofstream(base + ".json") << text;
    PoseReplayOptions o;
    o.base = base;
    auto r = replay_pose_recording(o, robot);
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.message().find("bad_sidecar.json"), std::string::npos) << r.message();
    EXPECT_NE(r.message().find(want), std::string::npos) << text << " -> " << r.message();
  }
}

namespace {

const anim::test::Clip* bandai_clip() {
  static anim::test::Clip clip;
  static const bool ok = anim::test::load_bandai("dataset-1_walk_normal_001", clip);
  return ok ? &clip : nullptr;
}

// The first `frames` frames of the clip as a motionctl recording; returns the base path.
std::string write_recording(const anim::test::Clip& clip, const std::string& dir, int frames) {
  const std::string base = dir + "/rec";
  const std::size_t J = clip.names.size();
  EXPECT_TRUE(anim::npy::write(base + ".npy", {frames, static_cast<std::int64_t>(J), 3},
                               clip.positions.data()));
  std::ofstream js(base + ".json");
  js << "{\"fps\":" << clip.fps << ",\"joint_names\":[";
  for (std::size_t j = 0; j < J; ++j) js << (j ? "," : "") << "\"" << clip.names[j] << "\"";
  js << "]}\n";
  return base;
}

struct PoseReplaySafety : ::testing::Test {
  std::string dir, spec, retarget = std::string(ANIM_SOURCE_DIR) + "/config/robots/g1.toml";
  const anim::test::Clip* clip = nullptr;
  RobotCanConfig cfg;
  std::vector<std::string> urdf_joints;  // in the order the pose replay drives them
  void SetUp() override {
    clip = bandai_clip();
    if (clip == nullptr) GTEST_SKIP() << "Bandai data not available";
    dir = (std::filesystem::temp_directory_path() /
           ("anim_posereplay_safety_" + std::to_string(::getpid())))
              .string();
    std::filesystem::create_directories(dir);
    spec = "sim:pose?dir=" + dir;
    auto c = load_robot_can_config(std::string(ANIM_SOURCE_DIR) + "/config/robots/g1_can.toml");
    ASSERT_TRUE(c) << c.message();
    cfg = *c;
    auto rt = anim::retarget::Retargeter::from_config_file(retarget, clip->names);
    ASSERT_TRUE(rt) << rt.message();
    urdf_joints = (*rt)->model().joint_names();
    ASSERT_GE(urdf_joints.size(), 2u);
  }
  void TearDown() override {
    if (!dir.empty()) std::filesystem::remove_all(dir);
  }
  std::string safety_file(const std::vector<std::string>& order, const std::string& extra) {
    const std::string path = dir + "/safety.toml";
    std::ofstream f(path);
    f << "[safety]\nrate_hz = 30.0\n";
    if (!order.empty()) {
      f << "joint_order = [";
      for (std::size_t j = 0; j < order.size(); ++j)
        f << (j ? ", " : "") << "\"" << order[j] << "\"";
      f << "]\n";
    }
    f << "[safety.default_limits]\nmax_velocity = 10.0\nmax_acceleration = 40.0\n"
         "max_jerk = 800.0\n"
      << extra;
    return path;
  }
  PoseReplayOptions options(const std::string& safety) {
    PoseReplayOptions o;
    o.base = write_recording(*clip, dir, 15);
    o.retarget_config = retarget;
    o.safety_config = safety;
    o.bus = spec;
    return o;
  }
  // Every MIT command frame a bus member received, decoded with its joint's ranges.
  std::vector<MitCommand> commands(CanBus& bus) {
    std::vector<MitCommand> out;
    CanFrame f;
    while (bus.receive(f, nullptr)) {
      const int j = cfg.joint_for_command(0, f.arbitration_id());
      if (j < 0 || as_special(f)) continue;
      if (auto c = decode_command(f, cfg.joints[static_cast<std::size_t>(j)].ranges))
        out.push_back(*c);
    }
    return out;
  }
};

}  // namespace

TEST_F(PoseReplaySafety, JointOrderIsComparedByName) {
  // Same joints, same count, two swapped: each would get the other's limits.
  std::vector<std::string> order = urdf_joints;
  std::swap(order[0], order[1]);
  auto listener = open_bus(spec);
  ASSERT_TRUE(listener);
  auto rep = replay_pose_recording(options(safety_file(order, "")), cfg);
  ASSERT_FALSE(rep) << "replayed with the limits of " << order[0] << " on " << urdf_joints[0];
  EXPECT_NE(rep.message().find("'" + order[0] + "'"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("'" + urdf_joints[0] + "'"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("joint_order"), std::string::npos) << rep.message();
  EXPECT_TRUE(commands(**listener).empty());
  // The URDF's own order is accepted.
  anim::test::MotorRig rig(cfg, spec);
  auto ok = replay_pose_recording(options(safety_file(urdf_joints, "")), cfg);
  EXPECT_TRUE(ok) << ok.message();
}

TEST_F(PoseReplaySafety, RefusesWhenTheEStopGpioCannotBeOpened) {
  auto listener = open_bus(spec);
  ASSERT_TRUE(listener);
  auto rep = replay_pose_recording(
      options(safety_file({},
                          "[safety.gpio]\nenabled = true\nchip = \"anim-test-no-such-chip\"\n"
                          "estop_line = 17\nenable_line = 27\n")),
      cfg);
  ASSERT_FALSE(rep) << "replayed without the configured e-stop";
  EXPECT_NE(rep.message().find("e-stop GPIO"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find("anim-test-no-such-chip"), std::string::npos) << rep.message();
  CanFrame f;
  EXPECT_FALSE((*listener)->receive(f, nullptr)) << "no frame may go out, not even enable";
}

TEST_F(PoseReplaySafety, PressedEStopSendsOnlyDamping) {
  auto listener = open_bus(spec);
  ASSERT_TRUE(listener);
  // [safety.gpio] enabled: the fakes stand in for the GPIO (there is none on this machine).
  auto o = options(safety_file({},
                               "[safety.gpio]\nenabled = true\nestop_line = 17\n"
                               "enable_line = 27\n"));
  anim::safety::FakeEStopInput estop(true);
  anim::safety::FakeEnableOutput enable;
  o.estop = &estop;
  o.enable = &enable;
  anim::test::MotorRig rig(cfg, spec);
  auto rep = replay_pose_recording(o, cfg);
  ASSERT_TRUE(rep) << rep.message();
  EXPECT_EQ(rep->safety_state, "faulted");
  const auto cmds = commands(**listener);
  EXPECT_GE(cmds.size(), 15u * 29u);
  for (const auto& c : cmds) ASSERT_EQ(c.kp, 0.f) << "motion command despite the e-stop";
  EXPECT_GE(estop.reads(), 15);
  EXPECT_FALSE(enable.level());
}

TEST_F(PoseReplaySafety, SilentMotorsAreRefusedNotStartedFromTheFile) {
  // No motors answer: their positions are unknown, and starting from the recording's first
  // pose would command a step on a real robot.
  auto listener = open_bus(spec);
  ASSERT_TRUE(listener);
  auto rep = replay_pose_recording(options(safety_file({}, "")), cfg);
  ASSERT_FALSE(rep) << "replayed onto motors that never reported a position";
  EXPECT_NE(rep.message().find("no feedback"), std::string::npos) << rep.message();
  EXPECT_NE(rep.message().find(urdf_joints[0]), std::string::npos) << rep.message();
  for (const auto& c : commands(**listener)) ASSERT_EQ(c.kp, 0.f) << "a position was commanded";
}
