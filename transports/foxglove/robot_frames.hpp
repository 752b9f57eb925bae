#pragma once
// The robot on the viewer: forward kinematics of the published (post-safety) joint positions a
// pose sample carries, turned into a foxglove.FrameTransforms (one transform per URDF link) and
// a foxglove.SceneUpdate (a sphere per link origin, a line from each link to its parent).
// Runs on the viewer's I/O thread only: the publisher thread just copies q and the base pose
// into the sample (scene.hpp), so the FK never costs the real-time thread anything.
//
// Frames (docs/protocol.md "Foxglove WebSocket"): "motion" (the skeleton's) -> "robot_world"
// (the retargeter's world frame, placed beside the skeleton by a fixed offset) -> the base link
// (the `joints` message's root pose) -> every other link from its URDF parent.
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "retarget/robot/robot_model.hpp"
#include "runtime/core/status.hpp"
#include "transports/foxglove/scene.hpp"

namespace anim::foxglove {

// Where "robot_world" sits in "motion" [m]: 1.2 m to the skeleton's right (-y), so the two
// stand side by side instead of inside each other (the retargeter follows the human's root).
inline constexpr std::array<double, 3> kRobotWorldOffset{0.0, -1.2, 0.0};
inline constexpr const char* kRobotWorldFrame = "robot_world";

class RobotFrames {
 public:
  // Refuses a robot with more joints than a PoseSample carries.
  static Result<RobotFrames> create(retarget::RobotModel model);

  const retarget::RobotModel& model() const { return model_; }
  size_t link_count() const { return model_.links().size(); }

  // FK of the sample's robot fields (robot_q in URDF joint order, robot_root_*); false when the
  // sample carries no robot pose or a different joint count. After the first call it does not
  // allocate.
  bool update(const PoseSample& s);
  // World poses ("robot_world") of every link, from the last update().
  const std::vector<Eigen::Isometry3d>& world() const { return world_; }

  // foxglove.FrameTransforms for the last update(), stamped with the sample's t_wall_ns.
  std::string transforms_json(const PoseSample& s) const;
  // foxglove.SceneUpdate: entity "robot" in frame robot_world; metadata seq, segment_id.
  std::string scene_json(const PoseSample& s) const;

 private:
  explicit RobotFrames(retarget::RobotModel m) : model_(std::move(m)) {}
  retarget::RobotModel model_;
  Eigen::VectorXd q_;
  std::vector<Eigen::Isometry3d> world_;
};

}  // namespace anim::foxglove
