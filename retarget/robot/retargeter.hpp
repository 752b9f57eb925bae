#pragma once
// Per-frame whole-body IK from human joint positions to robot joint positions.
//
// Each frame: targets = scaled human joints (converted from the human's y-up frame to the robot's
// z-up frame), then a few damped Gauss-Newton (Levenberg-Marquardt) steps on the stacked, weighted
// task Jacobian over [base position, base rotation, q], warm-started from the previous frame, with
// a small quadratic pull toward the previous solution (anti-jitter) and joint-limit clamping after
// every step. step(human, out) does not allocate after construction once `out` has been filled
// once (test_retarget_alloc), so it can run on a real-time thread.
//
// Human frame (input): right-handed, y up, metres, the character's forward +z (so left is +x).
// Robot frame: right-handed, z up, x forward, y left (REP-103). Mapping: robot (x, y, z) =
// human (z, x, y) - a proper rotation, no mirroring.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "retarget/robot/retarget_config.hpp"
#include "retarget/robot/robot_model.hpp"
#include "runtime/core/status.hpp"

namespace anim::retarget {

struct RobotState {
  Eigen::Vector3d root_position = Eigen::Vector3d::Zero();  // base link origin, robot world
  Eigen::Quaterniond root_orientation = Eigen::Quaterniond::Identity();
  Eigen::VectorXd q;   // joint positions, URDF joint order (RobotModel::joints())
  Eigen::VectorXd qd;  // joint velocities (backward difference * fps in step(); central in batch)
};

// Converts a human-frame point (y-up, forward +z) into the robot frame (z-up, forward +x).
Eigen::Vector3d human_to_robot_frame(const Eigen::Vector3d& p_human, char human_up = 'y');
Eigen::Vector3d robot_to_human_frame(const Eigen::Vector3d& p_robot, char human_up = 'y');

class Retargeter {
 public:
  // Binds the config's tasks to robot links and to human joint indices in `human_joint_names`
  // (the order of every input frame). Errors name the config file and the offending task/key.
  static Result<std::unique_ptr<Retargeter>> create(RobotModel model, RetargetConfig config,
                                                    std::vector<std::string> human_joint_names);
  // Loads config + URDF. `urdf_override` (if non-empty) replaces the config's urdf path.
  static Result<std::unique_ptr<Retargeter>> from_config_file(
      const std::string& config_path, std::vector<std::string> human_joint_names,
      const std::string& urdf_override = "");

  const RobotModel& model() const { return model_; }
  const RetargetConfig& config() const { return config_; }
  int num_human_joints() const { return static_cast<int>(human_names_.size()); }
  double scale() const { return scale_; }  // resolved (after auto-scale on the first frame)

  // Forgets the previous frame: the next step() starts from the initial pose.
  void reset();

  // One frame: `human` holds num_human_joints()*3 values (x,y,z per joint, human frame).
  // Fills `out` (q in URDF order, qd by backward difference), reusing its vectors: from the
  // second call with the same `out` on, nothing is allocated. Non-finite input returns
  // kInvalidArgument (only that message allocates) and leaves the solver state and `out`
  // unchanged.
  Status step(const float* human, RobotState& out);
  Status step(const double* human, RobotState& out);
  // The same, returning a fresh state: allocates its two vectors every frame.
  Result<RobotState> step(const float* human);
  Result<RobotState> step(const double* human);

  // Targets of the last step (robot frame) per task, and the achieved link points.
  struct TaskResult {
    std::string link, human;
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    Eigen::Vector3d achieved = Eigen::Vector3d::Zero();
    double position_weight = 0.0;
    bool is_root = false;  // the task on the base link driven by the human root joint
  };
  const std::vector<TaskResult>& last_tasks() const { return task_results_; }

  // Link world poses for a state (robot frame).
  void link_poses(const RobotState& s, std::vector<Eigen::Isometry3d>& out) const;

 private:
  Retargeter() = default;
  struct Task;
  // Resolves the configuration against the robot and the input skeleton and sizes the solver.
  Status bind();
  int human_index(const std::string& name) const;  // -1 when not a joint of the input
  // One [[task]] with its links and human joints resolved by index.
  Result<std::shared_ptr<Task>> bind_task(size_t i) const;
  // scale.auto_joints are joints of the input that some task maps.
  Status check_auto_scale_joints() const;
  // Joint limits and the initial pose (clamped to them).
  Status init_joint_state();
  // The actuated joints between the base and every link.
  void build_link_chains();
  // Sizes the solver's matrices and the per-frame buffers, off the per-frame path.
  void size_solver();
  void resolve_scale(const Eigen::Matrix3Xd& human_robot_frame);
  void compute_targets(const Eigen::Matrix3Xd& h);
  // Damped least squares over the tasks, iterated from the previous frame's solution.
  void solve();
  // The task rows of the Jacobian J_, errors e_ and weights w_ at the current poses_.
  void build_task_rows();
  // The normal equations H_ dx = g_ with damping, regularisation, posture and limit ramps.
  void build_normal_equations(double reg, double base_reg);
  // Solves for dx_, holding joints on a limit the step would push further out (active set).
  void solve_active_set();
  // Applies dx_ (scaled to step_limit) to the base pose and the joints, clamped to the limits.
  void apply_step(double step_limit);
  void add_point_jacobian(int row, const Eigen::Vector3d& x, int link, double sign);
  bool measure_orientation(const Task& t, const Eigen::Matrix3Xd& h, Eigen::Matrix3d& out) const;

  RobotModel model_;
  RetargetConfig config_;
  std::vector<std::string> human_names_;
  std::vector<std::shared_ptr<Task>> tasks_;
  std::vector<TaskResult> task_results_;
  int human_root_ = -1;
  double scale_ = 0.0;
  bool have_prev_ = false;

  // Solver state and preallocated work space.
  Eigen::Vector3d base_p_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d base_R_ = Eigen::Matrix3d::Identity();
  Eigen::VectorXd q_, q_prev_, q_init_, q_lo_, q_hi_;
  Eigen::Vector3d base_p_prev_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d base_R_prev_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3Xd human_;        // current frame, robot frame (unscaled)
  std::vector<double> human_in_;  // float input widened to double
  std::vector<Eigen::Isometry3d> poses_;
  Eigen::MatrixXd J_, H_;
  // J^T diag(w): the factor Eigen put in a heap temporary for J^T * diag(w) * J. Grouped the same
  // way (not J^T (diag(w) J)) so the normal matrix stays bit-identical to that expression.
  Eigen::MatrixXd JtW_;
  Eigen::VectorXd e_, w_, we_, g_, dx_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
  std::vector<std::vector<int>> link_joint_chain_;  // actuated joints on the path base -> link
};

// Batch retargeting of T frames [T, J, 3] (human frame). Outputs q [T, dof] and qd (central
// differences), root positions [T,3] and orientations [T,4] (x,y,z,w).
struct RetargetTrajectory {
  int frames = 0, dof = 0;
  std::vector<double> q, qd;
  std::vector<double> root_position, root_orientation_xyzw;
  std::vector<RobotState> states;
};
Result<RetargetTrajectory> retarget_trajectory(Retargeter& r, const float* human, int frames);

}  // namespace anim::retarget
