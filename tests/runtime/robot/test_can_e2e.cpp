// End to end on the robot path without hardware: trajectory -> safety layer -> CanSink (MIT
// frames) -> simulated bus -> `simmotors` process, with the bus recorded to a candump log; then
// the recording is replayed (through safety again) onto a second bus with fresh motors.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "runtime/robot/can_replay.hpp"
#include "runtime/safety/safety_layer.hpp"
#include "transports/can/can_sink.hpp"
#include "transports/can/sim_bus.hpp"

using namespace anim::transports;
using namespace anim::transports::can;
using namespace anim::robot;
using namespace std::chrono_literals;

namespace {
const std::string kSrc = ANIM_SOURCE_DIR;
const std::string kCanCfg = kSrc + "/config/robots/default_humanoid_can.toml";
const std::string kUrdf = kSrc + "/config/robots/default_humanoid.urdf";
const std::string kSafety = kSrc + "/config/safety/default.toml";
const std::string kSimmotors = std::string(ANIM_BINARY_DIR) + "/runtime/app/simmotors/simmotors";

pid_t spawn_simmotors(const std::string& spec, const std::string& summary, double duration) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string d = std::to_string(duration);
    ::execl(kSimmotors.c_str(), "simmotors", "--config", kCanCfg.c_str(), "--bus", spec.c_str(),
            "--duration", d.c_str(), "--summary", summary.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  return pid;
}

bool wait_for_peers(SimBus& b, std::size_t n) {
  for (int i = 0; i < 500; ++i) {
    if (b.peer_count() >= n) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

// Parses "key=value" from simmotors' summary line.
double summary_value(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line))
    if (line.rfind("simmotors: summary", 0) == 0) last = line;
  const auto p = last.find(key + "=");
  if (p == std::string::npos) return NAN;
  return std::stod(last.substr(p + key.size() + 1));
}

anim::Result<anim::safety::SafetyParams> safety_params(const RobotCanConfig& cfg) {
  std::vector<std::string> names;
  for (const auto& j : cfg.joints) names.push_back(j.name);
  auto urdf = anim::safety::limits_from_urdf_file(kUrdf, names);
  if (!urdf) return urdf.status();
  return anim::safety::load_safety_config(kSafety, *urdf);
}
}  // namespace

TEST(CanEndToEnd, SafetyToSimMotorsRecordAndReplay) {
  if (!std::filesystem::exists(kSimmotors)) GTEST_SKIP() << "simmotors not built: " << kSimmotors;
  const std::string dir =
      (std::filesystem::temp_directory_path() / ("anim_cane2e_" + std::to_string(::getpid())))
          .string();
  std::filesystem::create_directories(dir);
  const std::string spec = "sim:e2e?dir=" + dir, spec2 = "sim:e2e2?dir=" + dir;
  auto cfg = load_robot_can_config(kCanCfg);
  ASSERT_TRUE(cfg) << cfg.message();
  auto params = safety_params(*cfg);
  ASSERT_TRUE(params) << params.message();
  const std::size_t n = cfg->joints.size();

  // Recorder + motors attach first so they see the enable frames.
  SimBusOptions ro;
  ro.name = "e2e";
  ro.dir = dir;
  auto rec_bus = SimBus::open(ro);
  ASSERT_TRUE(rec_bus);
  const std::string summary1 = dir + "/summary1.txt";
  const pid_t motors = spawn_simmotors(spec, summary1, 4.0);
  ASSERT_GT(motors, 0);
  ASSERT_TRUE(wait_for_peers(**rec_bus, 1)) << "simmotors did not attach";

  const std::string log_path = dir + "/run.log";
  CandumpWriter rec;
  ASSERT_TRUE(rec.open(log_path));
  auto drain_recorder = [&] {
    CanFrame f;
    RxMeta m;
    while ((*rec_bus)->receive(f, &m)) rec.write(m.t_wall_ns, "e2e", f);
  };

  anim::safety::SafetyLayer safety;
  ASSERT_TRUE(safety.configure(*params));
  ASSERT_EQ(safety.size(), n);
  std::vector<double> zero(n, 0.0);
  ASSERT_TRUE(safety.set_positions(zero));
  safety.request_enable();

  auto sink = make_can_sink({*cfg, {{"main", spec}}, ""});
  ASSERT_TRUE(sink);
  ASSERT_TRUE((*sink)->open());
  std::vector<std::string> names;
  for (const auto& j : cfg->joints) names.push_back(j.name);
  std::vector<float> targets(n), pos(n), vel(n);
  const double dt = 1.0 / params->rate_hz;
  const int frames = static_cast<int>(2.5 / dt);
  const std::int64_t start = now_mono_ns();
  for (int k = 0; k < frames; ++k) {
    const double t = k * dt;
    for (std::size_t j = 0; j < n; ++j) {
      const auto& l = params->joints[j];
      const double dir_j = l.max_position > 0.3 ? 1.0 : -1.0;
      targets[j] = static_cast<float>(
          dir_j * 0.2 * (1.0 - std::cos(2.0 * M_PI * 0.5 * t + 0.1 * static_cast<double>(j))));
    }
    const auto out = safety.update(targets.data(), n, t);
    OutputFrame f;
    f.seq = static_cast<std::uint64_t>(k);
    f.t_mono_ns = now_mono_ns();
    for (std::size_t j = 0; j < n; ++j) {
      pos[j] = static_cast<float>(out.positions[j]);
      vel[j] = static_cast<float>(out.velocities[j]);
    }
    f.flags = out.motors_enabled() ? std::uint32_t{0} : std::uint32_t{kFlagEstop};
    f.robot_joint_names = names;
    f.robot_position = pos;
    f.robot_velocity = vel;
    EXPECT_NE((*sink)->send(f), SendResult::kError);
    (*sink)->poll();
    drain_recorder();
    const std::int64_t next = start + static_cast<std::int64_t>((k + 1) * dt * 1e9);
    while (now_mono_ns() < next) {
      (*rec_bus)->wait(1ms);
      drain_recorder();
    }
  }
  for (int i = 0; i < 50; ++i) {
    (*sink)->poll();
    drain_recorder();
    std::this_thread::sleep_for(2ms);
  }
  const auto replies = (*sink)->replies();
  (*sink)->close();
  std::this_thread::sleep_for(20ms);
  drain_recorder();
  rec.close();
  ::kill(motors, SIGTERM);
  int st = 0;
  ::waitpid(motors, &st, 0);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << "simmotors exit " << st;

  // Every command was answered by a simulated motor, and the motors tracked the trajectory.
  EXPECT_GE(replies, static_cast<std::uint64_t>(frames - 5) * n);
  const double cmds = summary_value(summary1, "commands");
  const double rms = summary_value(summary1, "mean_rms_error_rad");
  const double maxe = summary_value(summary1, "max_error_rad");
  std::printf(
      "e2e live: %d frames x %zu joints, replies %llu, motor commands %.0f, mean rms tracking "
      "error %.4f rad, max %.4f rad\n",
      frames, n, static_cast<unsigned long long>(replies), cmds, rms, maxe);
  EXPECT_GE(cmds, (frames - 10) * static_cast<double>(n));
  // The trajectory spans 0..0.4 rad; a wrong mapping, sign or dead motor gives an RMS error of
  // ~0.15-0.3 rad. Bounds leave room for the CI VM's scheduling stalls (commands arriving in
  // bursts inflate the error measured at command receipt).
  EXPECT_LT(rms, 0.08);
  EXPECT_LT(maxe, 0.5);

  // The recording holds commands and replies and parses back.
  auto log = read_candump_file(log_path);
  ASSERT_TRUE(log) << log.message();
  EXPECT_GE(log->size(), static_cast<std::size_t>(2 * frames) * n);

  // Replay the recording onto a second bus with fresh motors, through a fresh safety layer.
  const std::string summary2 = dir + "/summary2.txt";
  SimBusOptions ro2;
  ro2.name = "e2e2";
  ro2.dir = dir;
  auto probe = SimBus::open(ro2);
  ASSERT_TRUE(probe);
  const pid_t motors2 = spawn_simmotors(spec2, summary2, 5.0);
  ASSERT_TRUE(wait_for_peers(**probe, 1));
  probe->reset();
  anim::safety::SafetyLayer safety2;
  auto p2 = *params;
  p2.rate_hz = command_rate_hz(*log, *cfg);
  ASSERT_NEAR(p2.rate_hz, params->rate_hz, 2.0);
  ASSERT_TRUE(safety2.configure(p2));
  ReplayOptions o;
  o.to = spec2;
  o.robot = &*cfg;
  o.safety = &safety2;
  auto rep = replay_log(*log, o);
  ASSERT_TRUE(rep) << rep.message();
  std::this_thread::sleep_for(50ms);
  ::kill(motors2, SIGTERM);
  ::waitpid(motors2, &st, 0);
  const double cmds2 = summary_value(summary2, "commands");
  const double rms2 = summary_value(summary2, "mean_rms_error_rad");
  std::printf(
      "e2e replay: %llu frames sent, %llu filtered (replies), %llu cycles, motor commands %.0f, "
      "mean rms tracking error %.4f rad\n",
      static_cast<unsigned long long>(rep->frames_sent),
      static_cast<unsigned long long>(rep->frames_filtered),
      static_cast<unsigned long long>(rep->cycles), cmds2, rms2);
  EXPECT_GE(rep->frames_filtered, static_cast<std::uint64_t>(frames - 5) * n);  // recorded replies
  EXPECT_GE(cmds2, (frames - 20) * static_cast<double>(n));
  EXPECT_LT(rms2, 0.08);
  std::filesystem::remove_all(dir);
}
