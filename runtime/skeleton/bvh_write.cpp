// BVH export and positions -> rotations (for exporting generated motion).
#include <Eigen/SVD>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "runtime/core/angles.hpp"
#include "runtime/skeleton/bvh.hpp"

namespace anim::skeleton {
namespace {

const char* channel_name(Channel c) {
  switch (c) {
    case Channel::kXposition:
      return "Xposition";
    case Channel::kYposition:
      return "Yposition";
    case Channel::kZposition:
      return "Zposition";
    case Channel::kXrotation:
      return "Xrotation";
    case Channel::kYrotation:
      return "Yrotation";
    case Channel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

void append_num(std::string& out, double v, int precision) {
  char buf[48];
  if (std::abs(v) < 1e-12) v = 0.0;  // avoid "-0" and denormal noise
  const int n = std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  out.append(buf, static_cast<size_t>(n));
}

void indent(std::string& out, int depth) { out.append(static_cast<size_t>(depth) * 2, ' '); }

// The Euler axes of the rotation channels (0 = X); ZXY, the Bandai order, unless the options
// name three valid axes.
std::vector<int> rotation_axes(const BvhWriteOptions& opt) {
  std::vector<int> rot_axes;
  for (Channel c : opt.rotation_order) rot_axes.push_back(static_cast<int>(c) - 3);
  if (rot_axes.size() != 3 || rot_axes[0] < 0 || rot_axes[1] < 0 || rot_axes[2] < 0 ||
      rot_axes[0] == rot_axes[1] || rot_axes[1] == rot_axes[2]) {
    rot_axes = {2, 0, 1};  // ZXY, the Bandai order
  }
  return rot_axes;
}

// Which joints get position channels: the root, and a joint whose translation ever leaves its
// OFFSET (all of them with all_joints_have_position).
std::vector<bool> position_channels(const BvhMotion& m, const BvhWriteOptions& opt) {
  const Skeleton& s = m.skeleton;
  const int J = s.num_joints();
  std::vector<bool> has_pos(static_cast<size_t>(J), opt.all_joints_have_position);
  if (J > 0) has_pos[0] = true;
  for (int j = 1; j < J; ++j) {
    for (int64_t f = 0; f < m.frames && !has_pos[static_cast<size_t>(j)]; ++f) {
      if ((m.translation(f, j) - s.offsets[static_cast<size_t>(j)]).norm() > 1e-9) {
        has_pos[static_cast<size_t>(j)] = true;
      }
    }
  }
  return has_pos;
}

// Appends "OFFSET x y z" (file units) at `depth`.
void append_offset(std::string& out, int depth, const Eigen::Vector3d& o, double inv,
                   int precision) {
  indent(out, depth);
  out += "OFFSET";
  for (int k = 0; k < 3; ++k) {
    out += ' ';
    append_num(out, o[k] * inv, precision);
  }
  out += "\n";
}

// Appends the HIERARCHY section; returns the joints in the order their channels appear in the
// MOTION lines.
std::vector<int> append_hierarchy(std::string& out, const Skeleton& s,
                                  const std::vector<bool>& has_pos,
                                  const std::vector<int>& rot_axes, double inv, int precision) {
  const int J = s.num_joints();
  out += "HIERARCHY\n";
  const auto children = s.children();
  // Iterative depth-first walk in index order (parents-first storage keeps file order stable).
  struct Item {
    int joint;
    bool close;
  };
  std::vector<Item> stack;
  std::vector<int> depth(static_cast<size_t>(J), 0);
  for (int j = J - 1; j >= 0; --j) {
    if (s.parents[static_cast<size_t>(j)] < 0) stack.push_back({j, false});
  }
  std::vector<int> order;  // joint order of the channels in the MOTION lines
  while (!stack.empty()) {
    Item it = stack.back();
    stack.pop_back();
    const auto j = static_cast<size_t>(it.joint);
    const int d = s.parents[j] < 0 ? 0 : depth[static_cast<size_t>(s.parents[j])] + 1;
    if (it.close) {
      indent(out, d);
      out += "}\n";
      continue;
    }
    depth[j] = d;
    order.push_back(it.joint);
    indent(out, d);
    out += s.parents[j] < 0 ? "ROOT " : "JOINT ";
    out += s.names[j];
    out += "\n";
    indent(out, d);
    out += "{\n";
    append_offset(out, d + 1, s.offsets[j], inv, precision);
    indent(out, d + 1);
    out += has_pos[j] ? "CHANNELS 6 Xposition Yposition Zposition" : "CHANNELS 3";
    for (int a : rot_axes) {
      out += ' ';
      out += channel_name(static_cast<Channel>(3 + a));
    }
    out += "\n";
    // BVH needs an End Site on every leaf (viewers draw the last bone to it); inner joints'
    // End Sites cannot be expressed and are dropped.
    if (children[j].empty()) {
      const bool has = j < s.has_end_site.size() && j < s.end_sites.size() && s.has_end_site[j];
      const Eigen::Vector3d e = has ? s.end_sites[j] : Eigen::Vector3d::Zero();
      indent(out, d + 1);
      out += "End Site\n";
      indent(out, d + 1);
      out += "{\n";
      append_offset(out, d + 2, e, inv, precision);
      indent(out, d + 1);
      out += "}\n";
    }
    stack.push_back({it.joint, true});
    for (auto c = children[j].rbegin(); c != children[j].rend(); ++c) stack.push_back({*c, false});
  }
  return order;
}

// Appends the MOTION section: frame count, frame time and one line of channel values a frame.
void append_motion(std::string& out, const BvhMotion& m, const std::vector<int>& order,
                   const std::vector<bool>& has_pos, const std::vector<int>& rot_axes, double inv,
                   int precision) {
  out += "MOTION\nFrames: " + std::to_string(m.frames) + "\nFrame Time: ";
  {
    // Shortest text that reads back to the same double: append_num's noise floor would turn
    // a tiny (but valid) frame time into 0, which no reader accepts.
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, m.frame_time);
    out.append(buf, r.ptr);
  }
  out += "\n";
  for (int64_t f = 0; f < m.frames; ++f) {
    bool first = true;
    for (int j : order) {
      if (has_pos[static_cast<size_t>(j)]) {
        const Eigen::Vector3d t = m.translation(f, j) * inv;
        for (int k = 0; k < 3; ++k) {
          if (!first) out += ' ';
          first = false;
          append_num(out, t[k], precision);
        }
      }
      const Eigen::Matrix3d r = m.rotation(f, j).normalized().toRotationMatrix();
      const Eigen::Vector3d e = r.eulerAngles(rot_axes[0], rot_axes[1], rot_axes[2]) * kRadToDeg;
      for (int k = 0; k < 3; ++k) {
        if (!first) out += ' ';
        first = false;
        append_num(out, e[k], precision);
      }
    }
    out += "\n";
  }
}

}  // namespace

std::string format_bvh(const BvhMotion& m, const BvhWriteOptions& opt) {
  const int J = m.skeleton.num_joints();
  const double inv = 1.0 / opt.scale;
  const std::vector<int> rot_axes = rotation_axes(opt);
  const std::vector<bool> has_pos = position_channels(m, opt);
  std::string out;
  out.reserve(static_cast<size_t>(m.frames * J) * 40 + 4096);
  const std::vector<int> order =
      append_hierarchy(out, m.skeleton, has_pos, rot_axes, inv, opt.precision);
  append_motion(out, m, order, has_pos, rot_axes, inv, opt.precision);
  return out;
}

Status write_bvh(const std::string& path, const BvhMotion& motion, const BvhWriteOptions& options) {
  if (Status s = motion.skeleton.validate(); !s) return error(s.code(), path + ": " + s.message());
  const std::string text = format_bvh(motion, options);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return error(Errc::kIoError, path + ": cannot open for writing");
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();  // the tail of the file is written here, where a full disk shows
  if (!out) return error(Errc::kIoError, path + ": write failed");
  return Status::ok();
}

Result<BvhMotion> motion_from_positions(const Skeleton& skeleton, const float* positions,
                                        int64_t frames, double fps) {
  if (Status s = skeleton.validate(); !s) return s;
  if (frames < 1 || positions == nullptr) {
    return error(Errc::kInvalidArgument, "motion_from_positions: need at least one frame");
  }
  if (!(fps > 0)) return error(Errc::kInvalidArgument, "motion_from_positions: fps must be > 0");
  const int J = skeleton.num_joints();
  for (int64_t i = 0; i < frames * J * 3; ++i) {
    if (!std::isfinite(positions[i])) {
      return error(Errc::kInvalidArgument, "motion_from_positions: non-finite position at frame " +
                                               std::to_string(i / (J * 3)));
    }
  }
  const auto children = skeleton.children();
  BvhMotion m;
  m.skeleton = skeleton;
  m.frame_time = 1.0 / fps;
  m.frames = frames;
  m.channels.resize(static_cast<size_t>(J));
  m.rotations.resize(static_cast<size_t>(frames * J));
  m.translations.resize(static_cast<size_t>(frames * J));
  auto P = [&](int64_t f, int j) {
    const float* p = positions + (f * J + j) * 3;
    return Eigen::Vector3d(p[0], p[1], p[2]);
  };
  std::vector<Eigen::Quaterniond> world(static_cast<size_t>(J));
  for (int64_t f = 0; f < frames; ++f) {
    for (int j = 0; j < J; ++j) {
      const int p = skeleton.parents[static_cast<size_t>(j)];
      const Eigen::Quaterniond wp =
          p < 0 ? Eigen::Quaterniond::Identity() : world[static_cast<size_t>(p)];
      // Align rest child directions (carried by the parent's world rotation) to observed ones.
      Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
      Eigen::Vector3d a1 = Eigen::Vector3d::Zero(), b1 = Eigen::Vector3d::Zero();
      int used = 0;
      for (int c : children[static_cast<size_t>(j)]) {
        const Eigen::Vector3d rest = skeleton.offsets[static_cast<size_t>(c)];
        const Eigen::Vector3d obs = P(f, c) - P(f, j);
        if (rest.norm() < 1e-9 || obs.norm() < 1e-9) continue;
        const Eigen::Vector3d a = (wp * rest).normalized();
        const Eigen::Vector3d b = obs.normalized();
        h += a * b.transpose();
        a1 += a;
        b1 += b;
        ++used;
      }
      Eigen::Quaterniond w = wp;
      if (used == 1) {
        w = Eigen::Quaterniond::FromTwoVectors(a1, b1) * wp;
      } else if (used > 1) {
        Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
        const Eigen::Vector3d& sv = svd.singularValues();
        if (sv[1] > 1e-6 * std::max(1.0, sv[0])) {
          Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
          d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
          const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
          w = Eigen::Quaterniond(r) * wp;
        } else if (a1.norm() > 1e-9 && b1.norm() > 1e-9) {
          w = Eigen::Quaterniond::FromTwoVectors(a1, b1) * wp;  // collinear children
        }
      }
      w.normalize();
      world[static_cast<size_t>(j)] = w;
      const auto idx = static_cast<size_t>(f * J + j);
      m.rotations[idx] = (wp.conjugate() * w).normalized();
      m.translations[idx] = p < 0 ? P(f, j) : Eigen::Vector3d(wp.conjugate() * (P(f, j) - P(f, p)));
    }
  }
  // Rest offsets from the first frame so the file's skeleton has the motion's bone lengths.
  for (int j = 1; j < J; ++j) m.skeleton.offsets[static_cast<size_t>(j)] = m.translation(0, j);
  for (int j = 0; j < J; ++j) {
    auto& ch = m.channels[static_cast<size_t>(j)];
    ch = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
          Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  }
  return m;
}

Status write_bvh(const std::string& path, const Skeleton& skeleton, const float* positions,
                 int64_t frames, double fps, const BvhWriteOptions& options) {
  auto m = motion_from_positions(skeleton, positions, frames, fps);
  if (!m) return error(m.status().code(), path + ": " + m.message());
  return write_bvh(path, *m, options);
}

}  // namespace anim::skeleton
