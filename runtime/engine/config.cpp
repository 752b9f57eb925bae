#include "runtime/engine/config.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>
#include <utility>

namespace anim::engine {

RuntimeParams default_params() { return RuntimeParams{}; }

namespace {

class Reader {
 public:
  Reader(const toml::table& root, std::string path) : root_(root), path_(std::move(path)) {}

  template <typename T>
  void get(const char* table, const char* key, T& out) {
    used_.insert(std::string(table) + "." + key);
    if (!err_.is_ok()) return;
    const toml::node* n = root_.at_path(std::string(table) + "." + key).node();
    if (!n) return;
    if constexpr (std::is_same_v<T, bool>) {
      if (auto v = n->value<bool>())
        out = *v;
      else
        fail(n, table, key, "a boolean");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (auto v = n->value<std::string>())
        out = *v;
      else
        fail(n, table, key, "a string");
    } else if constexpr (std::is_floating_point_v<T>) {
      // TOML accepts nan and inf, and NaN passes every `v < lo || v > hi` range check.
      if (!n->is_number())
        fail(n, table, key, "a number");
      else if (const double d = *n->value<double>(); !std::isfinite(d))
        fail_value(n, table, key, "a finite number", d);
      else
        out = static_cast<T>(d);
    } else {
      // Checked before narrowing: 4294967356 must not become 60 in an int.
      if (!n->is_integer())
        fail(n, table, key, "an integer");
      else if (const int64_t i = *n->value<int64_t>(); !std::in_range<T>(i))
        fail_value(n, table, key, "an integer that fits the setting", i);
      else
        out = static_cast<T>(i);
    }
  }
  // get() and range() of one key: the bound sits with the key it guards.
  template <typename T>
  void get_in(const char* table, const char* key, T& out, double lo, double hi) {
    get(table, key, out);
    range(table, key, out, lo, hi);
  }
  template <typename T>
  void range(const char* table, const char* key, T v, double lo, double hi) {
    if (!err_.is_ok()) return;
    if (static_cast<double>(v) < lo || static_cast<double>(v) > hi) {
      const toml::node* n = root_.at_path(std::string(table) + "." + key).node();
      std::ostringstream m;
      m << path_ << ":" << (n ? n->source().begin.line : 0) << ": [" << table << "] " << key
        << " = " << v << " is out of range [" << lo << ", " << hi << "]";
      err_ = error(Errc::kOutOfRange, m.str());
    }
  }
  void one_of(const char* table, const char* key, const std::string& v,
              std::initializer_list<const char*> allowed) {
    if (!err_.is_ok()) return;
    for (const char* a : allowed)
      if (v == a) return;
    const toml::node* n = root_.at_path(std::string(table) + "." + key).node();
    std::ostringstream m;
    m << path_ << ":" << (n ? n->source().begin.line : 0) << ": [" << table << "] " << key
      << " = \"" << v << "\" is not one of:";
    for (const char* a : allowed) m << " " << a;
    err_ = error(Errc::kInvalidArgument, m.str());
  }
  // `key` must be set when `when` is (e.g. [can] enabled needs [can] robot and [robot] retarget).
  void required_if(bool when, const char* table, const char* key, const std::string& v) {
    if (!err_.is_ok() || !when || !v.empty()) return;
    std::ostringstream m;
    m << path_ << ": [" << table << "] " << key << " is required by the robot path ([can]/[vmc])";
    err_ = error(Errc::kInvalidArgument, m.str());
  }
  void check_unknown() {
    if (!err_.is_ok()) return;
    for (const auto& [tk, tv] : root_) {
      const auto* t = tv.as_table();
      if (!t) {
        std::ostringstream m;
        m << path_ << ":" << tv.source().begin.line << ": top-level key \"" << tk.str()
          << "\" is not a [table]; expected [model], [stream], [publish], [host], [zmq], "
             "[robot], [safety], [can], [vmc], [viewer]";
        err_ = error(Errc::kInvalidArgument, m.str());
        return;
      }
      for (const auto& [k, v] : *t) {
        const std::string full = std::string(tk.str()) + "." + std::string(k.str());
        if (!used_.count(full)) {
          std::ostringstream m;
          m << path_ << ":" << v.source().begin.line << ": unknown key [" << tk.str() << "] "
            << k.str() << " (see config/motiond.toml for the accepted keys)";
          err_ = error(Errc::kInvalidArgument, m.str());
          return;
        }
      }
    }
  }
  const Status& status() const { return err_; }

 private:
  void fail(const toml::node* n, const char* table, const char* key, const char* expected) {
    std::ostringstream m;
    m << path_ << ":" << n->source().begin.line << ": [" << table << "] " << key << " must be "
      << expected << ", got " << n->type();
    err_ = error(Errc::kInvalidArgument, m.str());
  }
  template <typename V>
  void fail_value(const toml::node* n, const char* table, const char* key, const char* expected,
                  V v) {
    std::ostringstream m;
    m << path_ << ":" << n->source().begin.line << ": [" << table << "] " << key << " must be "
      << expected << ", got " << v;
    err_ = error(Errc::kInvalidArgument, m.str());
  }
  const toml::table& root_;
  std::string path_;
  std::set<std::string> used_;
  Status err_;
};

}  // namespace

Result<RuntimeParams> parse_config(const std::string& text, const std::string& path,
                                   RuntimeParams p) {
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::ostringstream m;
    m << path << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
      << e.description();
    return error(Errc::kParseError, m.str());
  }
  Reader r(root, path);
  auto& m = p.model;
  r.get("model", "bundle", m.bundle);
  r.get("model", "fake", m.fake);
  r.get_in("model", "fake_delay_ms_per_frame", m.fake_delay_ms_per_frame, 0, 1000);
  r.get_in("model", "torch_threads", m.torch_threads, 1, 64);
  r.get("model", "device", m.device);  // parsed and checked when the model loads
  r.get_in("model", "guidance", m.guidance, 0, 20);
  r.get_in("model", "eta", m.eta, -1.0, 1.0);
  r.get_in("model", "bpe_denoising_step", m.bpe_denoising_step, 0, 1000);
  r.get_in("model", "attention_window", m.attention_window, -1, 1000);
  r.get_in("model", "attention_window_min_t", m.attention_window_min_t, -1, 999);
  r.get_in("model", "attention_full_zone", m.attention_full_zone, -1, 1000);
  r.get_in("model", "jump_guard_speed", m.jump_guard_speed, -1.0, 1000.0);
  r.get("model", "decode", m.decode);  // checked against the known decodes when the model loads
  auto& s = p.stream;
  // At least two context frames: with none the window is placed at the origin (nothing to fit
  // it to) and nothing is held by inpainting, so the character teleports every cycle.
  r.get_in("stream", "context_frames", s.context_frames, 2, 300);
  r.get_in("stream", "horizon_frames", s.horizon_frames, 8, 600);
  r.get_in("stream", "safety_frames", s.safety_frames, 1, 120);
  r.get_in("stream", "lookahead_frames", s.lookahead_frames, 0, 600);
  r.get_in("stream", "blend_frames", s.blend_frames, 0, 600);
  r.get_in("stream", "min_commit_frames", s.min_commit_frames, 1, 120);
  r.get_in("stream", "max_lead_frames", s.max_lead_frames, 2, 600);
  r.get_in("stream", "steps", s.steps, 1, 1000);
  r.get_in("stream", "min_steps", s.min_steps, 1, s.steps);
  r.get("stream", "use_bpe", s.use_bpe);
  r.get("stream", "seed", s.seed);
  r.get("stream", "idle_text", s.idle_text);
  r.get_in("stream", "queue_after_open_s", s.queue_after_open_s, 0, 3600);
  r.get_in("stream", "max_segment_s", s.max_segment_s, 0.1, 3600);
  r.get_in("stream", "max_text_chars", s.max_text_chars, 1, 4096);
  r.get_in("stream", "max_upcoming_segments", s.max_upcoming_segments, 1, 10000);
  r.get_in("stream", "interrupt_horizon_frames", s.interrupt_horizon_frames, 0, 600);
  r.get_in("stream", "interrupt_steps", s.interrupt_steps, 1, 1000);
  r.get_in("stream", "interrupt_context_frames", s.interrupt_context_frames, -1, 300);
  r.get_in("stream", "interrupt_guidance", s.interrupt_guidance, -1.0, 20.0);
  auto& pb = p.publish;
  r.get_in("publish", "rate_hz", pb.rate_hz, 1, 1000);
  r.get_in("publish", "soft_frames", pb.soft_frames, 0, 60);
  r.get("publish", "realtime", pb.realtime);
  r.get_in("publish", "rt_priority", pb.rt_priority, 1, 99);
  r.get_in("publish", "meta_period_s", p.meta_period_s, 0.05, 3600);
  r.get_in("publish", "status_period_s", p.status_period_s, 0.05, 3600);
  r.get_in("publish", "settle_s", p.settle_s, 0, 30);
  r.get_in("host", "blas_threads", p.host.blas_threads, 0, 64);
  r.get_in("host", "cpu_latency_us", p.host.cpu_latency_us, -1, 100000);
  r.get("host", "lock_memory", p.host.lock_memory);
  r.get("zmq", "command", p.command.endpoint);
  r.get("zmq", "stream", p.pub.endpoint);
  r.get_in("zmq", "sndhwm", p.pub.sndhwm, 1, 100000);
  r.get_in("zmq", "max_request_bytes", p.max_request_bytes, 64, 1 << 20);
  r.get_in("zmq", "max_message_bytes", p.command.max_message_bytes, 64, 64 << 20);
  r.get("zmq", "topic_pose", p.topics.pose);
  r.get("zmq", "topic_frame", p.topics.frame);
  r.get("zmq", "topic_meta", p.topics.meta);
  r.get("zmq", "topic_status", p.topics.status);
  r.get("zmq", "topic_joints", p.robot.topic_joints);
  r.get("zmq", "curve_secret_key_file", p.security.secret_key_file);
  r.get("zmq", "curve_clients_file", p.security.clients_file);
  r.get("zmq", "allow_insecure_remote", p.security.allow_insecure_remote);
  auto& rb = p.robot;
  r.get("robot", "retarget", rb.retarget);
  r.get("robot", "urdf", rb.urdf);
  r.get("safety", "config", rb.safety);
  r.get("safety", "estop", rb.estop);
  r.get("can", "enabled", rb.can);
  r.get("can", "robot", rb.can_robot);
  r.get("can", "bus", rb.can_bus);
  r.get("can", "record", rb.can_record);
  r.get_in("can", "record_max_mb", rb.can_record_max_mb, 0, 1 << 20);
  // The lower bound in frames depends on [publish] rate_hz: RobotPath::create checks it.
  r.get_in("can", "feedback_timeout_ms", rb.can_feedback_timeout_ms, -1, 10000);
  r.get("vmc", "enabled", rb.vmc);
  r.get("vmc", "host", rb.vmc_host);
  r.get_in("vmc", "port", rb.vmc_port, 1, 65535);
  auto& vw = p.viewer;
  r.get("viewer", "enabled", vw.enabled);
  r.get("viewer", "host", vw.host);
  r.get_in("viewer", "port", vw.port, 0, 65535);
  r.get("viewer", "allow_remote", vw.allow_remote);
  r.get_in("viewer", "max_clients", vw.max_clients, 1, 256);
  r.get_in("viewer", "client_queue", vw.client_queue, 2, 100000);
  r.get("viewer", "web_root", vw.web_root);
  r.one_of("safety", "estop", rb.estop, {"none", "fake", "gpio"});
  r.required_if(rb.can, "can", "robot", rb.can_robot);
  r.required_if(rb.can, "robot", "retarget", rb.retarget);
  r.check_unknown();
  if (!r.status().is_ok()) return r.status();
  if (s.interrupt_context_frames == 0 || s.interrupt_context_frames == 1)
    return error(Errc::kOutOfRange, path +
                                        ": [stream] interrupt_context_frames must be -1 (= "
                                        "context_frames) or at least 2 (the window is placed "
                                        "by fitting it to its context frames)");
  if (s.horizon_frames <= s.min_commit_frames + 2)
    return error(Errc::kInvalidArgument,
                 path + ": [stream] horizon_frames must exceed min_commit_frames + 2");
  // Both keys or neither; the files themselves are read by Runtime::create (and --check-config).
  if (Status st = zmqt::check_security_config(p.security); !st)
    return error(st.code(), path + ": " + st.message());
  // The viewer has no authentication: off loopback only when the file says so.
  if (vw.enabled) {
    if (Status st = foxglove::check_viewer_bind(vw, nullptr); !st)
      return error(st.code(), path + ": " + st.message());
  }
  p.config_path = path;
  return p;
}

Result<RuntimeParams> load_config(const std::string& path, RuntimeParams base) {
  std::ifstream f(path);
  if (!f) return error(Errc::kNotFound, "config " + path + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_config(ss.str(), path, std::move(base));
}

}  // namespace anim::engine
