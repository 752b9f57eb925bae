#include "transports/foxglove/scene.hpp"

#include <cmath>

#include "transports/foxglove/json_writer.hpp"
#include "transports/output_frame.hpp"

namespace anim::foxglove {
namespace {

void time_value(JsonWriter& w, std::string_view k, int64_t ns) {
  if (ns < 0) ns = 0;
  w.key(k).begin_object();
  w.field("sec", ns / 1000000000).field("nsec", ns % 1000000000);
  w.end_object();
}

void vec3(JsonWriter& w, std::string_view k, double x, double y, double z) {
  w.key(k).begin_object().field("x", x).field("y", y).field("z", z).end_object();
}

// Joint position as float (exactly the ZeroMQ stream's float32), axes to z-up.
void point(JsonWriter& w, const float* p) {
  w.begin_object().field("x", p[2]).field("y", p[0]).field("z", p[1]).end_object();
}

void identity_pose_at(JsonWriter& w, const float* p) {
  w.key("pose").begin_object();
  w.key("position");
  point(w, p);
  w.key("orientation").begin_object().field("x", 0).field("y", 0).field("z", 0).field("w", 1);
  w.end_object().end_object();
}

void color(JsonWriter& w, double r, double g, double b, double a) {
  w.key("color").begin_object().field("r", r).field("g", g).field("b", b).field("a", a);
  w.end_object();
}

void kv(JsonWriter& w, std::string_view k, std::string_view v) {
  w.begin_object().field("key", k).field("value", v).end_object();
}

}  // namespace

std::string skeleton_scene_json(const PoseSample& s, const SkeletonInfo& sk,
                                std::string_view frame_id) {
  const size_t J = s.joint_count;
  JsonWriter w(512 + J * 260);
  w.begin_object();
  w.key("deletions").begin_array().end_array();
  w.key("entities").begin_array().begin_object();
  time_value(w, "timestamp", s.t_wall_ns);
  w.field("frame_id", frame_id).field("id", "human");
  time_value(w, "lifetime", 0);  // until replaced by the next update of "human"
  w.field("frame_locked", false);
  w.key("metadata").begin_array();
  kv(w, "seq", std::to_string(s.seq));
  kv(w, "segment_id", std::to_string(s.segment_id));
  kv(w, "frame", std::to_string(s.frame));
  w.end_array();
  for (const char* empty : {"arrows", "cubes", "cylinders", "triangles", "models"})
    w.key(empty).begin_array().end_array();
  w.key("spheres").begin_array();
  for (size_t j = 0; j < J; ++j) {
    w.begin_object();
    identity_pose_at(w, &s.joints[3 * j]);
    const double d = j == 0 ? 0.08 : 0.05;  // the root a little larger
    vec3(w, "size", d, d, d);
    color(w, 0.95, 0.55, 0.15, 1.0);
    w.end_object();
  }
  w.end_array();
  w.key("lines").begin_array().begin_object();
  w.field("type", 2);  // LINE_LIST: one segment per bone, parent to child
  static const float kOrigin[3] = {0, 0, 0};
  identity_pose_at(w, kOrigin);
  w.field("thickness", 0.025).field("scale_invariant", false);
  w.key("points").begin_array();
  for (size_t j = 0; j < J && j < sk.parents.size(); ++j) {
    const int p = sk.parents[j];
    if (p < 0 || static_cast<size_t>(p) >= J) continue;
    point(w, &s.joints[3 * static_cast<size_t>(p)]);
    point(w, &s.joints[3 * j]);
  }
  w.end_array();
  color(w, 0.2, 0.6, 1.0, 1.0);
  w.key("colors").begin_array().end_array();
  w.key("indices").begin_array().end_array();
  w.end_object().end_array();
  w.key("texts").begin_array();
  if (J > 0 && s.text_len > 0) {
    // Above the highest joint (the head in an upright pose).
    size_t top = 0;
    for (size_t j = 1; j < J; ++j)
      if (s.joints[3 * j + 1] > s.joints[3 * top + 1]) top = j;
    const float above[3] = {s.joints[3 * top], s.joints[3 * top + 1] + 0.25f,
                            s.joints[3 * top + 2]};
    w.begin_object();
    identity_pose_at(w, above);
    w.field("billboard", true).field("font_size", 0.12).field("scale_invariant", false);
    color(w, 1, 1, 1, 1);
    w.field("text", s.text_view());
    w.end_object();
  }
  w.end_array();
  w.end_object().end_array();
  w.end_object();
  return w.take();
}

JerkValue pose_jerk(std::span<const PoseSample* const, 4> s, double rate_hz) {
  JerkValue out;
  const size_t J = s[3]->joint_count;
  for (const PoseSample* p : s)
    if (p->joint_count != J) return out;
  if (J == 0) return out;
  const double k = rate_hz * rate_hz * rate_hz;
  double sum = 0;
  for (size_t j = 0; j < J; ++j) {
    double n2 = 0;
    for (size_t a = 0; a < 3; ++a) {
      const size_t i = 3 * j + a;
      // p[n] - 3 p[n-1] + 3 p[n-2] - p[n-3]
      const double d = static_cast<double>(s[3]->joints[i]) - 3.0 * s[2]->joints[i] +
                       3.0 * s[1]->joints[i] - static_cast<double>(s[0]->joints[i]);
      n2 += d * d;
    }
    const double v = std::sqrt(n2) * k;
    sum += v;
    if (v > out.max) {
      out.max = v;
      out.max_joint = static_cast<int>(j);
    }
  }
  out.mean = sum / static_cast<double>(J);
  return out;
}

std::string jerk_json(const PoseSample& s, const JerkValue& j, const SkeletonInfo& sk) {
  JsonWriter w(256);
  w.begin_object();
  time_value(w, "timestamp", s.t_wall_ns);
  w.field("seq", s.seq).field("frame", s.frame).field("segment_id", s.segment_id);
  w.field("mean_jerk", j.mean).field("max_jerk", j.max);
  const bool named = j.max_joint >= 0 && static_cast<size_t>(j.max_joint) < sk.joint_names.size();
  w.field("max_joint", named ? std::string_view(sk.joint_names[static_cast<size_t>(j.max_joint)])
                             : std::string_view());
  w.end_object();
  return w.take();
}

std::string timing_json(const PoseSample& s, double interval_ms, double period_ms,
                        double latency_ms, uint64_t viewer_dropped) {
  JsonWriter w(256);
  w.begin_object();
  time_value(w, "timestamp", s.t_wall_ns);
  w.field("seq", s.seq).field("interval_ms", interval_ms);
  w.field("jitter_ms", std::fabs(interval_ms - period_ms)).field("period_ms", period_ms);
  w.field("viewer_latency_ms", latency_ms).field("viewer_dropped", viewer_dropped);
  w.field("holding", (s.flags & transports::kFlagHold) != 0);
  w.end_object();
  return w.take();
}

std::string safety_json(const PoseSample& s) {
  JsonWriter w(256);
  w.begin_object();
  time_value(w, "timestamp", s.t_wall_ns);
  w.field("seq", s.seq);
  w.field("state", s.safety_state ? std::string_view(s.safety_state) : "no_robot");
  w.field("robot", s.safety_state != nullptr).field("motors_enabled", s.motors_enabled);
  w.field("estop", (s.flags & transports::kFlagEstop) != 0);
  w.field("hold", (s.flags & transports::kFlagHold) != 0);
  w.field("limited", (s.flags & transports::kFlagLimited) != 0);
  w.field("flags", s.flags);
  w.end_object();
  return w.take();
}

}  // namespace anim::foxglove
