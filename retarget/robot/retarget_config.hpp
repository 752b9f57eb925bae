#pragma once
// Human -> robot mapping config (TOML, config/robots/*.toml), in the spirit of GMR's IK match
// tables: each [[task]] pairs a robot link with a human joint, with position/orientation weights,
// a position offset in the link frame and an orientation offset (quaternion w,x,y,z as in GMR).
// Full key reference: docs/retarget.md.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "runtime/core/status.hpp"

namespace anim::retarget {

// A direction measured on the human: from joint `from` to joint `to`, or world up.
struct HumanDirection {
  std::string from, to;  // both empty = world up (+y of the human frame)
  bool world_up() const { return from.empty() && to.empty(); }
};

// How a human segment's orientation is measured for an orientation task: two of the robot link's
// axes are given as human directions; `primary` is matched exactly, the other is orthogonalised.
struct OrientationSpec {
  std::optional<HumanDirection> x, y, z;  // directions for the link's x / y / z axis
  char primary = 'z';
};

struct TaskConfig {
  std::string link;   // robot link name
  std::string human;  // human joint name (position source)
  double position_weight = 1.0;
  double orientation_weight = 0.0;                            // needs `orientation`
  double scale = 0.0;                                         // 0 = use the global scale
  Eigen::Vector3d position_offset = Eigen::Vector3d::Zero();  // metres, in the robot link frame
  Eigen::Quaterniond orientation_offset = Eigen::Quaterniond::Identity();  // applied on the right
  std::optional<OrientationSpec> orientation;
  // Relative task (both or neither): the target is the anchor link's current point plus the
  // scaled human vector anchor_human -> human, so limb targets follow the robot's own shoulder /
  // hip instead of the human's (robots have other proportions, e.g. wider hips).
  std::string anchor_human, anchor_link;
  bool relative() const { return !anchor_link.empty(); }
};

struct SolverConfig {
  int iterations = 4;            // Gauss-Newton steps per frame (warm-started)
  double damping = 1e-3;         // Levenberg-Marquardt damping on the step
  double regularization = 2e-3;  // pull toward the previous frame's solution (anti-jitter)
  double posture_weight = 1e-4;  // pull toward `initial` pose (keeps unobserved joints sane)
  double max_joint_step = 0.5;   // rad per iteration, clamps wild first steps
  double base_regularization = 1e-3;
  double tolerance = 1e-6;     // stop iterating when |dq| falls below this
  double limit_margin = 0.05;  // rad: soft zone inside each joint limit
  double limit_weight = 0.05;  // stiffness of the soft zone
};

struct RetargetConfig {
  std::string source;  // file path (for messages)
  std::string robot_name;
  std::string urdf_path;  // resolved (absolute or relative to the TOML's folder)
  std::string root_link;  // floating-base link; empty = the URDF base
  // Human side.
  std::string human_root;  // joint whose position drives the base task / root-relative scaling
  char human_up = 'y';     // up axis of the input ('y' or 'z'); forward is +z for y-up input
  double fps = 30.0;
  // Scale: `scale` > 0 fixes it; else "auto": robot leg length / human leg length measured on the
  // first frame from `auto_scale_joints` (human chain, e.g. hip, knee, ankle) and the robot links
  // the tasks map those joints to.
  double scale = 0.0;
  std::vector<std::string> auto_scale_joints;
  double ground_offset = 0.0;  // metres added to every target's height
  SolverConfig solver;
  std::vector<TaskConfig> tasks;
  std::map<std::string, double> initial;  // joint -> rad (GMR robot_initial_qpos)
};

// Parses a TOML file. Errors name file, line (for syntax) and key. `${ANIM_SHARED_DIR}` in the
// urdf path expands to the environment variable of that name, else to the build-time default.
Result<RetargetConfig> load_retarget_config(const std::string& path);
Result<RetargetConfig> parse_retarget_config(const std::string& toml_text,
                                             const std::string& path_for_messages);

}  // namespace anim::retarget
