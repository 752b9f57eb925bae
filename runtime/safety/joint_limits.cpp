#include "runtime/safety/joint_limits.hpp"

#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>

namespace anim::safety {
namespace {

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

Status check_span(std::size_t got, std::size_t want, const char* what) {
  if (got != 0 && got != want) {
    return error(Errc::kInvalidArgument, std::string("joint limits: '") + what + "' has " +
                                             std::to_string(got) + " entries, expected " +
                                             std::to_string(want) + " (one per joint name)");
  }
  return Status::ok();
}

// Names of the <joint> elements that are direct children of <robot>, in document order
// (urdfdom keeps joints in a name-sorted map; robots, their drivers and the retargeter use the
// file order). A small tag scanner: comments, <?..?>, <!..> skipped; nested <joint> elements
// (e.g. inside <transmission>) ignored.
std::vector<std::string> top_level_joint_order(const std::string& xml) {
  std::vector<std::string> names;
  int depth = 0;
  std::size_t i = 0;
  while ((i = xml.find('<', i)) != std::string::npos) {
    if (xml.compare(i, 4, "<!--") == 0) {
      const std::size_t e = xml.find("-->", i + 4);
      if (e == std::string::npos) break;
      i = e + 3;
      continue;
    }
    const std::size_t close = xml.find('>', i);
    if (close == std::string::npos) break;
    const char c1 = i + 1 < xml.size() ? xml[i + 1] : '\0';
    if (c1 == '?' || c1 == '!') {
      i = close + 1;
      continue;
    }
    if (c1 == '/') {
      --depth;
      i = close + 1;
      continue;
    }
    const bool self_closing = xml[close - 1] == '/';
    std::size_t ne = i + 1;
    while (ne < close && !std::isspace(static_cast<unsigned char>(xml[ne])) && xml[ne] != '/' &&
           xml[ne] != '>') {
      ++ne;
    }
    const std::string tag = xml.substr(i + 1, ne - i - 1);
    if (tag == "joint" && depth == 1) {
      const std::string tagtext = xml.substr(i, close - i);
      const std::size_t a = tagtext.find("name");
      if (a != std::string::npos) {
        const std::size_t q = tagtext.find_first_of("\"'", a);
        if (q != std::string::npos) {
          const std::size_t q2 = tagtext.find(tagtext[q], q + 1);
          if (q2 != std::string::npos) names.push_back(tagtext.substr(q + 1, q2 - q - 1));
        }
      }
    }
    if (!self_closing) ++depth;
    i = close + 1;
  }
  return names;
}

}  // namespace

Result<std::vector<JointLimits>> limits_from_arrays(std::span<const std::string> names,
                                                    std::span<const double> lower,
                                                    std::span<const double> upper,
                                                    std::span<const double> velocity,
                                                    std::span<const double> effort) {
  if (lower.size() != upper.size()) {
    return error(Errc::kInvalidArgument, "joint limits: 'lower' and 'upper' differ in length");
  }
  for (auto [n, w] : {std::pair{lower.size(), "lower"}, std::pair{velocity.size(), "velocity"},
                      std::pair{effort.size(), "effort"}}) {
    if (auto st = check_span(n, names.size(), w); !st) return st;
  }
  std::vector<JointLimits> out(names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    JointLimits& j = out[i];
    j.name = names[i];
    if (!lower.empty() && !std::isnan(lower[i]) && !std::isnan(upper[i])) {
      if (!(lower[i] < upper[i])) {
        return error(Errc::kInvalidArgument, "joint limits: joint '" + j.name + "' lower " +
                                                 num(lower[i]) + " is not below upper " +
                                                 num(upper[i]));
      }
      j.has_position_limits = true;
      j.min_position = lower[i];
      j.max_position = upper[i];
    }
    if (!velocity.empty() && std::isfinite(velocity[i]) && velocity[i] > 0.0) {
      j.has_velocity_limits = true;
      j.max_velocity = velocity[i];
    }
    if (!effort.empty() && std::isfinite(effort[i]) && effort[i] > 0.0) {
      j.has_effort_limits = true;
      j.max_effort = effort[i];
    }
  }
  return out;
}

Result<std::vector<JointLimits>> limits_from_urdf(const urdf::ModelInterface& model,
                                                  std::span<const std::string> joint_names) {
  std::vector<std::string> names(joint_names.begin(), joint_names.end());
  if (names.empty()) {
    for (const auto& [name, joint] : model.joints_) {
      if (!joint || joint->mimic) continue;
      const int t = joint->type;
      if (t == urdf::Joint::REVOLUTE || t == urdf::Joint::CONTINUOUS ||
          t == urdf::Joint::PRISMATIC) {
        names.push_back(name);
      }
    }
  }
  std::vector<JointLimits> out;
  out.reserve(names.size());
  for (const auto& name : names) {
    auto joint = model.getJoint(name);
    if (!joint) {
      return error(Errc::kNotFound, "joint limits: URDF model '" + model.getName() +
                                        "' has no joint '" + name + "'");
    }
    JointLimits j;
    j.name = name;
    const auto& lim = joint->limits;
    const bool bounded =
        joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::PRISMATIC;
    if (lim) {
      if (bounded) {
        if (!(lim->lower < lim->upper)) {
          return error(Errc::kInvalidArgument, "joint limits: URDF joint '" + name +
                                                   "' has lower " + num(lim->lower) + " >= upper " +
                                                   num(lim->upper));
        }
        j.has_position_limits = true;
        j.min_position = lim->lower;
        j.max_position = lim->upper;
      }
      if (lim->velocity > 0.0) {  // urdfdom stores 0 when the attribute is absent
        j.has_velocity_limits = true;
        j.max_velocity = lim->velocity;
      }
      if (lim->effort > 0.0) {
        j.has_effort_limits = true;
        j.max_effort = lim->effort;
      }
    }
    out.push_back(std::move(j));
  }
  return out;
}

Result<std::vector<JointLimits>> limits_from_urdf_file(const std::string& path,
                                                       std::span<const std::string> joint_names) {
  std::ifstream f(path);
  if (!f) return error(Errc::kIoError, "joint limits: cannot open URDF '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string xml = ss.str();
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    return error(Errc::kParseError, "joint limits: cannot parse URDF '" + path + "': " + e.what());
  }
  if (!model) {
    return error(Errc::kParseError, "joint limits: cannot parse URDF '" + path +
                                        "' (urdfdom rejected it; see its console output)");
  }
  if (!joint_names.empty()) return limits_from_urdf(*model, joint_names);
  std::vector<std::string> order;
  for (const auto& name : top_level_joint_order(xml)) {
    auto j = model->getJoint(name);
    if (!j || j->mimic) continue;
    if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS ||
        j->type == urdf::Joint::PRISMATIC) {
      order.push_back(name);
    }
  }
  return limits_from_urdf(*model, order);
}

Status validate_for_limiter(std::span<const JointLimits> joints) {
  if (joints.empty()) return error(Errc::kInvalidArgument, "safety: no joints configured");
  for (const auto& j : joints) {
    const std::string who = "safety: joint '" + j.name + "': ";
    if (j.has_position_limits && !(std::isfinite(j.min_position) && std::isfinite(j.max_position) &&
                                   j.min_position < j.max_position)) {
      return error(Errc::kInvalidArgument, who + "min_position " + num(j.min_position) +
                                               " must be finite and below max_position " +
                                               num(j.max_position));
    }
    const struct {
      bool has;
      double value;
      const char* key;
    } req[] = {{j.has_velocity_limits, j.max_velocity, "max_velocity"},
               {j.has_acceleration_limits, j.max_acceleration, "max_acceleration"},
               {j.has_jerk_limits, j.max_jerk, "max_jerk"}};
    for (const auto& r : req) {
      if (!r.has) {
        return error(Errc::kInvalidArgument,
                     who + "no " + r.key +
                         " (the limiter needs velocity, acceleration and jerk limits on every "
                         "joint; set it in [safety.joint_limits." +
                         j.name + "] or [safety.default_limits])");
      }
      if (!(std::isfinite(r.value) && r.value > 0.0)) {
        return error(Errc::kInvalidArgument,
                     who + r.key + " must be finite and > 0, got " + num(r.value));
      }
    }
  }
  return Status::ok();
}

}  // namespace anim::safety
