// The CAN Sink against simulated motors on a simulated bus, all in-process.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <thread>

#include "transports/can/can_sink.hpp"
#include "transports/can/sim_bus.hpp"
#include "transports/can/sim_motor.hpp"

using namespace anim::transports;
using namespace anim::transports::can;
using namespace std::chrono_literals;

namespace {
struct CanSinkTest : ::testing::Test {
  std::string dir;
  std::string spec;
  RobotCanConfig cfg;
  void SetUp() override {
    dir = (std::filesystem::temp_directory_path() / ("anim_cansink_" + std::to_string(::getpid())))
              .string();
    std::filesystem::create_directories(dir);
    spec = "sim:sink?dir=" + dir;
    auto c = parse_robot_can_config(R"(
protocol = "cubemars"
damping_kd = 0.7
[buses]
main = "sim:unused"
[[joints]]
name = "a"
id = 1
kp = 30
kd = 1
[[joints]]
name = "b"
id = 2
kp = 40
kd = 2
sign = -1
[[joints]]
name = "c"
id = 3
kp = 50
kd = 3
t = 10
)",
                                    "test.toml");
    ASSERT_TRUE(c) << c.message();
    cfg = *c;
  }
  void TearDown() override { std::filesystem::remove_all(dir); }

  // An open sink recording to rec with the log capped at max_bytes; null (the failure already
  // reported) if it cannot be made or opened, so callers can ASSERT on it.
  std::unique_ptr<CanSink> open_capped_recorder(const std::string& rec, std::uint64_t max_bytes) {
    CanSinkOptions o{cfg, {{"", spec}}, rec};
    o.record_max_bytes = max_bytes;
    auto sink = make_can_sink(std::move(o));
    if (!sink) {
      ADD_FAILURE() << sink.message();
      return nullptr;
    }
    if (!(*sink)->open()) {
      ADD_FAILURE() << "open";
      return nullptr;
    }
    return std::move(*sink);
  }

  // Motor-side bus member: receive everything pending, answer, return the frames.
  std::vector<CanFrame> serve(SimBus& bus, SimMotorGroup& motors, std::size_t expect) {
    std::vector<CanFrame> got, replies;
    for (int i = 0; i < 2000 && got.size() < expect; ++i) {
      CanFrame f;
      while (bus.receive(f, nullptr)) {
        got.push_back(f);
        CanFrame r;
        if (motors.handle(f, &r)) replies.push_back(r);
      }
      if (got.size() < expect) bus.wait(1ms);
    }
    bus.send(replies);
    return got;
  }
};
}  // namespace

TEST_F(CanSinkTest, MapsJointsByNameEnablesDampsAndDisables) {
  auto motors_bus = open_bus(spec);
  ASSERT_TRUE(motors_bus) << motors_bus.message();
  auto* mb = static_cast<SimBus*>(motors_bus->get());
  SimMotorGroup motors(cfg, 0);

  const std::string rec = dir + "/sink.log";
  auto sink = make_can_sink({cfg, {{"main", spec}}, rec});
  ASSERT_TRUE(sink);
  Sink& s = **sink;
  EXPECT_EQ(s.send(OutputFrame{}), SendResult::kClosed);
  ASSERT_TRUE(s.open()) << "open";
  EXPECT_EQ(s.name(), "can:" + spec);
  auto enable = serve(*mb, motors, 3);
  ASSERT_EQ(enable.size(), 3u);
  for (const auto& f : enable) EXPECT_EQ(as_special(f), MitSpecial::kEnter);

  // The frame's joint order differs from the config and has an extra joint the CAN map lacks.
  const std::vector<std::string> names{"c", "extra", "b", "a"};
  const std::vector<float> pos{0.3f, 9.f, 0.2f, 0.1f}, vel{0.f, 0.f, 1.f, 0.f};
  OutputFrame f;
  f.robot_joint_names = names;
  f.robot_position = pos;
  f.robot_velocity = vel;
  EXPECT_EQ(s.send(f), SendResult::kSent);
  auto cmds = serve(*mb, motors, 3);
  ASSERT_EQ(cmds.size(), 3u);
  auto find = [&](std::uint32_t id) {
    for (const auto& c : cmds)
      if (c.id == id) return *decode_command(c, cfg.joints[id - 1].ranges);
    ADD_FAILURE() << "no frame for id " << id;
    return MitCommand{};
  };
  const float qp = quantum(-12.5f, 12.5f, 16) * 1.01f;
  EXPECT_NEAR(find(1).p, 0.1f, qp);
  EXPECT_NEAR(find(1).kp, 30.f, 0.2f);
  EXPECT_NEAR(find(2).p, -0.2f, qp);  // sign = -1
  EXPECT_NEAR(find(2).v, -1.f, 0.03f);
  EXPECT_NEAR(find(3).p, 0.3f, qp);
  EXPECT_NEAR(find(3).kd, 3.f, 0.01f);

  // Replies flow back as joint-frame feedback.
  for (int i = 0; i < 200 && (*sink)->replies() < 6; ++i) {
    s.poll();
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ((*sink)->replies(), 6u);  // 3 enable replies + 3 command replies
  EXPECT_GT((*sink)->feedback(0).t_mono_ns.load(), 0);

  // Out-of-range target saturates (reported) and NaN becomes damping.
  const std::vector<float> bad{50.f, 0.f, NAN, 0.f};
  f.robot_position = bad;
  EXPECT_EQ(s.send(f), SendResult::kSent);
  cmds = serve(*mb, motors, 3);
  EXPECT_EQ((*sink)->saturations(2), 1u);
  EXPECT_EQ((*sink)->nonfinite_targets(), 1u);
  EXPECT_NEAR(find(2).kp, 0.f, 1e-6);
  EXPECT_NEAR(find(2).kd, 0.7f, 0.01f);

  // E-stop: damping on every motor regardless of the targets.
  f.robot_position = pos;
  f.flags = kFlagEstop;
  EXPECT_EQ(s.send(f), SendResult::kSent);
  cmds = serve(*mb, motors, 3);
  ASSERT_EQ(cmds.size(), 3u);
  for (std::uint32_t id = 1; id <= 3; ++id) {
    EXPECT_NEAR(find(id).kp, 0.f, 1e-6);
    EXPECT_NEAR(find(id).kd, 0.7f, 0.01f);
    EXPECT_NEAR(find(id).t_ff, 0.f, 0.01f);
  }
  // Nothing for this sink in the frame.
  EXPECT_EQ(s.send(OutputFrame{}), SendResult::kSkipped);

  s.close();
  auto bye = serve(*mb, motors, 3);
  ASSERT_EQ(bye.size(), 3u);
  for (const auto& b : bye) EXPECT_EQ(as_special(b), MitSpecial::kExit);
  const auto st = s.stats();
  EXPECT_EQ(st.frames_sent, 3u);
  EXPECT_EQ(st.frames_skipped, 1u);
  EXPECT_EQ(st.messages_sent, 15u);
  auto log = read_candump_file(rec);
  ASSERT_TRUE(log) << log.message();
  EXPECT_EQ(log->size(), 15u);
  EXPECT_EQ((*log)[0].iface, "sink");
}

TEST_F(CanSinkTest, DisableOnEstopSendsExitOnceThenReenables) {
  cfg.estop = EstopAction::kDisable;
  auto motors_bus = open_bus(spec);
  ASSERT_TRUE(motors_bus);
  auto* mb = static_cast<SimBus*>(motors_bus->get());
  SimMotorGroup motors(cfg, 0);
  auto sink = make_can_sink({cfg, {{"", spec}}, ""});
  ASSERT_TRUE((*sink)->open());
  serve(*mb, motors, 3);
  const std::vector<std::string> names{"a", "b", "c"};
  const std::vector<float> pos{0.f, 0.f, 0.f};
  OutputFrame f;
  f.robot_joint_names = names;
  f.robot_position = pos;
  f.flags = kFlagEstop;
  EXPECT_EQ((*sink)->send(f), SendResult::kSent);
  EXPECT_EQ((*sink)->send(f), SendResult::kSkipped);
  auto got = serve(*mb, motors, 3);
  ASSERT_EQ(got.size(), 3u);
  for (const auto& g : got) EXPECT_EQ(as_special(g), MitSpecial::kExit);
  for (const auto& m : motors.motors()) EXPECT_FALSE(m.enabled());
  f.flags = 0;
  EXPECT_EQ((*sink)->send(f), SendResult::kSent);
  got = serve(*mb, motors, 6);  // FC x3 then commands x3
  ASSERT_EQ(got.size(), 6u);
  EXPECT_EQ(as_special(got[0]), MitSpecial::kEnter);
  EXPECT_FALSE(as_special(got[5]));
  for (const auto& m : motors.motors()) EXPECT_TRUE(m.enabled());
}

namespace {
OutputFrame abc_frame(const std::vector<std::string>& names, const std::vector<float>& pos) {
  OutputFrame f;
  f.robot_joint_names = names;
  f.robot_position = pos;
  return f;
}
}  // namespace

// Write errors that mean the interface is gone (USB-CAN adapter re-enumerated: ENODEV) were
// only counted as drops and `healthy` only tracked bus-off, so status said all was well while
// no motor got a frame.
TEST_F(CanSinkTest, AVanishedInterfaceMarksTheSinkUnhealthyWithAReason) {
  auto motors_bus = open_bus(spec);
  ASSERT_TRUE(motors_bus);
  auto sink = make_can_sink({cfg, {{"", spec}}, ""});
  ASSERT_TRUE(sink);
  CanSink& s = **sink;
  ASSERT_TRUE(s.open());
  const std::vector<std::string> names{"a", "b", "c"};
  const std::vector<float> pos{0.f, 0.f, 0.f};
  const OutputFrame f = abc_frame(names, pos);
  EXPECT_EQ(s.send(f), SendResult::kSent);
  s.poll();
  EXPECT_TRUE(s.stats().healthy);
  EXPECT_EQ(s.stats().detail, "ok");

  auto* bus = dynamic_cast<SimBus*>(s.bus(0));
  ASSERT_NE(bus, nullptr);
  bus->inject_link_error(ENODEV);
  EXPECT_EQ(s.send(f), SendResult::kError);
  for (int k = 0; k < 2; ++k) {  // poll() must not declare it healthy again
    const SinkStats st = s.stats();
    EXPECT_FALSE(st.healthy);
    EXPECT_EQ(st.last_errno, ENODEV);
    EXPECT_EQ(s.link_error(), ENODEV);
    EXPECT_NE(st.detail.find("link lost on " + spec), std::string::npos) << st.detail;
    EXPECT_NE(st.detail.find("ENODEV"), std::string::npos) << st.detail;
    s.poll();
  }
  EXPECT_GE(s.stats().errors, 1u);

  // Back (e.g. `ip link set can0 up` after ENETDOWN): healthy once frames go out again.
  bus->inject_link_error(0);
  EXPECT_EQ(s.send(f), SendResult::kSent);
  EXPECT_TRUE(s.stats().healthy);
  EXPECT_EQ(s.link_error(), 0);
  s.close();
}

// A reply's error field was stored and nothing looked at it. The sink now counts the replies
// that report a motor fault per joint (the robot path faults the layer on a new one), also when
// a later reply no longer says so.
TEST_F(CanSinkTest, CountsRepliesThatReportAMotorFault) {
  auto motors_bus = open_bus(spec);
  ASSERT_TRUE(motors_bus);
  auto* mb = static_cast<SimBus*>(motors_bus->get());
  SimMotorGroup motors(cfg, 0);
  auto sink = make_can_sink({cfg, {{"", spec}}, ""});
  ASSERT_TRUE(sink);
  CanSink& s = **sink;
  ASSERT_TRUE(s.open());
  serve(*mb, motors, 3);  // enable frames
  const std::vector<std::string> names{"a", "b", "c"};
  const std::vector<float> pos{0.f, 0.f, 0.f};
  const OutputFrame f = abc_frame(names, pos);
  auto exchange = [&](std::uint64_t want_replies) {
    EXPECT_EQ(s.send(f), SendResult::kSent);
    serve(*mb, motors, 3);
    for (int i = 0; i < 200 && s.replies() < want_replies; ++i) {
      s.poll();
      std::this_thread::sleep_for(1ms);
    }
    EXPECT_EQ(s.replies(), want_replies);
  };
  exchange(6);  // replies to the enable frames and to the first commands
  for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(s.feedback(j).fault_replies.load(), 0u) << j;

  motors.motors()[1].inject_error(2);  // over-current
  exchange(9);
  EXPECT_EQ(s.feedback(1).error.load(), 2);
  EXPECT_EQ(s.feedback(1).fault_replies.load(), 1u);
  EXPECT_EQ(s.feedback(1).fault_code.load(), 2);
  EXPECT_EQ(s.feedback(0).fault_replies.load(), 0u);
  EXPECT_EQ(s.feedback(2).fault_replies.load(), 0u);

  motors.motors()[1].inject_error(std::nullopt);
  exchange(12);
  EXPECT_EQ(s.feedback(1).error.load(), 0);
  EXPECT_EQ(s.feedback(1).fault_replies.load(), 1u);  // the count keeps the fault that was
  s.close();
}

// The [can] record log grew without limit; with a cap it rotates to PATH.prev.
TEST_F(CanSinkTest, RecordLogIsCappedAndRotated) {
  auto motors_bus = open_bus(spec);
  ASSERT_TRUE(motors_bus);
  const std::string rec = dir + "/cap.log";
  const auto sink = open_capped_recorder(rec, 400);  // about 9 lines
  ASSERT_TRUE(sink);
  CanSink& s = *sink;
  const std::vector<std::string> names{"a", "b", "c"};
  const std::vector<float> pos{0.f, 0.f, 0.f};
  for (int i = 0; i < 20; ++i) EXPECT_EQ(s.send(abc_frame(names, pos)), SendResult::kSent);
  s.close();  // 3 enable + 60 command + 3 disable frames
  EXPECT_NE(s.record_detail().find("rotation(s)"), std::string::npos) << s.record_detail();
  EXPECT_EQ(s.stats().detail.find("recording failed"), std::string::npos) << s.stats().detail;
  EXPECT_LE(std::filesystem::file_size(rec), 400u);
  EXPECT_LE(std::filesystem::file_size(rec + ".prev"), 400u);
  auto cur = read_candump_file(rec);
  auto old = read_candump_file(rec + ".prev");
  ASSERT_TRUE(cur) << cur.message();
  ASSERT_TRUE(old) << old.message();
  EXPECT_GT(old->size(), 5u);
  EXPECT_EQ(as_special(cur->back().frame), MitSpecial::kExit);  // the newest lines are in PATH
}

// A recording that cannot rotate is reported and stops; the motors keep getting their frames.
// SIGHUP's reopen tries again once the operator has fixed it.
TEST_F(CanSinkTest, AFailedRotationIsReportedAndNeverStopsTheRobot) {
  auto motors_bus = open_bus(spec);
  ASSERT_TRUE(motors_bus);
  const std::string rec = dir + "/stuck.log";
  std::filesystem::create_directories(rec + ".prev/keep");  // a directory cannot be replaced
  const auto sink = open_capped_recorder(rec, 200);
  ASSERT_TRUE(sink);
  CanSink& s = *sink;
  const std::vector<std::string> names{"a", "b", "c"};
  const std::vector<float> pos{0.f, 0.f, 0.f};
  for (int i = 0; i < 10; ++i) EXPECT_EQ(s.send(abc_frame(names, pos)), SendResult::kSent);
  ASSERT_TRUE(s.sync_record());  // the log is written by its own thread
  SinkStats st = s.stats();
  EXPECT_TRUE(st.healthy) << "the recording is not the link";
  EXPECT_NE(st.detail.find("recording failed"), std::string::npos) << st.detail;
  EXPECT_NE(st.detail.find("cannot rotate to '" + rec + ".prev'"), std::string::npos) << st.detail;
  EXPECT_LE(std::filesystem::file_size(rec), 200u);

  std::filesystem::remove_all(rec + ".prev");
  s.request_record_reopen();
  EXPECT_EQ(s.send(abc_frame(names, pos)), SendResult::kSent);
  ASSERT_TRUE(s.sync_record());
  EXPECT_NE(s.record_detail().find("ok, 1 rotation(s)"), std::string::npos) << s.record_detail();
  EXPECT_TRUE(std::filesystem::exists(rec + ".prev"));
  s.close();
}
