// A recorded pose stream (motionctl record format: BASE.npy [N, J, 3] + BASE.json with fps and
// joint_names) replayed through G1 retargeting and the safety layer onto a simulated bus, with
// simulated motors answering on another thread.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <thread>

#include "runtime/core/npy.hpp"
#include "tests/retarget/robot/bandai_clip.hpp"
#include "transports/can/pose_replay.hpp"
#include "transports/can/sim_bus.hpp"
#include "transports/can/sim_motor.hpp"

using namespace anim::transports::can;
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
  const std::string rec = std::string(ANIM_BINARY_DIR) + "/tests/transports/can/pose_rec";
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
  const std::string base = std::string(ANIM_BINARY_DIR) + "/tests/transports/can/bad_sidecar";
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
