#include "retarget/robot/stick_figure.hpp"

namespace anim::retarget {

StickFigure robot_stick_figure(const RobotModel& model, const std::vector<RobotState>& states,
                               bool human_frame, char human_up) {
  StickFigure sf;
  for (const auto& l : model.links()) {
    sf.names.push_back(l.name);
    sf.parents.push_back(l.parent);
  }
  sf.frames = static_cast<int>(states.size());
  const size_t L = model.links().size();
  sf.positions.resize(states.size() * L * 3);
  std::vector<Eigen::Isometry3d> poses;
  for (size_t f = 0; f < states.size(); ++f) {
    Eigen::Isometry3d base = Eigen::Isometry3d::Identity();
    base.linear() = states[f].root_orientation.normalized().toRotationMatrix();
    base.translation() = states[f].root_position;
    model.forward_kinematics(base, states[f].q, poses);
    for (size_t l = 0; l < L; ++l) {
      Eigen::Vector3d p = poses[l].translation();
      if (human_frame) p = robot_to_human_frame(p, human_up);
      for (int k = 0; k < 3; ++k)
        sf.positions[(f * L + l) * 3 + static_cast<size_t>(k)] = static_cast<float>(p[k]);
    }
  }
  return sf;
}

}  // namespace anim::retarget
