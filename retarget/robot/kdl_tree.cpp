#include "retarget/robot/kdl_tree.hpp"

#include <kdl/frames.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>

namespace anim::retarget {
namespace {

KDL::Frame to_kdl(const Eigen::Isometry3d& t) {
  const Eigen::Matrix3d& r = t.linear();
  return KDL::Frame(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0),
                                  r(2, 1), r(2, 2)),
                    KDL::Vector(t.translation().x(), t.translation().y(), t.translation().z()));
}

}  // namespace

Result<KDL::Tree> make_kdl_tree(const RobotModel& model) {
  const auto& links = model.links();
  if (links.empty()) return error(Errc::kInvalidArgument, "make_kdl_tree: empty model");
  KDL::Tree tree(links[0].name);
  for (size_t i = 1; i < links.size(); ++i) {
    const RobotLink& l = links[i];
    const KDL::Frame origin = to_kdl(l.origin);
    KDL::Joint joint(l.name + "_fixed", KDL::Joint::None);
    if (l.joint >= 0) {
      const RobotJoint& j = model.joints()[static_cast<size_t>(l.joint)];
      // KDL wants the axis and its anchor in the parent segment frame; the tip frame is the URDF
      // origin, so segment pose(q) = origin * motion(axis, q) as in URDF.
      const KDL::Vector axis = origin.M * KDL::Vector(j.axis.x(), j.axis.y(), j.axis.z());
      joint =
          KDL::Joint(j.name, origin.p, axis,
                     j.type == JointType::kPrismatic ? KDL::Joint::TransAxis : KDL::Joint::RotAxis);
    }
    if (!tree.addSegment(KDL::Segment(l.name, joint, origin),
                         links[static_cast<size_t>(l.parent)].name))
      return error(Errc::kInternal, "make_kdl_tree: cannot add segment '" + l.name + "'");
  }
  return tree;
}

}  // namespace anim::retarget
