#include "retarget/robot/robot_model.hpp"

#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

namespace anim::retarget {
namespace {

// urdfdom keeps joints in a std::map (alphabetical), but users expect q in the order the joints
// appear in the file (that is what every Unitree tool, GMR and MuJoCo use). Scan the text for
// <joint ... name="..."> tags outside comments; the first occurrence wins (<transmission> blocks
// that mention joints again come later in real files).
std::vector<std::string> joint_names_in_file_order(const std::string& xml) {
  std::string s;
  s.reserve(xml.size());
  for (size_t i = 0; i < xml.size();) {
    if (xml.compare(i, 4, "<!--") == 0) {
      const size_t end = xml.find("-->", i + 4);
      if (end == std::string::npos) break;
      i = end + 3;
    } else {
      s.push_back(xml[i++]);
    }
  }
  std::vector<std::string> names;
  for (size_t pos = s.find("<joint"); pos != std::string::npos; pos = s.find("<joint", pos + 6)) {
    const char after = pos + 6 < s.size() ? s[pos + 6] : '>';
    if (!(after == ' ' || after == '\t' || after == '\n' || after == '\r')) continue;
    const size_t close = s.find('>', pos);
    if (close == std::string::npos) break;
    const std::string tag = s.substr(pos, close - pos);
    size_t n = tag.find("name");
    while (n != std::string::npos) {
      size_t k = n + 4;
      while (k < tag.size() && (tag[k] == ' ' || tag[k] == '\t')) ++k;
      if (k < tag.size() && tag[k] == '=') {
        ++k;
        while (k < tag.size() && (tag[k] == ' ' || tag[k] == '\t')) ++k;
        if (k < tag.size() && (tag[k] == '"' || tag[k] == '\'')) {
          const char quote = tag[k];
          const size_t e = tag.find(quote, k + 1);
          if (e != std::string::npos) names.push_back(tag.substr(k + 1, e - k - 1));
        }
        break;
      }
      n = tag.find("name", n + 4);
    }
  }
  return names;
}

Eigen::Isometry3d to_iso(const urdf::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  Eigen::Quaterniond q(p.rotation.w, p.rotation.x, p.rotation.y, p.rotation.z);
  t.linear() = q.normalized().toRotationMatrix();
  return t;
}

}  // namespace

Result<RobotModel> RobotModel::load_urdf_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return error(Errc::kNotFound, "cannot open URDF '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  return load_urdf_string(ss.str(), path);
}

Result<RobotModel> RobotModel::load_urdf_string(const std::string& xml,
                                                const std::string& name_for_errors) {
  urdf::ModelInterfaceSharedPtr m;
  try {
    m = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    return error(Errc::kParseError, name_for_errors + ": URDF parse failed: " + e.what());
  }
  if (!m || !m->getRoot())
    return error(Errc::kParseError,
                 name_for_errors + ": not a valid URDF (urdfdom rejected it; see its message)");

  RobotModel out;
  out.name_ = m->getName();
  out.source_ = name_for_errors;
  out.xml_ = xml;

  // The base: skip a "world" root attached by a floating joint (Unitree files do this).
  urdf::LinkConstSharedPtr base = m->getRoot();
  if (base->child_joints.size() == 1 && base->child_joints[0]->type == urdf::Joint::FLOATING) {
    base = m->getLink(base->child_joints[0]->child_link_name);
    if (!base) return error(Errc::kParseError, name_for_errors + ": floating joint without child");
  }

  const std::vector<std::string> order = joint_names_in_file_order(xml);
  std::map<std::string, size_t> file_pos;
  for (size_t i = 0; i < order.size(); ++i) file_pos.emplace(order[i], i);
  auto pos_of = [&](const std::string& j) {
    auto it = file_pos.find(j);
    return it == file_pos.end() ? order.size() : it->second;
  };

  // Depth-first from the base, children in file order, so parents precede children.
  struct Pending {
    urdf::LinkConstSharedPtr link;
    int parent;
    urdf::JointConstSharedPtr joint;
  };
  std::vector<Pending> stack{{base, -1, nullptr}};
  std::vector<std::pair<size_t, int>> actuated;  // (file position, link index)
  std::vector<RobotJoint> joints_tmp;
  while (!stack.empty()) {
    Pending p = stack.back();
    stack.pop_back();
    RobotLink l;
    l.name = p.link->name;
    l.parent = p.parent;
    const int idx = static_cast<int>(out.links_.size());
    if (p.joint) {
      l.origin = to_iso(p.joint->parent_to_joint_origin_transform);
      const auto& j = *p.joint;
      if (j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS ||
          j.type == urdf::Joint::PRISMATIC) {
        RobotJoint rj;
        rj.name = j.name;
        rj.type = j.type == urdf::Joint::REVOLUTE     ? JointType::kRevolute
                  : j.type == urdf::Joint::CONTINUOUS ? JointType::kContinuous
                                                      : JointType::kPrismatic;
        Eigen::Vector3d a(j.axis.x, j.axis.y, j.axis.z);
        if (!(a.norm() > 1e-9) || !a.allFinite())
          return error(Errc::kParseError,
                       name_for_errors + ": joint '" + j.name + "' has a zero/invalid axis");
        rj.axis = a.normalized();
        if (j.limits) {
          if (rj.type != JointType::kContinuous) {
            rj.lower = j.limits->lower;
            rj.upper = j.limits->upper;
            if (!(rj.lower <= rj.upper))
              return error(Errc::kParseError, name_for_errors + ": joint '" + j.name +
                                                  "' has lower limit > upper limit");
          }
          rj.max_velocity = j.limits->velocity;
          rj.max_effort = j.limits->effort;
        }
        rj.child_link = idx;
        l.joint = static_cast<int>(joints_tmp.size());
        joints_tmp.push_back(rj);
        actuated.emplace_back(pos_of(j.name), l.joint);
      } else if (j.type != urdf::Joint::FIXED) {
        return error(Errc::kUnsupported,
                     name_for_errors + ": joint '" + j.name +
                         "' is floating/planar below the base; only "
                         "revolute, continuous, prismatic and fixed are supported");
      }
    }
    out.links_.push_back(l);
    std::vector<urdf::JointConstSharedPtr> kids(p.link->child_joints.begin(),
                                                p.link->child_joints.end());
    // Reverse file order on the stack so the first child in the file is visited first.
    std::sort(kids.begin(), kids.end(),
              [&](const auto& a, const auto& b) { return pos_of(a->name) > pos_of(b->name); });
    for (const auto& cj : kids) {
      auto child = m->getLink(cj->child_link_name);
      if (!child) continue;
      stack.push_back({child, idx, cj});
    }
  }
  // Renumber actuated joints in file order.
  std::sort(actuated.begin(), actuated.end());
  std::vector<int> remap(joints_tmp.size());
  for (size_t k = 0; k < actuated.size(); ++k) {
    remap[static_cast<size_t>(actuated[k].second)] = static_cast<int>(k);
    out.joints_.push_back(joints_tmp[static_cast<size_t>(actuated[k].second)]);
  }
  for (auto& l : out.links_)
    if (l.joint >= 0) l.joint = remap[static_cast<size_t>(l.joint)];
  if (out.joints_.empty())
    return error(Errc::kParseError, name_for_errors + ": URDF has no actuated joints");
  return out;
}

int RobotModel::link_index(std::string_view name) const {
  for (size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return static_cast<int>(i);
  return -1;
}

int RobotModel::joint_index(std::string_view name) const {
  for (size_t i = 0; i < joints_.size(); ++i)
    if (joints_[i].name == name) return static_cast<int>(i);
  return -1;
}

std::vector<std::string> RobotModel::joint_names() const {
  std::vector<std::string> n;
  for (const auto& j : joints_) n.push_back(j.name);
  return n;
}

std::vector<std::string> RobotModel::link_names() const {
  std::vector<std::string> n;
  for (const auto& l : links_) n.push_back(l.name);
  return n;
}

void RobotModel::forward_kinematics(const Eigen::Isometry3d& base, const Eigen::VectorXd& q,
                                    std::vector<Eigen::Isometry3d>& out) const {
  out.resize(links_.size());
  for (size_t i = 0; i < links_.size(); ++i) {
    const RobotLink& l = links_[i];
    if (l.parent < 0) {
      out[i] = base;
      continue;
    }
    Eigen::Isometry3d t = out[static_cast<size_t>(l.parent)] * l.origin;
    if (l.joint >= 0) {
      const RobotJoint& j = joints_[static_cast<size_t>(l.joint)];
      const double v = q[l.joint];
      if (j.type == JointType::kPrismatic) {
        t.translation() += t.linear() * (j.axis * v);
      } else {
        t.linear() = t.linear() * Eigen::AngleAxisd(v, j.axis).toRotationMatrix();
      }
    }
    out[i] = t;
  }
}

void RobotModel::clamp_to_limits(Eigen::VectorXd& q) const {
  for (int i = 0; i < dof(); ++i) {
    const RobotJoint& j = joints_[static_cast<size_t>(i)];
    q[i] = std::clamp(q[i], j.lower, j.upper);
  }
}

}  // namespace anim::retarget
