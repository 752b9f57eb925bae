#include "transports/msgpack/status_codec.hpp"

#include <limits>
#include <tuple>
#include <utility>

namespace anim::mpk {
namespace {

// The field lists, in wire order. Each takes a Writer (encode) or a Reader (decode).
auto visit_segment = [](auto& w, auto& s) {
  w("segment_id", s.segment_id);
  w("text", s.text);
  w("start_frame", s.start_frame);
  w("end_frame", s.end_frame);
  w("idle", s.idle);
};

auto visit_current = [](auto& w, auto& s) {
  w("segment_id", s.current_segment_id);
  w("text", s.current_text);
};

auto visit_jump_guard = [](auto& w, auto& j) {
  w("windows", j.windows);
  w("jump_windows", j.jump_windows);
  w("left_windows", j.left_windows);
  w("jumps_spread", j.jumps_spread);
  w("jumps_left", j.jumps_left);
  w("max_step_before_m", j.max_step_before_m);
  w("flickers_smoothed", j.flickers_smoothed);
  w("flickers_left", j.flickers_left);
};

auto visit_generator = [](auto& w, auto& g) {
  w("cycles", g.cycles);
  w("last_cycle_ms", g.last_cycle_ms);
  w("ema_cycle_ms", g.ema_cycle_ms);
  w("max_cycle_ms", g.max_cycle_ms);
  w("last_mode", g.last_mode);
  w("last_window_frames", g.last_window_frames);
  w("last_steps", g.last_steps);
  w("interrupt_cycles", g.interrupt_cycles);
  w("ema_interrupt_ms", g.ema_interrupt_ms);
  w("max_interrupt_ms", g.max_interrupt_ms);
  w("steps", g.steps);
  w("lead_target_frames", g.lead_target_frames);
  w("realtime_factor", g.realtime_factor);
  w("degraded", g.degraded);
  w("degradation", g.degradation);
  w("errors", g.errors);
  w("last_error", g.last_error);
  w("align_rms_m", g.align_rms_m);
  w.section("jump_guard", g.jump_guard, visit_jump_guard);
};

auto visit_publisher = [](auto& w, auto& p) {
  w("published", p.published);
  w("model_frames", p.model_frames);
  w("underrun_events", p.underrun_events);
  w("underrun_ticks", p.underrun_ticks);
  w("holding", p.holding);
  w("late_ticks", p.late_ticks);
  w("lock_misses", p.lock_misses);
  w("jitter_p50_us", p.jitter_p50_us);
  w("jitter_p99_us", p.jitter_p99_us);
  w("jitter_max_us", p.jitter_max_us);
  w("wake_p99_us", p.wake_p99_us);
  w("work_p99_us", p.work_p99_us);
  w("realtime", p.realtime);
  w.unless_empty("realtime_error", p.realtime_error);
};

auto visit_stream = [](auto& w, auto& z) {
  w("endpoint", z.endpoint);
  w("messages_sent", z.messages_sent);
  w("dropped", z.dropped);
};

auto visit_viewer = [](auto& w, auto& v) {
  w("address", v.address);
  w("clients", v.clients);
  w("connections", v.connections);
  w("refused", v.refused);
  w("poses", v.poses);
  w("queue_dropped", v.queue_dropped);
  w("client_dropped", v.client_dropped);
  w("messages_sent", v.messages_sent);
  w("bad_requests", v.bad_requests);
  w("page", v.page);
  w("page_built", v.page_built);
  w("http_requests", v.http_requests);
  w("commands", v.commands);
};

auto visit_security = [](auto& w, auto& z) {
  w("allowed_clients", z.allowed_clients);
  w("accepted", z.accepted);
  w("refused", z.refused);
  w("refused_unknown_key", z.refused_unknown_key);
  w("refused_mechanism", z.refused_mechanism);
  w("refused_other", z.refused_other);
  w("allowlist_reloads", z.allowlist_reloads);
  w("allowlist_reload_errors", z.allowlist_reload_errors);
  w("handshake_succeeded", z.handshake_succeeded);
  w("handshake_failed", z.handshake_failed);
  w("handshake_failed_mechanism", z.handshake_failed_mechanism);
  w("handshake_failed_crypto", z.handshake_failed_crypto);
  w("handshake_failed_protocol", z.handshake_failed_protocol);
  w("handshake_failed_other", z.handshake_failed_other);
  w("handshake_failed_auth", z.handshake_failed_auth);
};

auto visit_sink = [](auto& w, auto& k) {
  w("name", k.name);
  w("sent", k.sent);
  w("dropped", k.dropped);
  w("errors", k.errors);
  w("healthy", k.healthy);
};

auto visit_status = [](auto& w, auto& s) {
  w("state", s.state);
  w("model", s.model);
  w("fake", s.fake);
  w("fps", s.fps);
  w("rate_hz", s.rate_hz);
  w("playhead_frame", s.playhead_frame);
  w("committed_end", s.committed_end);
  w("lead_frames", s.lead_frames);
  w("plan_end", s.plan_end);
  w("plan_lead_frames", s.plan_lead_frames);
  w.section("current", s, visit_current);
  w.list("timeline", s.timeline, visit_segment);
  w.section("generator", s.generator, visit_generator);
  w.section("publisher", s.publisher, visit_publisher);
  w.section("stream", s.stream, visit_stream);
  w.value_if_present("robot", s.robot);
  w.section_if_present("viewer", s.viewer, visit_viewer);
  w.section_if_present("security", s.security, visit_security);
  w.list("sinks", s.sinks, visit_sink);
  w("uptime_s", s.uptime_s);
  w("rss_bytes", s.rss_bytes);
};

struct Writer {
  Map* m;
  // Each value is built in place in the map: moving a Value temporary in here makes GCC 12 warn
  // (a -Wmaybe-uninitialized false positive inside std::variant's move, once inlined).
  template <class... A>
  void put(const char* k, A&&... a) {
    m->emplace_back(std::piecewise_construct, std::forward_as_tuple(k),
                    std::forward_as_tuple(std::forward<A>(a)...));
  }
  template <class T>
  void operator()(const char* k, const T& v) {
    put(k, v);
  }
  void operator()(const char* k, const std::optional<int64_t>& v) {
    if (v) {
      put(k, *v);
    } else {
      put(k);  // nil: open
    }
  }
  void unless_empty(const char* k, const std::string& v) {
    if (!v.empty()) put(k, v);
  }
  template <class S, class F>
  void section(const char* k, const S& s, F visit) {
    Map sub;
    Writer w{&sub};
    visit(w, s);
    put(k, std::move(sub));
  }
  template <class S, class F>
  void section_if_present(const char* k, const std::optional<S>& s, F visit) {
    if (s) section(k, *s, visit);
  }
  template <class S, class F>
  void list(const char* k, const std::vector<S>& items, F visit) {
    Array a;
    for (const S& x : items) {
      Map sub;
      Writer w{&sub};
      visit(w, x);
      a.emplace_back(std::move(sub));
    }
    put(k, std::move(a));
  }
  void value_if_present(const char* k, const std::optional<Value>& v) {
    if (v) put(k, *v);
  }
};

// Reads the same fields back; the first problem is kept in *st and ends the reading.
struct Reader {
  const Value* m;
  Status* st;
  std::string path;  // "generator." for nested sections, in messages

  void fail(const char* k, const char* what) {
    if (st->is_ok()) *st = error(Errc::kParseError, "status: \"" + path + k + "\" " + what);
  }
  const Value* get(const char* k) {
    if (!st->is_ok()) return nullptr;
    const Value* v = m->find(k);
    if (v == nullptr) fail(k, "missing");
    return v;
  }
  template <class T>
  void integer(const char* k, T& out) {
    const Value* v = get(k);
    if (v == nullptr) return;
    if (const auto* i = std::get_if<int64_t>(&v->v)) {
      if (*i < static_cast<int64_t>(std::numeric_limits<T>::min()) ||
          (*i > 0 &&
           static_cast<uint64_t>(*i) > static_cast<uint64_t>(std::numeric_limits<T>::max())))
        return fail(k, "out of range");
      out = static_cast<T>(*i);
    } else if (const auto* u = std::get_if<uint64_t>(&v->v)) {
      if (*u > static_cast<uint64_t>(std::numeric_limits<T>::max())) return fail(k, "out of range");
      out = static_cast<T>(*u);
    } else {
      fail(k, "is not an integer");
    }
  }
  void operator()(const char* k, uint64_t& out) { integer(k, out); }
  void operator()(const char* k, int64_t& out) { integer(k, out); }
  void operator()(const char* k, int& out) { integer(k, out); }
  void operator()(const char* k, double& out) {
    const Value* v = get(k);
    if (v == nullptr) return;
    if (!v->is_number()) return fail(k, "is not a number");
    out = v->as_double();
  }
  void operator()(const char* k, bool& out) {
    const Value* v = get(k);
    if (v == nullptr) return;
    if (const auto* b = std::get_if<bool>(&v->v)) {
      out = *b;
    } else {
      fail(k, "is not a bool");
    }
  }
  void operator()(const char* k, std::string& out) {
    const Value* v = get(k);
    if (v == nullptr) return;
    if (const std::string* s = v->as_string()) {
      out = *s;
    } else {
      fail(k, "is not a string");
    }
  }
  void operator()(const char* k, std::optional<int64_t>& out) {
    const Value* v = get(k);
    if (v == nullptr) return;
    if (v->is_nil()) {
      out.reset();
      return;
    }
    int64_t x = 0;
    integer(k, x);
    out = x;
  }
  void unless_empty(const char* k, std::string& out) {
    out.clear();
    if (st->is_ok() && m->find(k) != nullptr) (*this)(k, out);
  }
  template <class S, class F>
  void section(const char* k, S& s, F visit) {
    const Value* v = get(k);
    if (v == nullptr) return;
    if (!v->is_map()) return fail(k, "is not a map");
    Reader r{v, st, path + k + "."};
    visit(r, s);
  }
  template <class S, class F>
  void section_if_present(const char* k, std::optional<S>& s, F visit) {
    s.reset();
    if (!st->is_ok() || m->find(k) == nullptr) return;
    section(k, s.emplace(), visit);
  }
  template <class S, class F>
  void list(const char* k, std::vector<S>& items, F visit) {
    items.clear();
    const Value* v = get(k);
    if (v == nullptr) return;
    const Array* a = v->as_array();
    if (a == nullptr) return fail(k, "is not an array");
    for (const Value& x : *a) {
      if (!x.is_map()) return fail(k, "holds a non-map");
      Reader r{&x, st, path + k + "[]."};
      visit(r, items.emplace_back());
      if (!st->is_ok()) return;
    }
  }
  void value_if_present(const char* k, std::optional<Value>& out) {
    out.reset();
    if (!st->is_ok()) return;
    if (const Value* v = m->find(k)) out = *v;
  }
};

}  // namespace

Value encode_status(const StatusMessage& s) {
  Map m;
  Writer w{&m};
  visit_status(w, s);
  return Value(std::move(m));
}

Result<StatusMessage> decode_status(const Value& v) {
  if (!v.is_map()) return error(Errc::kParseError, "status: not a map");
  StatusMessage s;
  Status st;
  Reader r{&v, &st, ""};
  visit_status(r, s);
  if (!st) return st;
  return s;
}

}  // namespace anim::mpk
