#pragma once
// Retargeting quality figures: position error of the mapped links against the scaled human
// targets, and a jitter check comparing jerk (third differences) of the robot's output with the
// jerk of the human motion it follows.
//
// Jerk is compared two ways, both unit-consistent (docs/retarget.md, "Quality"):
//  - task space: mean |d3 x| * fps^3 of the achieved link points vs the same on their targets
//    (both in robot-frame metres, so directly comparable; ratio = robot / human);
//  - normalised joint space: for every trajectory the dimensionless roughness
//    R = mean|d3 x| / mean|d1 x| (a sinusoid of frequency f gives R ~ (2 pi f / fps)^2, so R
//    measures how much high-frequency content there is, independent of units and amplitude);
//    R of the joint angles vs R of the human target coordinates.
// A ratio <= 1 means the retargeting added no jitter.
#include <string>
#include <vector>

#include "retarget/robot/retargeter.hpp"

namespace anim::retarget {

struct LinkError {
  std::string link, human;
  double mean = 0.0, max = 0.0;  // metres
};

struct QualityReport {
  int frames = 0;
  double fps = 30.0;
  double mean_position_error = 0.0;  // metres, over frames and position tasks
  double max_position_error = 0.0;
  std::vector<LinkError> links;
  double task_jerk_robot = 0.0;  // m/s^3, mean over links, axes, frames
  double task_jerk_human = 0.0;
  double task_jerk_ratio = 0.0;
  double roughness_joints = 0.0;  // R over joint angles (mean over joints)
  double roughness_human = 0.0;   // R over human target coordinates (mean over coords)
  double roughness_ratio = 0.0;
  double joint_jerk_rad_s3 = 0.0;  // mean |d3 q| * fps^3, for reference
};

// Collects per-frame task results while retargeting. Call add() after every Retargeter::step().
class QualityAccumulator {
 public:
  void add(const Retargeter& r, const RobotState& s);
  QualityReport finish(double fps) const;

 private:
  std::vector<std::vector<Retargeter::TaskResult>> tasks_;
  std::vector<Eigen::VectorXd> q_;
};

// Mean over entries of |third difference| for a [T, N] row-major series (per column, then mean).
double mean_abs_third_difference(const std::vector<double>& x, int frames, int columns);
double mean_abs_first_difference(const std::vector<double>& x, int frames, int columns);

std::string format_report(const QualityReport& r);

}  // namespace anim::retarget
