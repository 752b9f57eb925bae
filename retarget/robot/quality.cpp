#include "retarget/robot/quality.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace anim::retarget {

void QualityAccumulator::add(const Retargeter& r, const RobotState& s) {
  tasks_.push_back(r.last_tasks());
  q_.push_back(s.q);
}

double mean_abs_third_difference(const std::vector<double>& x, int frames, int columns) {
  if (frames < 4 || columns <= 0) return 0.0;
  double sum = 0.0;
  for (int f = 3; f < frames; ++f)
    for (int c = 0; c < columns; ++c) {
      auto at = [&](int k) { return x[static_cast<size_t>(k) * columns + c]; };
      sum += std::abs(at(f) - 3 * at(f - 1) + 3 * at(f - 2) - at(f - 3));
    }
  return sum / (static_cast<double>(frames - 3) * columns);
}

double mean_abs_first_difference(const std::vector<double>& x, int frames, int columns) {
  if (frames < 2 || columns <= 0) return 0.0;
  double sum = 0.0;
  for (int f = 1; f < frames; ++f)
    for (int c = 0; c < columns; ++c)
      sum += std::abs(x[static_cast<size_t>(f) * columns + c] -
                      x[static_cast<size_t>(f - 1) * columns + c]);
  return sum / (static_cast<double>(frames - 1) * columns);
}

namespace {
// Mean over columns of the per-column roughness mean|d3| / mean|d1|; columns that barely move
// (mean|d1| below `still`) are skipped, their ratio is noise over noise.
double roughness(const std::vector<double>& x, int frames, int columns, double still) {
  double sum = 0.0;
  int used = 0;
  std::vector<double> col(static_cast<size_t>(frames));
  for (int c = 0; c < columns; ++c) {
    for (int f = 0; f < frames; ++f)
      col[static_cast<size_t>(f)] = x[static_cast<size_t>(f) * columns + c];
    const double d1 = mean_abs_first_difference(col, frames, 1);
    if (d1 < still) continue;
    sum += mean_abs_third_difference(col, frames, 1) / d1;
    ++used;
  }
  return used ? sum / used : 0.0;
}
}  // namespace

QualityReport QualityAccumulator::finish(double fps) const {
  QualityReport r;
  r.fps = fps;
  r.frames = static_cast<int>(tasks_.size());
  if (tasks_.empty()) return r;
  const size_t nt = tasks_[0].size();
  std::vector<size_t> pos_tasks;
  for (size_t t = 0; t < nt; ++t)
    if (tasks_[0][t].position_weight > 0) pos_tasks.push_back(t);
  double sum = 0.0;
  size_t count = 0;
  for (size_t t : pos_tasks) {
    LinkError le;
    le.link = tasks_[0][t].link;
    le.human = tasks_[0][t].human;
    for (const auto& fr : tasks_) {
      const double e = (fr[t].achieved - fr[t].target).norm();
      le.mean += e;
      le.max = std::max(le.max, e);
    }
    sum += le.mean;
    count += tasks_.size();
    le.mean /= static_cast<double>(tasks_.size());
    r.max_position_error = std::max(r.max_position_error, le.max);
    r.links.push_back(le);
  }
  r.mean_position_error = count ? sum / static_cast<double>(count) : 0.0;

  // Task-space series [T, 3 * tasks] for achieved and target points.
  const int T = r.frames;
  const int cols = static_cast<int>(3 * pos_tasks.size());
  std::vector<double> ach(static_cast<size_t>(T) * cols), tgt(static_cast<size_t>(T) * cols);
  for (int f = 0; f < T; ++f)
    for (size_t k = 0; k < pos_tasks.size(); ++k)
      for (int a = 0; a < 3; ++a) {
        ach[static_cast<size_t>(f) * cols + 3 * k + a] =
            tasks_[static_cast<size_t>(f)][pos_tasks[k]].achieved[a];
        tgt[static_cast<size_t>(f) * cols + 3 * k + a] =
            tasks_[static_cast<size_t>(f)][pos_tasks[k]].target[a];
      }
  const double f3 = fps * fps * fps;
  r.task_jerk_robot = mean_abs_third_difference(ach, T, cols) * f3;
  r.task_jerk_human = mean_abs_third_difference(tgt, T, cols) * f3;
  r.task_jerk_ratio = r.task_jerk_human > 0 ? r.task_jerk_robot / r.task_jerk_human : 0.0;

  const int n = q_.empty() ? 0 : static_cast<int>(q_[0].size());
  std::vector<double> q(static_cast<size_t>(T) * n);
  for (int f = 0; f < T; ++f)
    for (int j = 0; j < n; ++j) q[static_cast<size_t>(f) * n + j] = q_[static_cast<size_t>(f)][j];
  r.joint_jerk_rad_s3 = mean_abs_third_difference(q, T, n) * f3;
  // "Still" thresholds: 1e-4 rad or 1e-4 m per frame on average.
  r.roughness_joints = roughness(q, T, n, 1e-4);
  // Human side root-relative: joint angles carry no global translation, and the smooth forward
  // travel of a walk would otherwise make the human look artificially smooth.
  std::vector<double> rel = tgt;
  int root_task = -1;
  for (size_t k = 0; k < pos_tasks.size(); ++k)
    if (tasks_[0][pos_tasks[k]].is_root) root_task = static_cast<int>(k);
  if (root_task >= 0)
    for (int f = 0; f < T; ++f)
      for (size_t k = 0; k < pos_tasks.size(); ++k)
        for (int a = 0; a < 3; ++a)
          rel[static_cast<size_t>(f) * cols + 3 * k + a] -=
              tgt[static_cast<size_t>(f) * cols + 3 * root_task + a];
  r.roughness_human = roughness(rel, T, cols, 1e-4);
  r.roughness_ratio = r.roughness_human > 0 ? r.roughness_joints / r.roughness_human : 0.0;
  return r;
}

std::string format_report(const QualityReport& r) {
  std::string s;
  char buf[256];
  std::snprintf(buf, sizeof buf, "frames %d at %.1f fps\n", r.frames, r.fps);
  s += buf;
  std::snprintf(buf, sizeof buf, "position error (m): mean %.4f  max %.4f\n", r.mean_position_error,
                r.max_position_error);
  s += buf;
  for (const auto& l : r.links) {
    std::snprintf(buf, sizeof buf, "  %-28s <- %-14s mean %.4f  max %.4f\n", l.link.c_str(),
                  l.human.c_str(), l.mean, l.max);
    s += buf;
  }
  std::snprintf(buf, sizeof buf,
                "task-space jerk (m/s^3): robot %.3f  human targets %.3f  ratio %.3f\n",
                r.task_jerk_robot, r.task_jerk_human, r.task_jerk_ratio);
  s += buf;
  std::snprintf(buf, sizeof buf,
                "roughness mean|d3|/mean|d1|: joints %.5f  human %.5f  ratio %.3f\n",
                r.roughness_joints, r.roughness_human, r.roughness_ratio);
  s += buf;
  std::snprintf(buf, sizeof buf, "joint jerk (rad/s^3, mean): %.3f\n", r.joint_jerk_rad_s3);
  s += buf;
  return s;
}

}  // namespace anim::retarget
