#pragma once
// A daemon Runtime with the whole robot path on, for tests and the tick benchmark: the fake
// generator, retargeting onto the default humanoid, the safety layer (fake e-stop), the CAN sink
// on a private simulated bus (recording on) with simulated motors answering from their own
// thread, the VMC sink (UDP to a local port nobody reads) and optionally the viewer's ring.
// Nothing ticks it: the caller drives the tick (and chooses who generates).
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/engine/config.hpp"
#include "runtime/engine/runtime.hpp"
#include "transports/can/bus.hpp"
#include "transports/can/can_config.hpp"
#include "transports/can/sim_motor.hpp"

namespace anim::test {

class RobotRuntimeRig {
 public:
  struct Options {
    double rate_hz = 200;
    bool viewer = false;
    bool vmc = true;
    bool realtime = false;    // [publish] realtime: SCHED_FIFO for TickLoop and the PUB sender
    std::string tag = "rig";  // names the bus and the scratch directory
  };

  // `src`: the source tree (config/robots, config/safety).
  Status setup(const std::string& src, const Options& o) {
    namespace fs = std::filesystem;
    dir_ =
        (fs::temp_directory_path() / ("anim-" + o.tag + "-" + std::to_string(::getpid()))).string();
    fs::create_directories(dir_);
    const std::string can_cfg = src + "/config/robots/default_humanoid_can.toml";
    const std::string retarget = dir_ + "/retarget.toml";
    if (Status st = toe_less_retarget(src + "/config/robots/default_humanoid.toml",
                                      src + "/config/robots/default_humanoid.urdf", retarget);
        !st)
      return st;
    auto cfg = transports::can::load_robot_can_config(can_cfg);
    if (!cfg) return cfg.status();
    const std::string bus = "sim:" + o.tag + "-" + std::to_string(::getpid());
    // The motor side joins the bus first so it sees the sink's first frames.
    auto b = transports::can::open_bus(bus);
    if (!b) return b.status();
    motor_bus_ = std::move(*b);
    motors_ = std::make_unique<transports::can::SimMotorGroup>(*cfg, 0);

    auto p = engine::default_params();
    p.model.fake = true;
    p.stream.idle_text = "respond";
    p.pub.endpoint = "ipc://" + dir_ + "/pose";
    p.publish.rate_hz = o.rate_hz;
    p.publish.realtime = o.realtime;
    p.robot.retarget = retarget;
    p.robot.safety = src + "/config/safety/default.toml";
    p.robot.estop = "fake";
    p.robot.can = true;
    p.robot.can_robot = can_cfg;
    p.robot.can_bus = bus;
    p.robot.can_record = dir_ + "/robot.log";
    p.robot.vmc = o.vmc;
    p.robot.vmc_port = 40000 + static_cast<int>(::getpid() % 20000);
    p.viewer.enabled = o.viewer;
    p.viewer.port = 0;
    auto r = engine::Runtime::create(p);
    if (!r) return r.status();
    rt_ = std::move(*r);
    motor_th_ = std::thread([this] { pump_motors(); });
    return Status::ok();
  }

  // A thread that runs the stream core's cycles the way the generator worker does (for callers
  // that tick without activate()).
  void start_generating() {
    gen_th_ = std::thread([this] {
      while (!stop_.load()) {
        rt_->core().cycle();
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
      }
    });
  }

  engine::Runtime& runtime() { return *rt_; }
  const std::string& dir() const { return dir_; }

  // Stops the helper threads and destroys the runtime (sinks closed) before the bus goes.
  void shutdown() {
    stop_ = true;
    if (gen_th_.joinable()) gen_th_.join();
    if (motor_th_.joinable()) motor_th_.join();
    rt_.reset();
    motor_bus_.reset();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
    dir_.clear();
  }
  ~RobotRuntimeRig() { shutdown(); }

 private:
  // The fake generator's stick figure has no toes: the default mapping without the foot-pitch
  // orientation tasks, with the URDF path made absolute (as tests/integration/run_robot_e2e.sh).
  static Status toe_less_retarget(const std::string& in, const std::string& urdf,
                                  const std::string& out) {
    std::ifstream f(in);
    if (!f) return error(Errc::kNotFound, in + ": cannot read");
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string text = ss.str(), sep = "[[task]]";
    std::vector<std::string> chunks;
    for (size_t a = 0;;) {
      const size_t b = text.find(sep, a);
      chunks.push_back(text.substr(a, b == std::string::npos ? std::string::npos : b - a));
      if (b == std::string::npos) break;
      a = b + sep.size();
    }
    const std::string rel = "urdf = \"default_humanoid.urdf\"";
    if (const size_t k = chunks[0].find(rel); k != std::string::npos)
      chunks[0].replace(k, rel.size(), "urdf = \"" + urdf + "\"");
    std::ofstream o(out);
    for (size_t i = 0; i < chunks.size(); ++i) {
      std::string c = chunks[i];
      if (i > 0 && c.find("Toes_") != std::string::npos) {
        c = c.substr(0, c.find("[task.orientation]"));
        std::string kept, line;
        std::istringstream ls(c);
        while (std::getline(ls, line))
          if (line.rfind("orientation_weight", 0) != 0) kept += line + "\n";
        c = kept;
      }
      o << (i > 0 ? sep : "") << c;
    }
    return o ? Status::ok() : error(Errc::kInternal, out + ": cannot write");
  }

  // The motors' side of the bus (what simmotors does): physics, then a reply per command.
  void pump_motors() {
    transports::can::CanFrame f, reply;
    std::vector<transports::can::CanFrame> replies;
    auto last = std::chrono::steady_clock::now();
    while (!stop_.load()) {
      const auto now = std::chrono::steady_clock::now();
      motors_->step(std::chrono::duration<double>(now - last).count());
      last = now;
      replies.clear();
      while (motor_bus_->receive(f, nullptr))
        if (motors_->handle(f, &reply)) replies.push_back(reply);
      if (!replies.empty()) motor_bus_->send(replies);
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
  }

  std::string dir_;
  std::unique_ptr<transports::can::CanBus> motor_bus_;
  std::unique_ptr<transports::can::SimMotorGroup> motors_;
  std::unique_ptr<engine::Runtime> rt_;
  std::thread motor_th_, gen_th_;
  std::atomic<bool> stop_{false};
};

}  // namespace anim::test
