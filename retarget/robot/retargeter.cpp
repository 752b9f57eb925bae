#include "retarget/robot/retargeter.hpp"

#include <algorithm>
#include <cmath>

#include "retarget/robot/frames.hpp"

namespace anim::retarget {

struct Retargeter::Task {
  TaskConfig cfg;
  int link = -1;
  int human = -1;
  int anchor_human = -1, anchor_link = -1;  // relative task when anchor_link >= 0
  double scale = 1.0;
  // Orientation measurement: per robot axis, human joint indices (from, to); -1/-1 = world up.
  bool has_axis[3] = {false, false, false};
  int dir_from[3] = {-1, -1, -1};
  int dir_to[3] = {-1, -1, -1};
  int primary = 2;
  Eigen::Vector3d target_p = Eigen::Vector3d::Zero();
  Eigen::Matrix3d target_R = Eigen::Matrix3d::Identity();
  bool orient_valid = false;
};

Eigen::Vector3d human_to_robot_frame(const Eigen::Vector3d& p, char human_up) {
  if (human_up == 'z') return p;
  return {p.z(), p.x(), p.y()};
}

Eigen::Vector3d robot_to_human_frame(const Eigen::Vector3d& p, char human_up) {
  if (human_up == 'z') return p;
  return {p.y(), p.z(), p.x()};
}

Result<std::unique_ptr<Retargeter>> Retargeter::create(RobotModel model, RetargetConfig config,
                                                       std::vector<std::string> human_names) {
  std::unique_ptr<Retargeter> r(new Retargeter());
  r->model_ = std::move(model);
  r->config_ = std::move(config);
  r->human_names_ = std::move(human_names);
  if (auto s = r->bind(); !s) return s;
  return r;
}

Result<std::unique_ptr<Retargeter>> Retargeter::from_config_file(
    const std::string& config_path, std::vector<std::string> human_names,
    const std::string& urdf_override) {
  auto cfg = load_retarget_config(config_path);
  if (!cfg) return cfg.status();
  if (!urdf_override.empty()) cfg->urdf_path = urdf_override;
  auto model = RobotModel::load_urdf_file(cfg->urdf_path);
  if (!model)
    return error(model.status().code(), config_path + ": robot.urdf: " + model.status().message());
  return create(std::move(*model), std::move(*cfg), std::move(human_names));
}

int Retargeter::human_index(const std::string& n) const {
  for (size_t i = 0; i < human_names_.size(); ++i)
    if (human_names_[i] == n) return static_cast<int>(i);
  return -1;
}

Status Retargeter::bind() {
  const std::string& file = config_.source;
  if (!config_.root_link.empty() && model_.link_index(config_.root_link) != 0)
    return error(Errc::kInvalidArgument, file + ": robot.root_link '" + config_.root_link +
                                             "' is not the URDF base '" + model_.links()[0].name +
                                             "'");
  human_root_ = human_index(config_.human_root);
  if (human_root_ < 0)
    return error(Errc::kNotFound,
                 file + ": human.root '" + config_.human_root + "' is not a joint of the input");
  for (size_t i = 0; i < config_.tasks.size(); ++i) {
    auto t = bind_task(i);
    if (!t) return t.status();
    tasks_.push_back(*t);
  }
  if (auto s = check_auto_scale_joints(); !s) return s;
  if (auto s = init_joint_state(); !s) return s;
  build_link_chains();
  size_solver();
  scale_ = config_.scale;
  reset();
  return Status::ok();
}

Result<std::shared_ptr<Retargeter::Task>> Retargeter::bind_task(size_t i) const {
  const TaskConfig& tc = config_.tasks[i];
  auto t = std::make_shared<Task>();
  t->cfg = tc;
  const std::string where = config_.source + ": task[" + std::to_string(i) + "]";
  t->link = model_.link_index(tc.link);
  if (t->link < 0)
    return error(Errc::kNotFound,
                 where + ".link '" + tc.link + "' is not a link of " + model_.source());
  t->human = human_index(tc.human);
  if (t->human < 0)
    return error(Errc::kNotFound,
                 where + ".human '" + tc.human + "' is not a joint of the input skeleton");
  if (tc.relative()) {
    t->anchor_link = model_.link_index(tc.anchor_link);
    t->anchor_human = human_index(tc.anchor_human);
    if (t->anchor_link < 0)
      return error(Errc::kNotFound, where + ".anchor_link '" + tc.anchor_link +
                                        "' is not a link of " + model_.source());
    if (t->anchor_human < 0)
      return error(Errc::kNotFound, where + ".anchor_human '" + tc.anchor_human +
                                        "' is not a joint of the input skeleton");
  }
  if (tc.orientation) {
    const std::optional<HumanDirection>* axes[3] = {&tc.orientation->x, &tc.orientation->y,
                                                    &tc.orientation->z};
    for (int a = 0; a < 3; ++a) {
      if (!*axes[a]) continue;
      t->has_axis[a] = true;
      const HumanDirection& d = **axes[a];
      if (d.world_up()) continue;
      t->dir_from[a] = human_index(d.from);
      t->dir_to[a] = human_index(d.to);
      if (t->dir_from[a] < 0 || t->dir_to[a] < 0)
        return error(Errc::kNotFound, where + ".orientation: joint '" +
                                          (t->dir_from[a] < 0 ? d.from : d.to) +
                                          "' is not a joint of the input skeleton");
    }
    t->primary = tc.orientation->primary - 'x';
  }
  return t;
}

Status Retargeter::check_auto_scale_joints() const {
  const std::string& file = config_.source;
  for (const auto& n : config_.auto_scale_joints) {
    if (human_index(n) < 0)
      return error(Errc::kNotFound,
                   file + ": scale.auto_joints: '" + n + "' is not a joint of the input");
    bool mapped = false;
    for (const auto& t : tasks_) mapped |= t->cfg.human == n;
    if (!mapped)
      return error(Errc::kInvalidArgument,
                   file + ": scale.auto_joints: '" + n + "' is not mapped by any [[task]]");
  }
  return Status::ok();
}

Status Retargeter::init_joint_state() {
  const int n = model_.dof();
  q_init_ = Eigen::VectorXd::Zero(n);
  q_lo_.resize(n);
  q_hi_.resize(n);
  for (int j = 0; j < n; ++j) {
    q_lo_[j] = model_.joints()[static_cast<size_t>(j)].lower;
    q_hi_[j] = model_.joints()[static_cast<size_t>(j)].upper;
  }
  for (const auto& [name, v] : config_.initial) {
    const int j = model_.joint_index(name);
    if (j < 0)
      return error(Errc::kNotFound, config_.source + ": initial." + name +
                                        " is not an actuated joint of " + model_.source());
    q_init_[j] = v;
  }
  model_.clamp_to_limits(q_init_);
  return Status::ok();
}

void Retargeter::build_link_chains() {
  // Actuated joints on the path from the base to every link.
  link_joint_chain_.assign(model_.links().size(), {});
  for (size_t l = 0; l < model_.links().size(); ++l) {
    for (int k = static_cast<int>(l); k >= 0; k = model_.links()[static_cast<size_t>(k)].parent) {
      const int j = model_.links()[static_cast<size_t>(k)].joint;
      if (j >= 0) link_joint_chain_[l].push_back(j);
    }
  }
}

void Retargeter::size_solver() {
  const int n = model_.dof();
  int rows = 0;
  for (const auto& t : tasks_) {
    if (t->cfg.position_weight > 0) rows += 3;
    if (t->cfg.orientation_weight > 0) rows += 3;
  }
  const int cols = 6 + n;
  J_ = Eigen::MatrixXd::Zero(rows, cols);
  H_ = Eigen::MatrixXd::Zero(cols, cols);
  JtW_ = Eigen::MatrixXd::Zero(cols, rows);
  e_ = Eigen::VectorXd::Zero(rows);
  w_ = Eigen::VectorXd::Zero(rows);
  we_ = Eigen::VectorXd::Zero(rows);
  g_ = Eigen::VectorXd::Zero(cols);
  dx_ = Eigen::VectorXd::Zero(cols);
  // Sizes the factorisation's storage here, off the per-frame path. Not by assigning
  // LDLT(cols): that constructor leaves its info field unset and the move then reads it (UBSan).
  ldlt_.compute(H_);
  human_ = Eigen::Matrix3Xd::Zero(3, static_cast<Eigen::Index>(human_names_.size()));
  human_in_.assign(3 * human_names_.size(), 0.0);
  poses_.resize(model_.links().size());
  task_results_.resize(tasks_.size());
  for (size_t i = 0; i < tasks_.size(); ++i) {
    task_results_[i].link = tasks_[i]->cfg.link;
    task_results_[i].human = tasks_[i]->cfg.human;
    task_results_[i].position_weight = tasks_[i]->cfg.position_weight;
    task_results_[i].is_root = tasks_[i]->link == 0 && tasks_[i]->human == human_root_;
  }
}

void Retargeter::reset() {
  have_prev_ = false;
  q_ = q_init_;
  q_prev_ = q_init_;
  base_p_.setZero();
  base_R_.setIdentity();
  base_p_prev_.setZero();
  base_R_prev_.setIdentity();
  if (config_.scale <= 0) scale_ = 0.0;
}

void Retargeter::link_poses(const RobotState& s, std::vector<Eigen::Isometry3d>& out) const {
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.linear() = s.root_orientation.normalized().toRotationMatrix();
  base.translation() = s.root_position;
  model_.forward_kinematics(base, s.q, out);
}

void Retargeter::resolve_scale(const Eigen::Matrix3Xd& h) {
  if (scale_ > 0) return;
  // Leg length ratio: pose-independent on the human side (sum of bone lengths), measured on the
  // robot at the initial pose between the links the same joints map to.
  double human_len = 0.0, robot_len = 0.0;
  // poses_ is scratch here: solve() recomputes it before reading it.
  model_.forward_kinematics(Eigen::Isometry3d::Identity(), q_init_, poses_);
  auto robot_point = [&](const std::string& human) -> Eigen::Vector3d {
    for (const auto& t : tasks_)
      if (t->cfg.human == human) return poses_[static_cast<size_t>(t->link)].translation();
    return Eigen::Vector3d::Zero();
  };
  for (size_t i = 0; i + 1 < config_.auto_scale_joints.size(); ++i) {
    const auto& a = config_.auto_scale_joints[i];
    const auto& b = config_.auto_scale_joints[i + 1];
    int ia = -1, ib = -1;
    for (size_t k = 0; k < human_names_.size(); ++k) {
      if (human_names_[k] == a) ia = static_cast<int>(k);
      if (human_names_[k] == b) ib = static_cast<int>(k);
    }
    human_len += (h.col(ib) - h.col(ia)).norm();
    robot_len += (robot_point(b) - robot_point(a)).norm();
  }
  scale_ = human_len > 1e-6 && robot_len > 1e-6 ? robot_len / human_len : 1.0;
}

bool Retargeter::measure_orientation(const Task& t, const Eigen::Matrix3Xd& h,
                                     Eigen::Matrix3d& out) const {
  Eigen::Vector3d axis[3];
  for (int a = 0; a < 3; ++a) {
    if (!t.has_axis[a]) continue;
    axis[a] = t.dir_from[a] < 0 ? Eigen::Vector3d::UnitZ()
                                : Eigen::Vector3d(h.col(t.dir_to[a]) - h.col(t.dir_from[a]));
    const double n = axis[a].norm();
    if (!(n > 1e-9)) return false;
    axis[a] /= n;
  }
  const int p = t.primary;
  int s = -1;
  for (int a = 0; a < 3; ++a)
    if (a != p && t.has_axis[a]) s = a;
  Eigen::Vector3d sec = axis[s] - axis[s].dot(axis[p]) * axis[p];
  if (!(sec.norm() > 1e-6)) return false;
  sec.normalize();
  const int third = 3 - p - s;
  // Right-handed: e_{k+1} = e_{k+2} x e_k cyclically.
  Eigen::Vector3d cols[3];
  cols[p] = axis[p];
  cols[s] = sec;
  cols[third] = cols[(third + 1) % 3].cross(cols[(third + 2) % 3]);
  out.col(0) = cols[0];
  out.col(1) = cols[1];
  out.col(2) = cols[2];
  return true;
}

void Retargeter::compute_targets(const Eigen::Matrix3Xd& h) {
  const Eigen::Vector3d root = h.col(human_root_);
  const Eigen::Vector3d ground(0, 0, config_.ground_offset);
  for (auto& tp : tasks_) {
    Task& t = *tp;
    const double s = t.cfg.scale > 0 ? t.cfg.scale : scale_;
    // Relative tasks keep only the scaled human vector; the anchor point is added in solve().
    t.target_p = t.anchor_link >= 0
                     ? Eigen::Vector3d(s * (h.col(t.human) - h.col(t.anchor_human)))
                     : Eigen::Vector3d(scale_ * root + s * (h.col(t.human) - root) + ground);
    if (t.cfg.orientation_weight > 0) {
      Eigen::Matrix3d R;
      t.orient_valid = measure_orientation(t, h, R);
      if (t.orient_valid) t.target_R = R * t.cfg.orientation_offset.toRotationMatrix();
    }
  }
}

void Retargeter::add_point_jacobian(int row, const Eigen::Vector3d& x, int link, double sign) {
  J_.block<3, 3>(row, 0) += sign * Eigen::Matrix3d::Identity();
  J_.block<3, 3>(row, 3) += sign * -skew(x - base_p_);
  for (int j : link_joint_chain_[static_cast<size_t>(link)]) {
    const RobotJoint& jt = model_.joints()[static_cast<size_t>(j)];
    const Eigen::Isometry3d& C = poses_[static_cast<size_t>(jt.child_link)];
    const Eigen::Vector3d a = C.linear() * jt.axis;
    if (jt.type == JointType::kPrismatic)
      J_.block<3, 1>(row, 6 + j) += sign * a;
    else
      J_.block<3, 1>(row, 6 + j) += sign * a.cross(x - C.translation());
  }
}

void Retargeter::build_task_rows() {
  J_.setZero();
  int row = 0;
  for (const auto& tp : tasks_) {
    const Task& t = *tp;
    const Eigen::Isometry3d& T = poses_[static_cast<size_t>(t.link)];
    const auto& chain = link_joint_chain_[static_cast<size_t>(t.link)];
    if (t.cfg.position_weight > 0) {
      const Eigen::Vector3d x = T * t.cfg.position_offset;
      add_point_jacobian(row, x, t.link, 1.0);
      if (t.anchor_link >= 0) {
        // Error of the vector anchor -> x; its Jacobian is J(x) - J(anchor).
        const Eigen::Vector3d xa = poses_[static_cast<size_t>(t.anchor_link)].translation();
        add_point_jacobian(row, xa, t.anchor_link, -1.0);
        e_.segment<3>(row) = t.target_p - (x - xa);
      } else {
        e_.segment<3>(row) = t.target_p - x;
      }
      w_.segment<3>(row).setConstant(t.cfg.position_weight);
      row += 3;
    }
    if (t.cfg.orientation_weight > 0) {
      const double w = t.orient_valid ? t.cfg.orientation_weight : 0.0;
      e_.segment<3>(row) = t.orient_valid ? rotation_log(t.target_R * T.linear().transpose())
                                          : Eigen::Vector3d::Zero();
      w_.segment<3>(row).setConstant(w);
      J_.block<3, 3>(row, 3).setIdentity();
      for (int j : chain) {
        const RobotJoint& jt = model_.joints()[static_cast<size_t>(j)];
        if (jt.type == JointType::kPrismatic) continue;
        J_.block<3, 1>(row, 6 + j) = poses_[static_cast<size_t>(jt.child_link)].linear() * jt.axis;
      }
      row += 3;
    }
  }
}

void Retargeter::build_normal_equations(double reg, double base_reg) {
  const int n = model_.dof();
  const SolverConfig& sc = config_.solver;
  // Normal equations of: sum w |e - J dx|^2 + damping |dx|^2 + reg |q + dq - q_prev|^2
  // + posture |q + dq - q_init|^2 (+ the same pull of the base toward its previous pose).
  // Evaluated into members: written as one expression each, Eigen would heap-allocate the
  // inner product / cwise product as a temporary in every iteration.
  JtW_.noalias() = J_.transpose() * w_.asDiagonal();
  H_.noalias() = JtW_ * J_;
  we_ = w_.cwiseProduct(e_);
  g_.noalias() = J_.transpose() * we_;
  for (int k = 0; k < 6; ++k) H_(k, k) += sc.damping + base_reg;
  g_.segment<3>(0) += base_reg * (base_p_prev_ - base_p_);
  g_.segment<3>(3) += base_reg * rotation_log(base_R_prev_ * base_R_.transpose());
  for (int j = 0; j < n; ++j) {
    H_(6 + j, 6 + j) += sc.damping + reg + sc.posture_weight;
    g_[6 + j] += reg * (q_prev_[j] - q_[j]) + sc.posture_weight * (q_init_[j] - q_[j]);
    // Quadratic ramp inside `limit_margin` of each limit: joints slow down before the hard
    // clamp instead of hitting it (a hard stop is a jerk spike).
    const double lo = q_lo_[j] + sc.limit_margin, hi = q_hi_[j] - sc.limit_margin;
    if (q_[j] < lo) {
      H_(6 + j, 6 + j) += sc.limit_weight;
      g_[6 + j] += sc.limit_weight * (lo - q_[j]);
    } else if (q_[j] > hi) {
      H_(6 + j, 6 + j) += sc.limit_weight;
      g_[6 + j] += sc.limit_weight * (hi - q_[j]);
    }
  }
}

void Retargeter::solve_active_set() {
  const int n = model_.dof();
  // Joints on a limit that the step would push further out are held (active set), otherwise
  // clamping after the step would leave the rest of the body solving for a motion that never
  // happened.
  for (int pass = 0; pass < 4; ++pass) {
    ldlt_.compute(H_);
    dx_.noalias() = ldlt_.solve(g_);
    if (pass == 3) break;
    bool changed = false;
    for (int j = 0; j < n; ++j) {
      const double d = dx_[6 + j];
      if ((d < 0 && q_[j] <= q_lo_[j]) || (d > 0 && q_[j] >= q_hi_[j])) {
        H_.row(6 + j).setZero();
        H_.col(6 + j).setZero();
        H_(6 + j, 6 + j) = 1.0;
        g_[6 + j] = 0.0;
        changed = true;
      }
    }
    if (!changed) break;
  }
}

void Retargeter::apply_step(double step_limit) {
  const int n = model_.dof();
  const double max_step = dx_.tail(n).cwiseAbs().maxCoeff();
  if (max_step > step_limit) dx_ *= step_limit / max_step;
  base_p_ += dx_.segment<3>(0);
  base_R_ = rotation_exp(dx_.segment<3>(3)) * base_R_;
  q_ += dx_.tail(n);
  q_ = q_.cwiseMax(q_lo_).cwiseMin(q_hi_);
}

void Retargeter::solve() {
  const SolverConfig& sc = config_.solver;
  // The first frame starts from the initial pose, possibly far from the target: many short steps
  // keep it in the basin of the natural solution (long steps can e.g. twist a hip by 120 deg to
  // reach a foot behind the body with a knee that cannot bend backwards).
  const int iters = have_prev_ ? sc.iterations : 200;
  const double step_limit = have_prev_ ? sc.max_joint_step : 0.05;
  const double reg = have_prev_ ? sc.regularization : 0.0;
  const double base_reg = have_prev_ ? sc.base_regularization : 0.0;
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  for (int it = 0; it < iters; ++it) {
    base.linear() = base_R_;
    base.translation() = base_p_;
    model_.forward_kinematics(base, q_, poses_);
    build_task_rows();
    build_normal_equations(reg, base_reg);
    solve_active_set();
    if (!dx_.allFinite()) break;
    apply_step(step_limit);
    if (dx_.norm() < sc.tolerance) break;
  }
  // Keep the rotation orthonormal over long runs.
  base_R_ = Eigen::Quaterniond(base_R_).normalized().toRotationMatrix();
}

Status Retargeter::step(const double* human, RobotState& out) {
  const int J = num_human_joints();
  for (int i = 0; i < 3 * J; ++i)
    if (!std::isfinite(human[i]))
      return error(Errc::kInvalidArgument,
                   "retarget: non-finite human joint value (joint " +
                       (i / 3 < J ? human_names_[static_cast<size_t>(i / 3)] : std::string("?")) +
                       ")");
  for (int j = 0; j < J; ++j)
    human_.col(j) = human_to_robot_frame(
        Eigen::Vector3d(human[3 * j], human[3 * j + 1], human[3 * j + 2]), config_.human_up);
  resolve_scale(human_);
  compute_targets(human_);
  if (!have_prev_) {
    q_ = q_init_;
    base_p_ = scale_ * human_.col(human_root_) + Eigen::Vector3d(0, 0, config_.ground_offset);
    base_R_.setIdentity();
    for (const auto& t : tasks_)
      if (t->link == 0 && t->orient_valid) base_R_ = t->target_R;
    base_p_prev_ = base_p_;
    base_R_prev_ = base_R_;
    q_prev_ = q_;
  }
  solve();

  out.root_position = base_p_;
  out.root_orientation = Eigen::Quaterniond(base_R_).normalized();
  out.q = q_;
  if (have_prev_)
    out.qd = (q_ - q_prev_) * config_.fps;
  else
    out.qd.setZero(model_.dof());
  // Achieved task points, for quality reports.
  Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
  base.linear() = base_R_;
  base.translation() = base_p_;
  model_.forward_kinematics(base, q_, poses_);
  for (size_t i = 0; i < tasks_.size(); ++i) {
    task_results_[i].target =
        tasks_[i]->anchor_link >= 0
            ? Eigen::Vector3d(poses_[static_cast<size_t>(tasks_[i]->anchor_link)].translation() +
                              tasks_[i]->target_p)
            : tasks_[i]->target_p;
    task_results_[i].achieved =
        poses_[static_cast<size_t>(tasks_[i]->link)] * tasks_[i]->cfg.position_offset;
  }
  q_prev_ = q_;
  base_p_prev_ = base_p_;
  base_R_prev_ = base_R_;
  have_prev_ = true;
  return Status::ok();
}

Status Retargeter::step(const float* human, RobotState& out) {
  for (size_t i = 0; i < human_in_.size(); ++i) human_in_[i] = human[i];
  return step(human_in_.data(), out);
}

Result<RobotState> Retargeter::step(const double* human) {
  RobotState s;
  if (Status st = step(human, s); !st) return st;
  return s;
}

Result<RobotState> Retargeter::step(const float* human) {
  RobotState s;
  if (Status st = step(human, s); !st) return st;
  return s;
}

Result<RetargetTrajectory> retarget_trajectory(Retargeter& r, const float* human, int frames) {
  RetargetTrajectory out;
  out.frames = frames;
  out.dof = r.model().dof();
  const int J = r.num_human_joints();
  r.reset();
  out.states.reserve(static_cast<size_t>(frames));
  for (int f = 0; f < frames; ++f) {
    auto s = r.step(human + static_cast<size_t>(f) * 3 * J);
    if (!s) return error(s.status().code(), "frame " + std::to_string(f) + ": " + s.message());
    out.states.push_back(std::move(*s));
  }
  const int n = out.dof;
  out.q.resize(static_cast<size_t>(frames) * n);
  out.qd.assign(static_cast<size_t>(frames) * n, 0.0);
  out.root_position.resize(static_cast<size_t>(frames) * 3);
  out.root_orientation_xyzw.resize(static_cast<size_t>(frames) * 4);
  const double fps = r.config().fps;
  for (int f = 0; f < frames; ++f) {
    const RobotState& s = out.states[static_cast<size_t>(f)];
    for (int j = 0; j < n; ++j) out.q[static_cast<size_t>(f) * n + j] = s.q[j];
    for (int k = 0; k < 3; ++k)
      out.root_position[static_cast<size_t>(f) * 3 + k] = s.root_position[k];
    const auto& c = s.root_orientation.coeffs();  // x, y, z, w
    for (int k = 0; k < 4; ++k) out.root_orientation_xyzw[static_cast<size_t>(f) * 4 + k] = c[k];
  }
  if (frames >= 2) {
    for (int f = 0; f < frames; ++f) {
      const int a = std::max(0, f - 1), b = std::min(frames - 1, f + 1);
      const double dt = (b - a) / fps;
      for (int j = 0; j < n; ++j) {
        const double v =
            (out.q[static_cast<size_t>(b) * n + j] - out.q[static_cast<size_t>(a) * n + j]) / dt;
        out.qd[static_cast<size_t>(f) * n + j] = v;
        out.states[static_cast<size_t>(f)].qd[j] = v;
      }
    }
  }
  return out;
}

}  // namespace anim::retarget
