#include "transports/foxglove/viewer.hpp"

#include <arpa/inet.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "runtime/core/clock.hpp"
#include "transports/foxglove/schemas.hpp"

namespace anim::foxglove {
namespace {

// Our own plottable messages: flat objects of numbers (and a few strings/bools), so every
// field can be plotted in Foxglove as /topic.field.
std::string flat_schema(const char* title, const char* description,
                        std::initializer_list<std::pair<const char*, const char*>> fields) {
  nlohmann::json props = nlohmann::json::object();
  props["timestamp"] = {
      {"type", "object"},
      {"title", "time"},
      {"properties",
       {{"sec", {{"type", "integer"}, {"minimum", 0}}},
        {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}};
  for (const auto& [name, type] : fields) props[name] = {{"type", type}};
  return nlohmann::json{{"title", title},
                        {"description", description},
                        {"type", "object"},
                        {"properties", std::move(props)}}
      .dump();
}

}  // namespace

std::string default_web_root() {
#ifdef ANIM_VIEWER_WEB_DIR
  return ANIM_VIEWER_WEB_DIR;
#else
  return "";
#endif
}

std::string web_missing_message(const std::string& web_root) {
  if (web_root.empty())
    return "motiond: the viewer page is not built: node and npm were not found when motiond "
           "was configured (scripts/install-deps.sh installs them; then rebuild, target "
           "viewer_web). Foxglove and Lichtblick can still connect to this port.";
  return "motiond: the viewer page is not built: no index.html in " + web_root +
         " (build the CMake target viewer_web, which needs node and npm, or set [viewer] "
         "web_root). Foxglove and Lichtblick can still connect to this port.";
}

bool is_loopback_address(const std::string& host) {
  in_addr a4{};
  if (inet_pton(AF_INET, host.c_str(), &a4) == 1) return (ntohl(a4.s_addr) >> 24) == 127;
  in6_addr a6{};
  if (inet_pton(AF_INET6, host.c_str(), &a6) == 1) return IN6_IS_ADDR_LOOPBACK(&a6);
  return false;
}

Status check_viewer_bind(const ViewerParams& p, std::string* warning) {
  in_addr a4{};
  in6_addr a6{};
  if (inet_pton(AF_INET, p.host.c_str(), &a4) != 1 && inet_pton(AF_INET6, p.host.c_str(), &a6) != 1)
    return error(Errc::kInvalidArgument, "[viewer] host = \"" + p.host +
                                             "\" is not a numeric IPv4/IPv6 address (use "
                                             "127.0.0.1 for this machine only)");
  if (is_loopback_address(p.host)) return Status::ok();
  if (!p.allow_remote)
    return error(Errc::kInvalidArgument,
                 "[viewer] host = \"" + p.host +
                     "\" is not a loopback address: the Foxglove viewer has no authentication, "
                     "anyone who reaches the port sees the stream. Refusing to bind; set [viewer] "
                     "allow_remote = true to accept that, or keep host = \"127.0.0.1\" and tunnel "
                     "(ssh -L 8765:127.0.0.1:8765)");
  if (warning)
    *warning = "VIEWER OPEN TO THE NETWORK: [viewer] allow_remote = true binds ws://" + p.host +
               ":" + std::to_string(p.port) +
               " without authentication; anyone who reaches it sees the pose stream";
  return Status::ok();
}

std::chrono::nanoseconds next_drain_wait(int64_t last_pose_ns, int64_t now, double rate_hz) {
  using std::chrono::nanoseconds;
  constexpr int64_t kLag = 1000000, kIdlePoll = 4000000, kLatePoll = 1000000;
  if (last_pose_ns < 0 || !(rate_hz > 0)) return nanoseconds(kIdlePoll);
  const auto period = static_cast<int64_t>(1e9 / rate_hz);
  const int64_t due = last_pose_ns + period + kLag;
  if (due > now) return nanoseconds(std::min(due - now, period + kLag));
  return nanoseconds(now - last_pose_ns < 4 * period ? kLatePoll : kIdlePoll);
}

std::vector<Channel> Viewer::channels(bool robot) {
  std::vector<Channel> c;
  auto add = [&](uint32_t id, const char* topic, const char* schema_name, std::string schema) {
    Channel ch;
    ch.id = id;
    ch.topic = topic;
    ch.schema_name = schema_name;
    ch.schema = std::move(schema);
    c.push_back(std::move(ch));
  };
  add(kChSkeleton, "/motion/skeleton", "foxglove.SceneUpdate", scene_update_schema());
  add(kChTimeline, "/motion/timeline", "flowmotion.Timeline",
      nlohmann::json{
          {"title", "flowmotion.Timeline"},
          {"description", "Segments from the commit boundary on, and the one playing"},
          {"type", "object"},
          {"properties",
           {{"timestamp",
             {{"type", "object"},
              {"title", "time"},
              {"properties",
               {{"sec", {{"type", "integer"}, {"minimum", 0}}},
                {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}}}},
            {"playhead_frame", {{"type", "number"}}},
            {"current_segment_id", {{"type", "integer"}}},
            {"current_text", {{"type", "string"}}},
            {"segments",
             {{"type", "array"},
              {"items",
               {{"type", "object"},
                {"properties",
                 {{"segment_id", {{"type", "integer"}}},
                  {"text", {{"type", "string"}}},
                  {"start_frame", {{"type", "integer"}}},
                  {"end_frame", {{"type", {"integer", "null"}}}},
                  {"idle", {{"type", "boolean"}}}}}}}}}}}}
          .dump());
  add(kChSafety, "/motion/safety", "flowmotion.Safety",
      flat_schema("flowmotion.Safety", "Safety state per published pose",
                  {{"seq", "integer"},
                   {"state", "string"},
                   {"robot", "boolean"},
                   {"motors_enabled", "boolean"},
                   {"estop", "boolean"},
                   {"hold", "boolean"},
                   {"limited", "boolean"},
                   {"flags", "integer"}}));
  add(kChJerk, "/motion/jerk", "flowmotion.Jerk",
      flat_schema("flowmotion.Jerk",
                  "Per-pose jerk (third difference of joint positions at the output rate), m/s^3",
                  {{"seq", "integer"},
                   {"frame", "number"},
                   {"segment_id", "integer"},
                   {"mean_jerk", "number"},
                   {"max_jerk", "number"},
                   {"max_joint", "string"}}));
  add(kChTiming, "/motion/timing", "flowmotion.PoseTiming",
      flat_schema("flowmotion.PoseTiming", "Publisher timing per pose (CLOCK_MONOTONIC)",
                  {{"seq", "integer"},
                   {"interval_ms", "number"},
                   {"jitter_ms", "number"},
                   {"period_ms", "number"},
                   {"viewer_latency_ms", "number"},
                   {"viewer_dropped", "integer"},
                   {"holding", "boolean"}}));
  add(kChPublisher, "/motion/publisher", "flowmotion.PublisherStats",
      flat_schema("flowmotion.PublisherStats",
                  "The publisher's statistics (status.publisher of the ZeroMQ stream) and the "
                  "viewer's counters",
                  {{"published", "integer"},
                   {"underrun_events", "integer"},
                   {"late_ticks", "integer"},
                   {"jitter_p50_us", "number"},
                   {"jitter_p99_us", "number"},
                   {"jitter_max_us", "number"},
                   {"wake_p99_us", "number"},
                   {"work_p99_us", "number"},
                   {"viewer_clients", "integer"},
                   {"viewer_queue_dropped", "integer"},
                   {"viewer_client_dropped", "integer"}}));
  if (robot) {
    add(kChRobotTransforms, "/motion/robot/transforms", "foxglove.FrameTransforms",
        frame_transforms_schema());
    add(kChRobotScene, "/motion/robot/scene", "foxglove.SceneUpdate", scene_update_schema());
  }
  return c;
}

Result<std::unique_ptr<Viewer>> Viewer::create(
    const ViewerParams& p, SkeletonInfo sk, double rate_hz, Providers providers,
    std::vector<std::pair<std::string, std::string>> metadata,
    std::optional<retarget::RobotModel> robot) {
  if (Status st = check_viewer_bind(p, nullptr); !st) return st;
  if (sk.joint_names.size() > PoseSample::kMaxJoints)
    return error(Errc::kInvalidArgument,
                 "viewer: skeleton has " + std::to_string(sk.joint_names.size()) +
                     " joints, more than the " + std::to_string(PoseSample::kMaxJoints) +
                     " it carries");
  std::unique_ptr<Viewer> v(new Viewer());
  if (robot) {
    auto rf = RobotFrames::create(std::move(*robot));
    if (!rf) return rf.status();
    v->robot_.emplace(std::move(*rf));
  }
  v->p_ = p;
  v->sk_ = std::move(sk);
  v->rate_hz_ = rate_hz;
  v->providers_ = std::move(providers);
  ServerParams sp;
  sp.host = p.host;
  sp.port = static_cast<uint16_t>(p.port);
  sp.max_clients = static_cast<size_t>(p.max_clients);
  sp.max_queued_messages = static_cast<size_t>(p.client_queue);
  sp.metadata = std::move(metadata);
  sp.web_root = p.web_root.empty() ? default_web_root() : p.web_root;
  sp.web_missing = web_missing_message(sp.web_root);
  v->page_built_ = !sp.web_root.empty() && access((sp.web_root + "/index.html").c_str(), R_OK) == 0;
  sp.command = v->providers_.command;
  auto srv = Server::create(std::move(sp), channels(v->robot_.has_value()));
  if (!srv) return srv.status();
  v->server_ = std::move(*srv);
  return v;
}

Viewer::~Viewer() { stop(); }

std::string Viewer::page_address() const {
  std::string a = server_->address();  // ws://host:port
  return "http" + a.substr(2) + "/";
}

void Viewer::start() {
  server_->start([this] { return drain(); });
}

void Viewer::stop() {
  if (server_) server_->stop();
}

ViewerStats Viewer::stats() const {
  ViewerStats s;
  s.queued = queue_.pushed();
  s.queue_dropped = queue_.dropped();
  s.encoded = encoded_.load(std::memory_order_relaxed);
  s.server = server_->stats();
  return s;
}

std::chrono::nanoseconds Viewer::drain() {
  const int64_t now = mono_now_ns();
  while (const PoseSample* s = queue_.front()) {
    last_pose_ns_ = s->t_mono_ns;
    try {
      encode(*s, now);
    } catch (const std::exception&) {
      // Allocation failure: this pose is not shown; the stream goes on.
    }
    queue_.pop();
    encoded_.fetch_add(1, std::memory_order_relaxed);
  }
  if (now - last_status_ns_ >= static_cast<int64_t>(p_.status_period_s * 1e9)) {
    last_status_ns_ = now;
    send_status(true, true, static_cast<uint64_t>(wall_now_ns()));
  }
  return next_drain_wait(last_pose_ns_, mono_now_ns(), rate_hz_);
}

void Viewer::send_status(bool timeline, bool publisher, uint64_t ts) {
  if (timeline && providers_.timeline && server_->has_subscribers(kChTimeline)) {
    auto j = nlohmann::json::parse(providers_.timeline(), nullptr, false);
    if (j.is_object()) {
      j["timestamp"] = {{"sec", ts / 1000000000}, {"nsec", ts % 1000000000}};
      j["playhead_frame"] = last_frame_;
      server_->publish(kChTimeline, ts, std::make_shared<const std::string>(j.dump()));
    }
  }
  if (publisher) {
    if (!providers_.publisher || !server_->has_subscribers(kChPublisher)) return;
    // The provider's publisher map plus the viewer's own counters.
    auto j = nlohmann::json::parse(providers_.publisher(), nullptr, false);
    if (!j.is_object()) j = nlohmann::json::object();
    const ViewerStats vs = stats();
    j["timestamp"] = {{"sec", ts / 1000000000}, {"nsec", ts % 1000000000}};
    j["viewer_clients"] = vs.server.clients;
    j["viewer_queue_dropped"] = vs.queue_dropped;
    j["viewer_client_dropped"] = vs.server.dropped;
    server_->publish(kChPublisher, ts, std::make_shared<const std::string>(j.dump()));
  }
}

void Viewer::encode(const PoseSample& s, int64_t now_ns) {
  // History for the jerk and the interval: only consecutive seqs count (a dropped pose resets).
  const PoseSample* prev = hist_n_ > 0 ? &hist_[(hist_n_ - 1) % 4] : nullptr;
  const bool consecutive = prev && prev->seq + 1 == s.seq;
  if (!consecutive) hist_n_ = 0;
  const double interval_ms = consecutive ? (s.t_mono_ns - prev->t_mono_ns) / 1e6 : 0.0;
  hist_[hist_n_ % 4] = s;
  last_frame_ = s.frame;
  ++hist_n_;
  const auto ts = static_cast<uint64_t>(s.t_wall_ns);
  auto send = [&](uint32_t ch, std::string j) {
    server_->publish(ch, ts, std::make_shared<const std::string>(std::move(j)));
  };
  if (server_->has_subscribers(kChSkeleton))
    send(kChSkeleton, skeleton_scene_json(s, sk_, "motion"));
  if (server_->has_subscribers(kChSafety)) send(kChSafety, safety_json(s));
  if (server_->has_subscribers(kChJerk) && hist_n_ >= 4) {
    const std::array<const PoseSample*, 4> w{&hist_[(hist_n_ - 4) % 4], &hist_[(hist_n_ - 3) % 4],
                                             &hist_[(hist_n_ - 2) % 4], &hist_[(hist_n_ - 1) % 4]};
    send(kChJerk, jerk_json(s, pose_jerk(w, rate_hz_), sk_));
  }
  if (server_->has_subscribers(kChTiming) && consecutive)
    send(kChTiming, timing_json(s, interval_ms, 1000.0 / rate_hz_, (now_ns - s.t_mono_ns) / 1e6,
                                queue_.dropped()));
  // The robot: FK here, on the I/O thread, and only when someone looks.
  if (robot_ &&
      (server_->has_subscribers(kChRobotTransforms) || server_->has_subscribers(kChRobotScene)) &&
      robot_->update(s)) {
    if (server_->has_subscribers(kChRobotTransforms))
      send(kChRobotTransforms, robot_->transforms_json(s));
    if (server_->has_subscribers(kChRobotScene)) send(kChRobotScene, robot_->scene_json(s));
  }
  if (s.segment_id != last_segment_) {
    last_segment_ = s.segment_id;
    send_status(true, false, ts);
  }
}

}  // namespace anim::foxglove
