#include "retarget/robot/retarget_config.hpp"

#include <toml++/toml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#ifndef ANIM_SHARED_DIR_DEFAULT
#define ANIM_SHARED_DIR_DEFAULT ""
#endif

namespace anim::retarget {
namespace {

struct Ctx {
  std::string file;
  std::string where(const toml::node& n, const std::string& key) const {
    const auto& src = n.source();
    return file + ":" + std::to_string(src.begin.line) + ": key '" + key + "'";
  }
};

Status check_keys(const Ctx& c, const toml::table& t, const std::string& prefix,
                  const std::set<std::string>& allowed) {
  for (const auto& [k, v] : t) {
    const std::string key(k.str());
    if (!allowed.count(key))
      return error(Errc::kInvalidArgument, c.where(v, prefix + key) + ": unknown key (typo?)");
  }
  return Status::ok();
}

Status get_double(const Ctx& c, const toml::table& t, const std::string& prefix, const char* key,
                  double& out) {
  const toml::node* n = t.get(key);
  if (!n) return Status::ok();
  if (auto v = n->value<double>()) {
    out = *v;
    return Status::ok();
  }
  return error(Errc::kInvalidArgument, c.where(*n, prefix + key) + ": expected a number");
}

Status get_string(const Ctx& c, const toml::table& t, const std::string& prefix, const char* key,
                  std::string& out, bool required) {
  const toml::node* n = t.get(key);
  if (!n) {
    if (required)
      return error(Errc::kInvalidArgument,
                   c.file + ": missing required key '" + prefix + key + "'");
    return Status::ok();
  }
  if (auto v = n->value<std::string>()) {
    out = *v;
    return Status::ok();
  }
  return error(Errc::kInvalidArgument, c.where(*n, prefix + key) + ": expected a string");
}

Status get_vec(const Ctx& c, const toml::node& n, const std::string& key, size_t size,
               std::vector<double>& out) {
  const toml::array* a = n.as_array();
  if (!a || a->size() != size)
    return error(Errc::kInvalidArgument,
                 c.where(n, key) + ": expected an array of " + std::to_string(size) + " numbers");
  out.clear();
  for (const auto& e : *a) {
    auto v = e.value<double>();
    if (!v) return error(Errc::kInvalidArgument, c.where(n, key) + ": elements must be numbers");
    out.push_back(*v);
  }
  return Status::ok();
}

Status get_direction(const Ctx& c, const toml::node& n, const std::string& key,
                     HumanDirection& out) {
  if (auto s = n.value<std::string>()) {
    if (*s == "up") {
      out = {};
      return Status::ok();
    }
  } else if (const toml::array* a = n.as_array(); a && a->size() == 2) {
    auto f = (*a)[0].value<std::string>();
    auto t = (*a)[1].value<std::string>();
    if (f && t && !f->empty() && !t->empty()) {
      out.from = *f;
      out.to = *t;
      return Status::ok();
    }
  }
  return error(Errc::kInvalidArgument,
               c.where(n, key) + ": expected [\"from_joint\", \"to_joint\"] or \"up\"");
}

std::string expand(const std::string& s) {
  const std::string var = "${ANIM_SHARED_DIR}";
  const size_t p = s.find(var);
  if (p == std::string::npos) return s;
  const char* env = std::getenv("ANIM_SHARED_DIR");
  const std::string dir = env && *env ? env : ANIM_SHARED_DIR_DEFAULT;
  return s.substr(0, p) + dir + s.substr(p + var.size());
}

Status parse_task(const Ctx& c, const toml::table& t, size_t i, TaskConfig& task) {
  const std::string pre = "task[" + std::to_string(i) + "].";
  if (auto s = check_keys(
          c, t, pre,
          {"link", "human", "position_weight", "orientation_weight", "scale", "position_offset",
           "orientation_offset", "orientation", "anchor_human", "anchor_link"});
      !s)
    return s;
  if (auto s = get_string(c, t, pre, "link", task.link, true); !s) return s;
  if (auto s = get_string(c, t, pre, "human", task.human, true); !s) return s;
  if (auto s = get_double(c, t, pre, "position_weight", task.position_weight); !s) return s;
  if (auto s = get_string(c, t, pre, "anchor_human", task.anchor_human, false); !s) return s;
  if (auto s = get_string(c, t, pre, "anchor_link", task.anchor_link, false); !s) return s;
  if (task.anchor_human.empty() != task.anchor_link.empty())
    return error(Errc::kInvalidArgument,
                 c.where(t, pre + "anchor_link") + ": give both anchor_human and anchor_link");
  if (auto s = get_double(c, t, pre, "orientation_weight", task.orientation_weight); !s) return s;
  if (auto s = get_double(c, t, pre, "scale", task.scale); !s) return s;
  if (task.position_weight < 0 || task.orientation_weight < 0 || task.scale < 0)
    return error(Errc::kInvalidArgument,
                 c.where(t, pre + "position_weight") + ": weights and scale must be >= 0");
  std::vector<double> v;
  if (const toml::node* n = t.get("position_offset")) {
    if (auto s = get_vec(c, *n, pre + "position_offset", 3, v); !s) return s;
    task.position_offset = Eigen::Vector3d(v[0], v[1], v[2]);
  }
  if (const toml::node* n = t.get("orientation_offset")) {
    if (auto s = get_vec(c, *n, pre + "orientation_offset", 4, v); !s) return s;
    Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);  // w, x, y, z like GMR
    if (!(q.norm() > 1e-9))
      return error(Errc::kInvalidArgument,
                   c.where(*n, pre + "orientation_offset") + ": zero quaternion");
    task.orientation_offset = q.normalized();
  }
  if (const toml::node* n = t.get("orientation")) {
    const toml::table* o = n->as_table();
    if (!o)
      return error(Errc::kInvalidArgument, c.where(*n, pre + "orientation") + ": expected a table");
    if (auto s = check_keys(c, *o, pre + "orientation.", {"x", "y", "z", "primary"}); !s) return s;
    OrientationSpec spec;
    int count = 0;
    for (const char* axis : {"x", "y", "z"}) {
      if (const toml::node* d = o->get(axis)) {
        HumanDirection dir;
        if (auto s = get_direction(c, *d, pre + "orientation." + axis, dir); !s) return s;
        (axis[0] == 'x' ? spec.x : axis[0] == 'y' ? spec.y : spec.z) = dir;
        ++count;
      }
    }
    std::string primary = "z";
    if (auto s = get_string(c, *o, pre + "orientation.", "primary", primary, false); !s) return s;
    if (count != 2)
      return error(Errc::kInvalidArgument,
                   c.where(*n, pre + "orientation") + ": give exactly two of x, y, z");
    if (primary.size() != 1 || (primary[0] == 'x' && !spec.x) || (primary[0] == 'y' && !spec.y) ||
        (primary[0] == 'z' && !spec.z))
      return error(Errc::kInvalidArgument, c.where(*n, pre + "orientation.primary") +
                                               ": must name one of the two given axes");
    spec.primary = primary[0];
    task.orientation = spec;
  }
  if (task.orientation_weight > 0 && !task.orientation)
    return error(Errc::kInvalidArgument, c.where(t, pre + "orientation_weight") +
                                             ": orientation_weight > 0 needs [task.orientation]");
  return Status::ok();
}

}  // namespace

Result<RetargetConfig> parse_retarget_config(const std::string& text, const std::string& path) {
  Ctx c{path};
  toml::table root;
  try {
    root = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << path << ":" << e.source().begin.line << ":" << e.source().begin.column << ": "
       << e.description();
    return error(Errc::kParseError, os.str());
  }
  RetargetConfig cfg;
  cfg.source = path;
  if (auto s = check_keys(c, root, "", {"robot", "human", "scale", "solver", "task", "initial"});
      !s)
    return s;

  const toml::table* robot = root["robot"].as_table();
  if (!robot) return error(Errc::kInvalidArgument, path + ": missing table [robot]");
  if (auto s = check_keys(c, *robot, "robot.", {"name", "urdf", "root_link"}); !s) return s;
  if (auto s = get_string(c, *robot, "robot.", "name", cfg.robot_name, false); !s) return s;
  if (auto s = get_string(c, *robot, "robot.", "urdf", cfg.urdf_path, true); !s) return s;
  if (auto s = get_string(c, *robot, "robot.", "root_link", cfg.root_link, false); !s) return s;
  cfg.urdf_path = expand(cfg.urdf_path);
  if (!cfg.urdf_path.empty() && std::filesystem::path(cfg.urdf_path).is_relative())
    cfg.urdf_path = (std::filesystem::path(path).parent_path() / cfg.urdf_path).string();

  const toml::table* human = root["human"].as_table();
  if (!human) return error(Errc::kInvalidArgument, path + ": missing table [human]");
  if (auto s = check_keys(c, *human, "human.", {"root", "up", "fps"}); !s) return s;
  if (auto s = get_string(c, *human, "human.", "root", cfg.human_root, true); !s) return s;
  std::string up = "y";
  if (auto s = get_string(c, *human, "human.", "up", up, false); !s) return s;
  if (up != "y" && up != "z")
    return error(Errc::kInvalidArgument,
                 c.where(*human->get("up"), "human.up") + ": must be \"y\" or \"z\"");
  cfg.human_up = up[0];
  if (auto s = get_double(c, *human, "human.", "fps", cfg.fps); !s) return s;
  if (!(cfg.fps > 0)) return error(Errc::kInvalidArgument, path + ": key 'human.fps' must be > 0");

  if (const toml::table* sc = root["scale"].as_table()) {
    if (auto s = check_keys(c, *sc, "scale.", {"value", "auto_joints", "ground_offset"}); !s)
      return s;
    if (const toml::node* v = sc->get("value")) {
      if (auto str = v->value<std::string>(); str && *str == "auto") {
        cfg.scale = 0.0;
      } else if (auto d = v->value<double>(); d && *d > 0) {
        cfg.scale = *d;
      } else {
        return error(Errc::kInvalidArgument,
                     c.where(*v, "scale.value") + ": expected a number > 0 or \"auto\"");
      }
    }
    if (const toml::node* a = sc->get("auto_joints")) {
      const toml::array* arr = a->as_array();
      if (!arr || arr->size() < 2)
        return error(Errc::kInvalidArgument,
                     c.where(*a, "scale.auto_joints") + ": expected >= 2 joint names");
      for (const auto& e : *arr) {
        auto s = e.value<std::string>();
        if (!s)
          return error(Errc::kInvalidArgument, c.where(*a, "scale.auto_joints") + ": strings");
        cfg.auto_scale_joints.push_back(*s);
      }
    }
    if (auto s = get_double(c, *sc, "scale.", "ground_offset", cfg.ground_offset); !s) return s;
  }
  if (cfg.scale == 0.0 && cfg.auto_scale_joints.empty())
    return error(Errc::kInvalidArgument,
                 path + ": [scale] needs value > 0 or auto_joints for \"auto\"");

  if (const toml::table* so = root["solver"].as_table()) {
    if (auto s = check_keys(
            c, *so, "solver.",
            {"iterations", "damping", "regularization", "posture_weight", "max_joint_step",
             "base_regularization", "tolerance", "limit_margin", "limit_weight"});
        !s)
      return s;
    double it = cfg.solver.iterations;
    if (auto s = get_double(c, *so, "solver.", "iterations", it); !s) return s;
    if (it < 1 || it > 100)
      return error(Errc::kInvalidArgument, path + ": key 'solver.iterations' must be 1..100");
    cfg.solver.iterations = static_cast<int>(it);
    for (auto [key, ptr] : {std::pair{"damping", &cfg.solver.damping},
                            {"regularization", &cfg.solver.regularization},
                            {"posture_weight", &cfg.solver.posture_weight},
                            {"max_joint_step", &cfg.solver.max_joint_step},
                            {"base_regularization", &cfg.solver.base_regularization},
                            {"tolerance", &cfg.solver.tolerance},
                            {"limit_margin", &cfg.solver.limit_margin},
                            {"limit_weight", &cfg.solver.limit_weight}}) {
      if (auto s = get_double(c, *so, "solver.", key, *ptr); !s) return s;
      if (!(*ptr >= 0))
        return error(Errc::kInvalidArgument, path + ": key 'solver." + key + "' must be >= 0");
    }
    if (!(cfg.solver.max_joint_step > 0))
      return error(Errc::kInvalidArgument, path + ": key 'solver.max_joint_step' must be > 0");
  }

  const toml::array* tasks = root["task"].as_array();
  if (!tasks || tasks->empty())
    return error(Errc::kInvalidArgument, path + ": no [[task]] entries");
  for (size_t i = 0; i < tasks->size(); ++i) {
    const toml::table* t = (*tasks)[i].as_table();
    if (!t)
      return error(Errc::kInvalidArgument,
                   path + ": task[" + std::to_string(i) + "] is not a table");
    TaskConfig task;
    if (auto s = parse_task(c, *t, i, task); !s) return s;
    cfg.tasks.push_back(std::move(task));
  }

  if (const toml::table* ini = root["initial"].as_table()) {
    for (const auto& [k, v] : *ini) {
      auto d = v.value<double>();
      if (!d)
        return error(Errc::kInvalidArgument,
                     c.where(v, "initial." + std::string(k.str())) + ": expected radians");
      cfg.initial[std::string(k.str())] = *d;
    }
  }
  return cfg;
}

Result<RetargetConfig> load_retarget_config(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return error(Errc::kNotFound, "cannot open retarget config '" + path + "'");
  std::stringstream ss;
  ss << f.rdbuf();
  return parse_retarget_config(ss.str(), path);
}

}  // namespace anim::retarget
