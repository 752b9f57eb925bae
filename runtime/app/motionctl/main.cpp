// motionctl: command-line client of motiond (commands over the command socket, live readout
// and recording from the pose stream). Wire formats: docs/protocol.md.
#include <signal.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "runtime/app/motionctl/record.hpp"
#include "transports/msgpack/command_codec.hpp"
#include "transports/msgpack/frame_codec.hpp"
#include "transports/zmq/command_server.hpp"
#include "transports/zmq/curve_keys.hpp"
#include "transports/zmq/security.hpp"

using namespace anim;

namespace {

std::atomic<bool> g_interrupted{false};
void on_sigint(int) { g_interrupted = true; }

struct Global {
  std::string command = "tcp://127.0.0.1:5560";
  std::string stream = "tcp://127.0.0.1:5561";
  int timeout_ms = 3000;
  bool json = false;
  std::string server_key_file, key_file;  // CURVE: the server's .pub, this client's .key
  zmqt::ClientCurve curve;                // loaded from them
};

// cppzmq throws on EINTR, and Ctrl-C is how `record` and `watch` are meant to end: treat it as
// "no message" so the loop sees g_interrupted and `record` still writes what it has.
bool recv_parts(zmq::socket_t& s, std::vector<zmq::message_t>& parts) {
  try {
    return static_cast<bool>(zmq::recv_multipart(s, std::back_inserter(parts)));
  } catch (const zmq::error_t& e) {
    if (e.num() == EINTR) return false;
    throw;
  }
}

// A reply field as JSON, or "?" when a (newer or broken) daemon left it out.
std::string field_json(const mpk::Value* map, const char* key) {
  const mpk::Value* f = map ? map->find(key) : nullptr;
  return f ? mpk::to_json(*f) : std::string("?");
}

// Prints a reply; exit code 0 when ok, 3 when the daemon refused, 2 when unreachable.
int send_and_print(zmq::context_t& ctx, const Global& g, mpk::Map req) {
  const std::string payload = mpk::encode(mpk::Value(std::move(req)));
  auto rep = zmqt::request(ctx, g.command, payload, g.timeout_ms, g.curve);
  if (!rep) {
    std::cerr << "motionctl: " << rep.message() << "\n";
    return 2;
  }
  auto v = mpk::decode(
      *rep, {.max_bytes = 4 << 20, .max_depth = 16, .max_items = 1 << 16, .max_string = 1 << 20});
  if (!v) {
    std::cerr << "motionctl: undecodable reply: " << v.message() << "\n";
    return 2;
  }
  const mpk::Value* ok = v->find("ok");
  const bool good = ok && std::holds_alternative<bool>(ok->v) && std::get<bool>(ok->v);
  if (g.json) {
    std::cout << mpk::to_json(*v) << "\n";
  } else if (!good) {
    const mpk::Value* e = v->find("error");
    const mpk::Value* code = e ? e->find("code") : nullptr;
    const mpk::Value* msg = e ? e->find("message") : nullptr;
    std::cerr << "motiond refused: " << (code && code->as_string() ? *code->as_string() : "?")
              << ": " << (msg && msg->as_string() ? *msg->as_string() : "") << "\n";
  } else {
    const mpk::Value* op = v->find("op");
    const std::string ops = op && op->as_string() ? *op->as_string() : "";
    if (ops == "say" || ops == "queue" || ops == "stop") {
      const mpk::Value* u = v->find("understood");
      std::cout << "accepted: segment " << field_json(&*v, "segment_id");
      if (u)
        std::cout << ", action " << field_json(u, "action") << ", unknown words "
                  << field_json(u, "unknown_words");
      std::cout << ", starts in ~" << field_json(&*v, "starts_in_s") << " s (frame "
                << field_json(&*v, "start_frame") << ")\n";
    } else if (ops == "status") {
      std::cout << field_json(&*v, "status") << "\n";
    } else {
      std::cout << mpk::to_json(*v) << "\n";
    }
  }
  return good ? 0 : 3;
}

mpk::Map base(const std::string& op) {
  mpk::Map m;
  m.emplace_back("v", mpk::Value(mpk::kProtocolVersion));
  m.emplace_back("op", mpk::Value(op));
  return m;
}

zmq::socket_t subscribe(zmq::context_t& ctx, const Global& g,
                        std::initializer_list<const char*> topics) {
  zmq::socket_t s(ctx, zmq::socket_type::sub);
  zmqt::apply_client_curve(s, g.curve);
  s.set(zmq::sockopt::linger, 0);
  s.set(zmq::sockopt::rcvhwm, 10000);
  s.set(zmq::sockopt::rcvtimeo, 200);
  for (const char* t : topics) s.set(zmq::sockopt::subscribe, t);
  s.connect(g.stream);
  return s;
}

// `keygen`: a new CURVE key pair, and how server and client use it.
int run_keygen(const std::string& key_base, bool force) {
  auto kp = zmqt::generate_keypair();
  if (!kp) {
    std::cerr << "motionctl keygen: " << kp.message() << "\n";
    return 1;
  }
  if (Status st = zmqt::write_keypair_files(key_base, *kp, force); !st) {
    std::cerr << "motionctl keygen: " << st.message() << "\n";
    return 1;
  }
  std::cout << "wrote " << key_base << ".key (secret, mode 0600) and " << key_base
            << ".pub\npublic key: " << kp->public_key
            << "\nserver: [zmq] curve_secret_key_file = \"" << key_base
            << ".key\"; clients pass --server-key " << key_base << ".pub\nclient: append "
            << key_base << ".pub to the server's [zmq] curve_clients_file; pass --key " << key_base
            << ".key\n";
  return 0;
}

// `watch`: one line of the pose stream every `every_s` seconds, `count` lines (0 = until
// Ctrl-C).
int run_watch(zmq::context_t& ctx, const Global& g, int count, double every_s) {
  auto s = subscribe(ctx, g, {"pose"});
  int lines = 0;
  auto last = std::chrono::steady_clock::now() - std::chrono::hours(1);
  auto last_msg = std::chrono::steady_clock::now();
  while (!g_interrupted && (count == 0 || lines < count)) {
    std::vector<zmq::message_t> parts;
    if (!recv_parts(s, parts)) {
      if (std::chrono::steady_clock::now() - last_msg > std::chrono::seconds(5)) {
        std::cerr << "motionctl watch: no pose messages from " << g.stream << " for 5 s\n";
        return 2;
      }
      continue;
    }
    last_msg = std::chrono::steady_clock::now();
    if (parts.size() != 2) continue;
    if (last_msg - last < std::chrono::duration<double>(every_s)) continue;
    last = last_msg;
    auto f = mpk::decode_frame(
        std::string_view(static_cast<const char*>(parts[1].data()), parts[1].size()));
    if (!f) continue;
    std::printf("seq %8llu  frame %9.2f  seg %4llu %-28.28s root (%6.2f %5.2f %6.2f)%s\n",
                static_cast<unsigned long long>(f->seq), f->frame,
                static_cast<unsigned long long>(f->segment_id), f->text.c_str(),
                f->root_pos.size() > 2 ? f->root_pos[0] : 0.f,
                f->root_pos.size() > 2 ? f->root_pos[1] : 0.f,
                f->root_pos.size() > 2 ? f->root_pos[2] : 0.f, f->holding ? "  HOLD" : "");
    std::fflush(stdout);
    ++lines;
  }
  return 0;
}

// `record`: the model-rate stream into FILE.npy + FILE.json, written at the end.
int run_record(zmq::context_t& ctx, const Global& g, const std::string& file, double rec_s,
               int64_t rec_frames) {
  // Refuse before recording, not after an hour of it: the files are written at the end.
  {
    const std::filesystem::path parent = std::filesystem::path(file).parent_path();
    const std::string dir = parent.empty() ? "." : parent.string();
    if (::access(dir.c_str(), W_OK) != 0) {
      std::cerr << "motionctl record: cannot write to " << dir << ": " << std::strerror(errno)
                << "\n";
      return 1;
    }
  }
  auto s = subscribe(ctx, g, {"frame", "meta"});
  motionctl::Recorder rec;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_msg = t0;
  while (!g_interrupted) {
    const auto now = std::chrono::steady_clock::now();
    if (rec_s > 0 && now - t0 > std::chrono::duration<double>(rec_s)) break;
    if (rec_frames > 0 && static_cast<int64_t>(rec.size()) >= rec_frames) break;
    if (now - last_msg > std::chrono::seconds(5)) {
      std::cerr << "motionctl record: no messages from " << g.stream << " for 5 s\n";
      break;
    }
    std::vector<zmq::message_t> parts;
    if (!recv_parts(s, parts) || parts.size() != 2) continue;
    last_msg = std::chrono::steady_clock::now();
    const std::string topic = parts[0].to_string();
    const std::string_view body(static_cast<const char*>(parts[1].data()), parts[1].size());
    if (topic == "meta") {
      auto v = mpk::decode(
          body, {.max_bytes = 1 << 20, .max_depth = 8, .max_items = 4096, .max_string = 4096});
      if (v) rec.set_meta(std::move(*v));
    } else if (topic == "frame") {
      auto f = mpk::decode_frame(body);
      if (!f) continue;
      const int64_t index = f->index, newest = rec.newest();
      const motionctl::Arrival a = rec.add(std::move(*f));
      if (a == motionctl::Arrival::kRestarted) {
        std::cerr << "motionctl record: the stream restarted (frame " << index << " after "
                  << newest << "); keeping the frames before the restart\n";
        break;
      }
      if (a == motionctl::Arrival::kJumped) {
        std::cerr << "motionctl record: frame index jumped from " << newest << " to " << index
                  << "; keeping the frames before the jump\n";
        break;
      }
    }
  }
  if (Status st = motionctl::write_recording(file, rec.recording(), g.stream); !st) {
    std::cerr << "motionctl record: " << st.message() << "\n";
    return 1;
  }
  std::cout << "recorded " << rec.size() << " frames to " << file << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"motionctl: control and watch motiond"};
  app.require_subcommand(1);
  Global g;
  app.add_option("--command", g.command, "command endpoint")->capture_default_str();
  app.add_option("--stream", g.stream, "pose stream endpoint")->capture_default_str();
  app.add_option("--timeout-ms", g.timeout_ms, "reply timeout")->capture_default_str();
  app.add_flag("--json", g.json, "print the raw reply as JSON");
  app.add_option("--server-key", g.server_key_file,
                 "CURVE: the server's public key file (its .pub from motionctl keygen)")
      ->envname("MOTIONCTL_SERVER_KEY");
  app.add_option("--key", g.key_file,
                 "CURVE: this client's secret key file (.key from motionctl keygen, mode 0600; "
                 "its public key must be on the server's allowlist)")
      ->envname("MOTIONCTL_KEY");

  std::string text;
  double seconds = 0;
  bool queue_flag = false;
  auto* say = app.add_subcommand("say", "switch to TEXT now (or --queue after the current one)");
  say->add_option("TEXT", text, "what to do, e.g. \"walk forward\"")->required();
  say->add_option("-s,--seconds", seconds, "duration; default: until replaced");
  say->add_flag("-q,--queue", queue_flag,
                "append after the queued segments instead of interrupting");
  auto* queue = app.add_subcommand("queue", "append TEXT after the queued segments");
  queue->add_option("TEXT", text)->required();
  queue->add_option("-s,--seconds", seconds, "duration; default: until replaced");
  app.add_subcommand("stop", "settle to the idle action, clearing the queue");
  app.add_subcommand("status", "print the daemon status");
  app.add_subcommand("shutdown", "ask the daemon to settle and exit");
  int count = 0;
  double every_s = 0.2;
  auto* watch = app.add_subcommand("watch", "live readout of the pose stream");
  watch->add_option("-n,--count", count, "exit after N lines (0 = until Ctrl-C)");
  watch->add_option("--every", every_s, "seconds between lines")->capture_default_str();
  std::string file;
  double rec_s = 0;
  int64_t rec_frames = 0;
  auto* record = app.add_subcommand("record", "record the model-rate stream to FILE(.npy + .json)");
  record->add_option("FILE", file, "output base path (FILE.npy, FILE.json)")->required();
  record->add_option("-s,--seconds", rec_s, "stop after this long (default: Ctrl-C)");
  record->add_option("-f,--frames", rec_frames, "stop after this many model frames");
  std::string key_base;
  bool force = false;
  auto* keygen = app.add_subcommand(
      "keygen", "write a new CURVE key pair: BASE.key (secret, mode 0600) and BASE.pub");
  keygen->add_option("BASE", key_base, "output base path, e.g. /etc/motiond/server")->required();
  keygen->add_flag("--force", force, "replace existing files (clients of the old key lose access)");
  CLI11_PARSE(app, argc, argv);

  if (keygen->parsed()) return run_keygen(key_base, force);
  {
    auto c = zmqt::load_client_curve(g.server_key_file, g.key_file);
    if (!c) {
      std::cerr << "motionctl: " << c.message() << "\n";
      return 2;
    }
    g.curve = std::move(*c);
  }

  signal(SIGINT, on_sigint);
  signal(SIGTERM, on_sigint);
  signal(SIGHUP, on_sigint);  // a closed terminal or SSH session ends a recording, keeping it
  zmq::context_t ctx(1);
  if (say->parsed() || queue->parsed()) {
    mpk::Map m = base("say");
    m.emplace_back("text", mpk::Value(text));
    if (seconds > 0) m.emplace_back("seconds", mpk::Value(seconds));
    m.emplace_back("mode", mpk::Value((queue->parsed() || queue_flag) ? "queue" : "now"));
    return send_and_print(ctx, g, std::move(m));
  }
  for (const char* op : {"stop", "status", "shutdown"})
    if (app.got_subcommand(op)) return send_and_print(ctx, g, base(op));

  if (watch->parsed()) return run_watch(ctx, g, count, every_s);
  if (record->parsed()) return run_record(ctx, g, file, rec_s, rec_frames);
  return 0;
}
