#include "runtime/skeleton/features.hpp"

#include <algorithm>
#include <cmath>

#include "runtime/core/angles.hpp"
#include "runtime/skeleton/bvh.hpp"

namespace anim::skeleton {
namespace {

// Rotation about +y by `angle` applied to v (x, z only; y unchanged).
inline Eigen::Vector3d rot_y(double c, double s, const Eigen::Vector3d& v) {
  return {c * v.x() + s * v.z(), v.y(), -s * v.x() + c * v.z()};
}

Skeleton bandai_skeleton() {
  // Rest offsets of the Bandai files (cm -> m), joint_Root dropped (it is constant zero).
  struct J {
    const char* name;
    const char* parent;
    double x, y, z;
  };
  static const J kJoints[] = {
      {"Hips", "", 0, 93.9241, -3},
      {"Spine", "Hips", 15.7357, 0, 0},
      {"Chest", "Spine", 8.98455, -0.406207, 0},
      {"Neck", "Chest", 16.3773, 0, 0},
      {"Head", "Neck", 6.45672, 0, 0},
      {"Shoulder_L", "Chest", 12.9942, -0.242716, 4.98039},
      {"UpperArm_L", "Shoulder_L", 5.34809, 0, 0},
      {"LowerArm_L", "UpperArm_L", 24.3286, 0, 0},
      {"Hand_L", "LowerArm_L", 22.2916, 0, 0},
      {"Shoulder_R", "Chest", 12.9945, -0.242716, -4.98039},
      {"UpperArm_R", "Shoulder_R", -5.34813, 0, 0},
      {"LowerArm_R", "UpperArm_R", -24.3289, 0, 0},
      {"Hand_R", "LowerArm_R", -22.2915, 0, 0},
      {"UpperLeg_L", "Hips", -2.19248, -6.46944, 0},
      {"LowerLeg_L", "UpperLeg_L", 39.0811, 0, 0},
      {"Foot_L", "LowerLeg_L", 40.9854, 0, 0},
      {"Toes_L", "Foot_L", 11.7543, 0, 0},
      {"UpperLeg_R", "Hips", -2.19251, 6.46944, 0},
      {"LowerLeg_R", "UpperLeg_R", -39.0811, 0, 0},
      {"Foot_R", "LowerLeg_R", -40.9854, 0, 0},
      {"Toes_R", "Foot_R", -11.7543, 0, 0},
  };
  Skeleton s;
  for (const J& j : kJoints) {
    s.add_joint(j.name, j.parent[0] ? s.index_of(j.parent) : -1,
                Eigen::Vector3d(j.x, j.y, j.z) * 0.01);
  }
  for (const char* leaf : {"Head", "Hand_L", "Hand_R", "Toes_L", "Toes_R"}) {
    s.has_end_site[static_cast<size_t>(s.index_of(leaf))] = true;
  }
  return s;
}

// Facing rotation per frame as (cos, sin) of the rotation about y that maps the body's forward
// direction onto +z; also the heading angle itself.
void facing(const FeatureLayout& L, const double* pos /* [T,J,3] */, int64_t T,
            std::vector<double>& heading) {
  heading.assign(static_cast<size_t>(T), 0.0);
  const int J = L.num_joints;
  double prev = 0.0;
  for (int64_t t = 0; t < T; ++t) {
    auto P = [&](int j) {
      const double* p = pos + (t * J + j) * 3;
      return Eigen::Vector3d(p[0], p[1], p[2]);
    };
    const Eigen::Vector3d across =
        (P(L.hip_right) - P(L.hip_left)) + (P(L.shoulder_right) - P(L.shoulder_left));
    // forward = up x across
    const double fx = across.z(), fz = -across.x();
    double h = prev;
    if (fx * fx + fz * fz > 1e-18) h = std::atan2(fx, fz);
    heading[static_cast<size_t>(t)] = h;
    prev = h;
  }
}

}  // namespace

void rotation_to_6d(const Eigen::Matrix3d& r, double out[6]) {
  for (int k = 0; k < 3; ++k) {
    out[k] = r(k, 0);
    out[3 + k] = r(k, 1);
  }
}

Eigen::Matrix3d rotation_from_6d(const double in[6]) {
  Eigen::Vector3d a(in[0], in[1], in[2]), b(in[3], in[4], in[5]);
  if (!a.allFinite() || a.norm() < 1e-12) a = Eigen::Vector3d::UnitX();
  a.normalize();
  b -= a.dot(b) * a;
  if (!b.allFinite() || b.norm() < 1e-12) {
    b = a.unitOrthogonal();
  }
  b.normalize();
  Eigen::Matrix3d r;
  r.col(0) = a;
  r.col(1) = b;
  r.col(2) = a.cross(b);
  return r;
}

Result<FeatureLayout> make_layout(std::string name, const Skeleton& skeleton, int hip_left,
                                  int hip_right, int shoulder_left, int shoulder_right,
                                  std::vector<int> contact_joints, double contact_threshold,
                                  int fps) {
  if (Status s = skeleton.validate(); !s) return s;
  const int J = skeleton.num_joints();
  if (J < 2) return error(Errc::kInvalidArgument, "feature layout needs at least 2 joints");
  for (int j : {hip_left, hip_right, shoulder_left, shoulder_right}) {
    if (j < 0 || j >= J) return error(Errc::kInvalidArgument, "facing joint index out of range");
  }
  for (int j : contact_joints) {
    if (j < 0 || j >= J) return error(Errc::kInvalidArgument, "contact joint index out of range");
  }
  FeatureLayout L;
  L.name = std::move(name);
  L.skeleton = skeleton;
  L.num_joints = J;
  L.root_ang_vel = {0, 1};
  L.root_lin_vel = {1, 2};
  L.root_height = {3, 1};
  L.ric = {4, 3 * (J - 1)};
  L.rot6d = {L.ric.offset + L.ric.size, 6 * (J - 1)};
  L.local_vel = {L.rot6d.offset + L.rot6d.size, 3 * J};
  L.contacts = {L.local_vel.offset + L.local_vel.size, static_cast<int>(contact_joints.size())};
  L.dim = L.contacts.offset + L.contacts.size;
  L.hip_left = hip_left;
  L.hip_right = hip_right;
  L.shoulder_left = shoulder_left;
  L.shoulder_right = shoulder_right;
  L.contact_joints = std::move(contact_joints);
  L.contact_threshold = contact_threshold;
  L.fps = fps;
  return L;
}

const FeatureLayout& humanml3d_layout() {
  static const FeatureLayout kLayout = [] {
    // face_joint_indx = [r_hip 2, l_hip 1, r_shoulder 17, l_shoulder 16]; feet 7,10 / 8,11.
    auto r =
        make_layout("humanml3d", humanml3d_skeleton(), 1, 2, 16, 17, {7, 10, 8, 11}, 0.002, 20);
    return std::move(r).value();
  }();
  return kLayout;
}

const FeatureLayout& bandai_layout() {
  static const FeatureLayout kLayout = [] {
    const Skeleton s = bandai_skeleton();
    // Same speed threshold as HumanML3D (0.002 m^2 per frame at 20 fps), rescaled to 30 fps.
    const double thr = 0.002 * (20.0 / 30.0) * (20.0 / 30.0);
    auto r = make_layout(
        "bandai", s, s.index_of("UpperLeg_L"), s.index_of("UpperLeg_R"), s.index_of("UpperArm_L"),
        s.index_of("UpperArm_R"),
        {s.index_of("Foot_L"), s.index_of("Toes_L"), s.index_of("Foot_R"), s.index_of("Toes_R")},
        thr, 30);
    return std::move(r).value();
  }();
  return kLayout;
}

Result<FeatureLayout> layout_by_name(const std::string& name) {
  if (name == "humanml3d") return humanml3d_layout();
  if (name == "bandai") return bandai_layout();
  return error(Errc::kInvalidArgument,
               "unknown feature layout '" + name + "' (known: humanml3d, bandai)");
}

Result<std::vector<float>> encode(const FeatureLayout& L, const EncodeInput& in) {
  const int J = L.num_joints;
  const int64_t T = in.frames;
  if (in.positions == nullptr || T < 2) {
    return error(Errc::kInvalidArgument, "encode: need at least 2 frames of positions");
  }
  std::vector<double> pos(static_cast<size_t>(T * J * 3));
  for (size_t i = 0; i < pos.size(); ++i) {
    pos[i] = in.positions[i];
    if (!std::isfinite(pos[i])) {
      return error(Errc::kInvalidArgument,
                   "encode: non-finite position at frame " + std::to_string(i / (J * 3)));
    }
  }
  // Local rotations: given, or solved from positions on the layout's rest skeleton.
  std::vector<Eigen::Quaterniond> solved;
  const Eigen::Quaterniond* rots = in.local_rotations;
  if (rots == nullptr) {
    auto m = motion_from_positions(L.skeleton, in.positions, T, L.fps);
    if (!m) return m.status();
    solved = std::move(m->rotations);
    rots = solved.data();
  }
  std::vector<double> heading;
  facing(L, pos.data(), T, heading);
  auto P = [&](int64_t t, int j) {
    const double* p = pos.data() + (t * J + j) * 3;
    return Eigen::Vector3d(p[0], p[1], p[2]);
  };
  const int F = L.dim;
  std::vector<float> out(static_cast<size_t>((T - 1) * F));
  for (int64_t k = 0; k + 1 < T; ++k) {
    float* f = out.data() + k * F;
    // r_rot[k] rotates by -heading[k] about y.
    const double ck = std::cos(-heading[static_cast<size_t>(k)]);
    const double sk = std::sin(-heading[static_cast<size_t>(k)]);
    const double c1 = std::cos(-heading[static_cast<size_t>(k + 1)]);
    const double s1 = std::sin(-heading[static_cast<size_t>(k + 1)]);
    const double dh =
        wrap_pi(heading[static_cast<size_t>(k + 1)] - heading[static_cast<size_t>(k)]);
    f[L.root_ang_vel.offset] = static_cast<float>(-dh / 2.0);
    const Eigen::Vector3d root = P(k, 0);
    const Eigen::Vector3d v = rot_y(c1, s1, P(k + 1, 0) - root);
    f[L.root_lin_vel.offset] = static_cast<float>(v.x());
    f[L.root_lin_vel.offset + 1] = static_cast<float>(v.z());
    f[L.root_height.offset] = static_cast<float>(root.y());
    for (int j = 1; j < J; ++j) {
      Eigen::Vector3d d = P(k, j);
      d.x() -= root.x();
      d.z() -= root.z();
      d = rot_y(ck, sk, d);
      for (int a = 0; a < 3; ++a) f[L.ric_index(j) + a] = static_cast<float>(d[a]);
      double r6[6];
      rotation_to_6d(rots[k * J + j].normalized().toRotationMatrix(), r6);
      for (int a = 0; a < 6; ++a) f[L.rot6d_index(j) + a] = static_cast<float>(r6[a]);
    }
    for (int j = 0; j < J; ++j) {
      const Eigen::Vector3d lv = rot_y(ck, sk, P(k + 1, j) - P(k, j));
      for (int a = 0; a < 3; ++a) f[L.local_vel_index(j) + a] = static_cast<float>(lv[a]);
    }
    for (size_t c = 0; c < L.contact_joints.size(); ++c) {
      const int j = L.contact_joints[c];
      const double v2 = (P(k + 1, j) - P(k, j)).squaredNorm();
      f[L.contacts.offset + static_cast<int>(c)] = v2 < L.contact_threshold ? 1.0f : 0.0f;
    }
  }
  return out;
}

namespace {

// Copies features, applying the non-finite policy. Returns an error message on failure.
Status prepare(const FeatureLayout& L, const float* features, int64_t T, NonFinitePolicy policy,
               std::vector<double>& f) {
  if (L.dim <= 0 || L.num_joints < 2) {
    return error(Errc::kInvalidArgument, "recover: invalid feature layout");
  }
  if (features == nullptr || T < 0) {
    return error(Errc::kInvalidArgument, "recover: no features");
  }
  f.resize(static_cast<size_t>(T * L.dim));
  for (int64_t i = 0; i < T * L.dim; ++i) {
    double x = features[i];
    if (!std::isfinite(x)) {
      if (policy == NonFinitePolicy::kError) {
        return error(Errc::kInvalidArgument, "recover: non-finite feature at frame " +
                                                 std::to_string(i / L.dim) + ", column " +
                                                 std::to_string(i % L.dim));
      }
      x = 0.0;
    }
    if (policy == NonFinitePolicy::kSanitize) x = std::clamp(x, -1e4, 1e4);
    f[static_cast<size_t>(i)] = x;
  }
  return Status::ok();
}

// Integrated facing angle theta_k (half-angle convention, as HumanML3D) and root positions.
void recover_root(const FeatureLayout& L, const std::vector<double>& f, int64_t T,
                  std::vector<double>& theta, std::vector<Eigen::Vector3d>& root) {
  const int F = L.dim;
  theta.assign(static_cast<size_t>(T), 0.0);
  root.assign(static_cast<size_t>(T), Eigen::Vector3d::Zero());
  double th = 0.0;
  Eigen::Vector3d r = Eigen::Vector3d::Zero();
  for (int64_t k = 0; k < T; ++k) {
    if (k > 0) {
      th += f[static_cast<size_t>((k - 1) * F + L.root_ang_vel.offset)];
      // step = qinv(q_k) applied to (vx, 0, vz); q_k rotates by 2*theta about y.
      const Eigen::Vector3d step(f[static_cast<size_t>((k - 1) * F + L.root_lin_vel.offset)], 0,
                                 f[static_cast<size_t>((k - 1) * F + L.root_lin_vel.offset + 1)]);
      r += rot_y(std::cos(-2 * th), std::sin(-2 * th), step);
    }
    theta[static_cast<size_t>(k)] = th;
    root[static_cast<size_t>(k)] =
        Eigen::Vector3d(r.x(), f[static_cast<size_t>(k * F + L.root_height.offset)], r.z());
  }
}

}  // namespace

Result<std::vector<float>> recover_positions(const FeatureLayout& L, const float* features,
                                             int64_t T, NonFinitePolicy policy) {
  std::vector<double> f;
  if (Status s = prepare(L, features, T, policy, f); !s) return s;
  const int J = L.num_joints, F = L.dim;
  std::vector<double> theta;
  std::vector<Eigen::Vector3d> root;
  recover_root(L, f, T, theta, root);
  std::vector<float> out(static_cast<size_t>(T * J * 3));
  for (int64_t k = 0; k < T; ++k) {
    const double c = std::cos(-2 * theta[static_cast<size_t>(k)]);
    const double s = std::sin(-2 * theta[static_cast<size_t>(k)]);
    const Eigen::Vector3d& r = root[static_cast<size_t>(k)];
    float* o = out.data() + k * J * 3;
    o[0] = static_cast<float>(r.x());
    o[1] = static_cast<float>(r.y());
    o[2] = static_cast<float>(r.z());
    for (int j = 1; j < J; ++j) {
      const double* q = f.data() + k * F + L.ric_index(j);
      const Eigen::Vector3d p = rot_y(c, s, Eigen::Vector3d(q[0], q[1], q[2]));
      o[j * 3 + 0] = static_cast<float>(p.x() + r.x());
      o[j * 3 + 1] = static_cast<float>(p.y());
      o[j * 3 + 2] = static_cast<float>(p.z() + r.z());
    }
  }
  return out;
}

Result<std::vector<Eigen::Quaterniond>> recover_local_rotations(const FeatureLayout& L,
                                                                const float* features, int64_t T) {
  std::vector<double> f;
  if (Status s = prepare(L, features, T, NonFinitePolicy::kError, f); !s) return s;
  const int J = L.num_joints, F = L.dim;
  std::vector<double> theta;
  std::vector<Eigen::Vector3d> root;
  recover_root(L, f, T, theta, root);
  std::vector<Eigen::Quaterniond> out(static_cast<size_t>(T * J));
  for (int64_t k = 0; k < T; ++k) {
    // The body's yaw is the inverse of the facing rotation.
    out[static_cast<size_t>(k * J)] = Eigen::Quaterniond(
        Eigen::AngleAxisd(-2 * theta[static_cast<size_t>(k)], Eigen::Vector3d::UnitY()));
    for (int j = 1; j < J; ++j) {
      out[static_cast<size_t>(k * J + j)] =
          Eigen::Quaterniond(rotation_from_6d(f.data() + k * F + L.rot6d_index(j)));
    }
  }
  return out;
}

void normalize(std::vector<float>& features, const std::vector<float>& mean,
               const std::vector<float>& std) {
  const size_t F = mean.size();
  if (F == 0 || std.size() != F) return;
  for (size_t i = 0; i < features.size(); ++i) {
    features[i] = (features[i] - mean[i % F]) / std[i % F];
  }
}

void denormalize(std::vector<float>& features, const std::vector<float>& mean,
                 const std::vector<float>& std) {
  const size_t F = mean.size();
  if (F == 0 || std.size() != F) return;
  for (size_t i = 0; i < features.size(); ++i) {
    features[i] = features[i] * std[i % F] + mean[i % F];
  }
}

}  // namespace anim::skeleton
