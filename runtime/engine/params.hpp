#pragma once
// Everything the streaming runtime can be configured with. Every field has a default; the
// TOML config (config/motiond.toml, see config.hpp) only overrides.
#include <string>

#include "runtime/engine/host_tuning.hpp"
#include "runtime/stream/publisher.hpp"
#include "runtime/stream/stream_core.hpp"
#include "transports/foxglove/viewer.hpp"
#include "transports/zmq/command_server.hpp"
#include "transports/zmq/pose_sink.hpp"

namespace anim::engine {

struct ModelParams {
  // FlowMDM bundle directory (models/default). motiond resolves a relative path against the
  // working directory, then the config file's directory's parent (the repo), then the source
  // tree it was built from.
  std::string bundle = "models/default";
  bool fake = false;                     // synthetic generator instead of the model (tests)
  double fake_delay_ms_per_frame = 0.0;  // simulated cost of the fake
  int torch_threads = 1;                 // LibTorch intra-op threads (generator thread)
  // Where the model samples: "cpu" | "cuda" | "cuda:N" (checked when the model loads: a CUDA
  // device needs a CUDA build of LibTorch). The publisher thread never touches torch either way.
  std::string device = "cpu";
  double guidance = 1.5;  // CFG scale for the streaming sampler
  double eta = -1;        // sampler stochasticity 0..1; < 0: the bundle's
  int bpe_denoising_step = 125;
  int attention_window = -1;        // narrowed attention window; < 0: the bundle's
  int attention_window_min_t = -1;  // its lowest t; < 0: the bundle's
  int attention_full_zone = -1;     // full horizon near boundaries; < 0: the bundle's
  double jump_guard_speed = -1;     // m/s, one-frame steps above are spread (0 off); < 0: bundle's
  std::string decode;               // features -> joints: "ric" | "fk" | "fused"; "": the bundle's
};

// The robot/avatar path (robot_path.hpp). Off unless [robot] retarget, [can] or [vmc] is set.
// Relative paths resolve like the model bundle (repo/prefix, then the working directory).
struct RobotPathParams {
  std::string retarget;  // [robot] retarget: retarget config, e.g. config/robots/g1.toml
  std::string urdf;      // [robot] urdf: optional override of the config's URDF
  std::string safety = "config/safety/default.toml";  // [safety] config: [safety] TOML
  std::string estop = "none";  // [safety] estop: none | fake | gpio (the file's [safety.gpio])
  bool can = false;            // [can] enabled
  std::string can_robot;       // [can] robot: robot CAN config (ids, ranges)
  std::string can_bus;         // [can] bus: overrides the first bus, sim:NAME / socketcan:can0
  std::string can_record;      // [can] record: candump log of every frame sent
  // [can] record_max_mb: rotate the record log to PATH.prev past this size (0 = unlimited); about
  // 4 h of a 29-joint robot at 50 Hz (transports::can::kDefaultRecordMaxMb).
  int can_record_max_mb = 1024;
  // [can] feedback_timeout_ms: while the motors are enabled, a CAN joint silent this long faults
  // the safety layer (0 = off; -1 = 200 ms, or 3 frames of the publish rate if longer). Motors
  // answer every command within a millisecond or two, so 10 frames at 50 Hz is a dead link or
  // motor, not jitter. An explicit value under 3 frames is refused.
  int can_feedback_timeout_ms = -1;
  bool vmc = false;  // [vmc] enabled
  std::string vmc_host = "127.0.0.1";
  int vmc_port = 39539;
  std::string topic_joints = "joints";  // [zmq] topic_joints
  std::string topic_avatar = "avatar";  // reserved (bones go to VMC only for now)
  bool enabled() const { return !retarget.empty() || vmc; }
};

struct RuntimeParams {
  ModelParams model;
  RobotPathParams robot;
  stream::StreamParams stream;
  stream::PublisherParams publish;  // fps is taken from the model
  HostParams host;                  // applied by the daemon, not by Runtime (host_tuning.hpp)
  zmqt::CommandServerParams command;
  zmqt::PubParams pub;
  zmqt::PoseTopics topics;
  // [zmq] curve_secret_key_file / curve_clients_file / allow_insecure_remote: who may connect to
  // both sockets (transports/zmq/security.hpp). Runtime::create reads the files.
  zmqt::SecurityConfig security;
  foxglove::ViewerParams viewer;         // [viewer]: Foxglove WebSocket server (off by default)
  size_t max_request_bytes = 16 * 1024;  // larger requests get a "too_long" reply
  double meta_period_s = 1.0;
  double status_period_s = 1.0;  // "status" topic on the PUB socket
  double settle_s = 0.6;         // SIGTERM/shutdown: ramp to a hold over this long
  std::string config_path;       // where these came from (for messages and reload)
};

RuntimeParams default_params();

}  // namespace anim::engine
