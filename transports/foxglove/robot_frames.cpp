#include "transports/foxglove/robot_frames.hpp"

#include "transports/foxglove/json_writer.hpp"

namespace anim::foxglove {
namespace {

void stamp(JsonWriter& w, int64_t ns) {
  if (ns < 0) ns = 0;
  w.key("timestamp").begin_object();
  w.field("sec", ns / 1000000000).field("nsec", ns % 1000000000);
  w.end_object();
}

void xyz(JsonWriter& w, std::string_view k, const Eigen::Vector3d& v) {
  w.key(k).begin_object().field("x", v.x()).field("y", v.y()).field("z", v.z()).end_object();
}

void point(JsonWriter& w, const Eigen::Vector3d& v) {
  w.begin_object().field("x", v.x()).field("y", v.y()).field("z", v.z()).end_object();
}

void quat(JsonWriter& w, std::string_view k, const Eigen::Quaterniond& q) {
  w.key(k).begin_object().field("x", q.x()).field("y", q.y()).field("z", q.z()).field("w", q.w());
  w.end_object();
}

void transform(JsonWriter& w, int64_t ns, std::string_view parent, std::string_view child,
               const Eigen::Vector3d& t, const Eigen::Quaterniond& q) {
  w.begin_object();
  stamp(w, ns);
  w.field("parent_frame_id", parent).field("child_frame_id", child);
  xyz(w, "translation", t);
  quat(w, "rotation", q);
  w.end_object();
}

void color(JsonWriter& w, double r, double g, double b) {
  w.key("color").begin_object().field("r", r).field("g", g).field("b", b).field("a", 1.0);
  w.end_object();
}

void identity_pose(JsonWriter& w, const Eigen::Vector3d& at) {
  w.key("pose").begin_object();
  xyz(w, "position", at);
  quat(w, "orientation", Eigen::Quaterniond::Identity());
  w.end_object();
}

}  // namespace

Result<RobotFrames> RobotFrames::create(retarget::RobotModel model) {
  if (static_cast<size_t>(model.dof()) > PoseSample::kMaxRobotJoints)
    return error(Errc::kInvalidArgument,
                 "viewer: robot " + model.name() + " has " + std::to_string(model.dof()) +
                     " joints, more than the " + std::to_string(PoseSample::kMaxRobotJoints) +
                     " the viewer carries");
  RobotFrames f(std::move(model));
  f.q_.setZero(f.model_.dof());
  f.world_.assign(f.model_.links().size(), Eigen::Isometry3d::Identity());
  return f;
}

bool RobotFrames::update(const PoseSample& s) {
  if (s.robot_dof == 0 || s.robot_dof != static_cast<size_t>(model_.dof())) return false;
  for (int j = 0; j < model_.dof(); ++j) q_[j] = s.robot_q[static_cast<size_t>(j)];
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.translation() =
      Eigen::Vector3d(s.robot_root_pos[0], s.robot_root_pos[1], s.robot_root_pos[2]);
  // x y z w in the sample; Eigen's constructor takes w first.
  Eigen::Quaterniond r(s.robot_root_quat[3], s.robot_root_quat[0], s.robot_root_quat[1],
                       s.robot_root_quat[2]);
  if (r.norm() < 1e-9) return false;
  base.linear() = r.normalized().toRotationMatrix();
  model_.forward_kinematics(base, q_, world_);
  return true;
}

std::string RobotFrames::transforms_json(const PoseSample& s) const {
  const auto& links = model_.links();
  JsonWriter w(256 + 230 * (links.size() + 1));
  w.begin_object().key("transforms").begin_array();
  const Eigen::Vector3d off(kRobotWorldOffset[0], kRobotWorldOffset[1], kRobotWorldOffset[2]);
  transform(w, s.t_wall_ns, "motion", kRobotWorldFrame, off, Eigen::Quaterniond::Identity());
  for (size_t i = 0; i < links.size(); ++i) {
    const int p = links[i].parent;
    // Each link relative to its URDF parent (the base relative to robot_world), as a
    // robot_state_publisher would send it; composing them gives back world_.
    const Eigen::Isometry3d local =
        p < 0 ? world_[i] : world_[static_cast<size_t>(p)].inverse() * world_[i];
    transform(w, s.t_wall_ns,
              p < 0 ? std::string_view(kRobotWorldFrame)
                    : std::string_view(links[static_cast<size_t>(p)].name),
              links[i].name, local.translation(), Eigen::Quaterniond(local.rotation()));
  }
  w.end_array().end_object();
  return w.take();
}

std::string RobotFrames::scene_json(const PoseSample& s) const {
  const auto& links = model_.links();
  JsonWriter w(768 + 260 * links.size());
  w.begin_object();
  w.key("deletions").begin_array().end_array();
  w.key("entities").begin_array().begin_object();
  stamp(w, s.t_wall_ns);
  w.field("frame_id", kRobotWorldFrame).field("id", "robot");
  w.key("lifetime").begin_object().field("sec", 0).field("nsec", 0).end_object();
  w.field("frame_locked", false);
  w.key("metadata").begin_array();
  w.begin_object().field("key", "seq").field("value", std::to_string(s.seq)).end_object();
  w.begin_object().field("key", "segment_id").field("value", std::to_string(s.segment_id));
  w.end_object();
  w.begin_object().field("key", "robot").field("value", model_.name()).end_object();
  w.end_array();
  for (const char* empty : {"arrows", "cubes", "cylinders", "triangles", "texts", "models"})
    w.key(empty).begin_array().end_array();
  w.key("spheres").begin_array();
  for (size_t i = 0; i < links.size(); ++i) {
    w.begin_object();
    identity_pose(w, world_[i].translation());
    const double d = i == 0 ? 0.07 : 0.04;
    w.key("size").begin_object().field("x", d).field("y", d).field("z", d).end_object();
    color(w, 0.55, 0.9, 0.55);
    w.end_object();
  }
  w.end_array();
  w.key("lines").begin_array().begin_object();
  w.field("type", 2);  // LINE_LIST: link origin to its parent's
  identity_pose(w, Eigen::Vector3d::Zero());
  w.field("thickness", 0.02).field("scale_invariant", false);
  w.key("points").begin_array();
  for (size_t i = 0; i < links.size(); ++i) {
    const int p = links[i].parent;
    if (p < 0) continue;
    point(w, world_[static_cast<size_t>(p)].translation());
    point(w, world_[i].translation());
  }
  w.end_array();
  color(w, 0.35, 0.75, 0.4);
  w.key("colors").begin_array().end_array();
  w.key("indices").begin_array().end_array();
  w.end_object().end_array();
  w.end_object().end_array();
  w.end_object();
  return w.take();
}

}  // namespace anim::foxglove
