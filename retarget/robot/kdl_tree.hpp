#pragma once
// Builds an orocos-kdl tree from a loaded RobotModel (Debian's kdl_parser is not needed: the
// model already holds every URDF origin and axis). Used to cross-check our kinematics and for
// callers that want KDL's solvers.
#include <kdl/tree.hpp>

#include "retarget/robot/robot_model.hpp"

namespace anim::retarget {

// Segment names are link names; actuated joints keep their URDF names.
Result<KDL::Tree> make_kdl_tree(const RobotModel& model);

}  // namespace anim::retarget
