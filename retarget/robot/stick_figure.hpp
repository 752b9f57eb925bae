#pragma once
// Robot link world positions per frame, for drawing the robot as a stick figure next to the human
// (the renderer draws a segment from every link to its parent link).
#include <string>
#include <vector>

#include "retarget/robot/retargeter.hpp"

namespace anim::retarget {

struct StickFigure {
  std::vector<std::string> names;  // link names (RobotModel::links() order)
  std::vector<int> parents;        // parent link index, -1 for the base
  int frames = 0;
  // [frames, links, 3] row-major, metres. In the human frame (y up, forward +z) when built with
  // human_frame = true, so it overlays the human skeleton directly; else the robot frame (z up).
  std::vector<float> positions;
};

StickFigure robot_stick_figure(const RobotModel& model, const std::vector<RobotState>& states,
                               bool human_frame = true, char human_up = 'y');

}  // namespace anim::retarget
