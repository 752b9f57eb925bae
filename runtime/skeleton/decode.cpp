#include "runtime/skeleton/decode.hpp"

#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>

#include "runtime/skeleton/fk.hpp"

namespace anim::skeleton {
namespace {

// With kSanitize, a cleaned copy (the rule of recover_positions) so every channel below is read
// from the same finite values; with kError the input itself, checked by recover_positions.
const float* apply_policy(const FeatureLayout& L, const float* features, int64_t T,
                          NonFinitePolicy policy, std::vector<float>& storage) {
  if (policy != NonFinitePolicy::kSanitize || features == nullptr || T <= 0) return features;
  storage.assign(features, features + T * L.dim);
  for (float& x : storage) x = std::isfinite(x) ? std::clamp(x, -1e4f, 1e4f) : 0.0f;
  return storage.data();
}

// The yaw that takes frame k's facing-frame vectors (ric, local_vel) into the world: the same
// integrated root_ang_vel recover_positions uses (twice the half-angle, negated).
std::vector<double> world_yaw(const FeatureLayout& L, const float* f, int64_t T) {
  std::vector<double> yaw(static_cast<size_t>(std::max<int64_t>(T, 0)));
  double th = 0.0;
  for (int64_t k = 0; k < T; ++k) {
    if (k > 0) th += f[(k - 1) * L.dim + L.root_ang_vel.offset];
    yaw[static_cast<size_t>(k)] = -2.0 * th;
  }
  return yaw;
}

Eigen::Vector3d at(const std::vector<float>& p, int64_t k, int J, int j) {
  const float* q = p.data() + (k * J + j) * 3;
  return {q[0], q[1], q[2]};
}

}  // namespace

Result<Decode> parse_decode(std::string_view name) {
  if (name == "ric") return Decode::kRic;
  if (name == "fk") return Decode::kFk;
  if (name == "fused") return Decode::kFused;
  return error(Errc::kInvalidArgument,
               "unknown decode '" + std::string(name) + "' (known: ric, fk, fused)");
}

const char* decode_name(Decode d) {
  switch (d) {
    case Decode::kRic:
      return "ric";
    case Decode::kFk:
      return "fk";
    case Decode::kFused:
      return "fused";
  }
  return "?";
}

Result<std::vector<float>> recover_positions_fk(const FeatureLayout& L, const float* features,
                                                int64_t T, NonFinitePolicy policy) {
  std::vector<float> clean;
  const float* f = apply_policy(L, features, T, policy, clean);
  auto ric = recover_positions(L, f, T, policy);
  if (!ric) return ric.status();
  auto local = recover_local_rotations(L, f, T);
  if (!local) return local.status();
  const Skeleton& s = L.skeleton;
  const int J = L.num_joints;
  std::vector<int> root_children;
  for (int j = 1; j < J; ++j)
    if (s.parents[static_cast<size_t>(j)] == 0) root_children.push_back(j);
  std::vector<Eigen::Quaterniond> q(static_cast<size_t>(J));
  std::vector<Eigen::Vector3d> t(s.offsets.begin(), s.offsets.end()), w(static_cast<size_t>(J));
  std::vector<float> out(static_cast<size_t>(T * J * 3));
  for (int64_t k = 0; k < T; ++k) {
    const Eigen::Vector3d root = at(*ric, k, J, 0);
    // Root rotation: the one that best carries the rest offsets of its children onto where ric
    // puts them (at least two non-collinear children on a humanoid hip).
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (int c : root_children) {
      h += s.offsets[static_cast<size_t>(c)] * (at(*ric, k, J, c) - root).transpose();
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
    if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1.0;
    Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
    if (!r.allFinite()) r = Eigen::Matrix3d::Identity();
    q[0] = Eigen::Quaterniond(r).normalized();
    for (int j = 1; j < J; ++j)
      q[static_cast<size_t>(j)] = (*local)[static_cast<size_t>(k * J + j)];
    t[0] = root;
    forward_kinematics_frame(s, q.data(), t.data(), w.data(), nullptr);
    for (int j = 0; j < J; ++j)
      for (int a = 0; a < 3; ++a)
        out[static_cast<size_t>((k * J + j) * 3 + a)] =
            static_cast<float>(w[static_cast<size_t>(j)][a]);
  }
  return out;
}

Result<std::vector<float>> recover_positions_fused(const FeatureLayout& L, const float* features,
                                                   int64_t T, double velocity_weight,
                                                   NonFinitePolicy policy, int64_t pinned_frames,
                                                   const float* pinned_positions) {
  if (!(velocity_weight >= 0.0) || !std::isfinite(velocity_weight))
    return error(Errc::kInvalidArgument, "fused decode: velocity weight must be finite and >= 0");
  std::vector<float> clean;
  const float* f = apply_policy(L, features, T, policy, clean);
  auto ric = recover_positions(L, f, T, policy);
  if (!ric) return ric.status();
  const int J = L.num_joints, F = L.dim;
  // Normal equations (I + w D'D) p = ric + w D'vel, D the forward difference over T frames
  // (T-1 rows: local_vel of the last frame points past the window and is not used). Pinned
  // frames [0, P) are known (their ric or the given positions): only frames P.. are unknowns,
  // and the link from P-1 to P moves p_{P-1} to the right-hand side.
  const int64_t P = std::clamp<int64_t>(pinned_frames, 0, T);
  const int64_t n = T - P;
  if (pinned_positions != nullptr) {
    for (int64_t i = 0; i < P * J * 3; ++i) {
      if (!std::isfinite(pinned_positions[i]))
        return error(Errc::kInvalidArgument, "fused decode: non-finite pinned position");
      (*ric)[static_cast<size_t>(i)] = pinned_positions[i];
    }
  }
  if (n == 0 || T < 2 || velocity_weight == 0.0) return ric;
  const std::vector<double> yaw = world_yaw(L, f, T);
  Eigen::SparseMatrix<double> a(n, n);
  std::vector<Eigen::Triplet<double>> trips;
  trips.reserve(static_cast<size_t>(3 * n));
  for (int64_t k = P; k < T; ++k) {
    const double links = (k > 0 ? 1.0 : 0.0) + (k + 1 < T ? 1.0 : 0.0);
    trips.emplace_back(k - P, k - P, 1.0 + velocity_weight * links);
    if (k + 1 < T) {
      trips.emplace_back(k - P, k + 1 - P, -velocity_weight);
      trips.emplace_back(k + 1 - P, k - P, -velocity_weight);
    }
  }
  a.setFromTriplets(trips.begin(), trips.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(a);
  if (solver.info() != Eigen::Success)
    return error(Errc::kInternal, "fused decode: factorisation failed");
  Eigen::MatrixXd rhs(T, 3 * J);
  for (int64_t k = 0; k < T; ++k)
    for (int i = 0; i < 3 * J; ++i) rhs(k, i) = (*ric)[static_cast<size_t>(k * J * 3 + i)];
  for (int64_t k = 0; k + 1 < T; ++k) {
    const double c = std::cos(yaw[static_cast<size_t>(k)]),
                 s = std::sin(yaw[static_cast<size_t>(k)]);
    for (int j = 0; j < J; ++j) {
      const float* v = f + k * F + L.local_vel_index(j);
      // Same rotation about y as recover_positions applies to frame k's ric.
      const double vx = c * v[0] + s * v[2], vy = v[1], vz = -s * v[0] + c * v[2];
      const double d[3] = {vx, vy, vz};
      for (int ax = 0; ax < 3; ++ax) {
        rhs(k, 3 * j + ax) -= velocity_weight * d[ax];
        rhs(k + 1, 3 * j + ax) += velocity_weight * d[ax];
      }
    }
  }
  Eigen::MatrixXd b = rhs.bottomRows(n);
  if (P > 0) {
    for (int i = 0; i < 3 * J; ++i)
      b(0, i) += velocity_weight * (*ric)[static_cast<size_t>((P - 1) * J * 3 + i)];
  }
  const Eigen::MatrixXd p = solver.solve(b);
  std::vector<float> out = std::move(*ric);  // pinned frames keep their (given) positions
  for (int64_t k = P; k < T; ++k)
    for (int i = 0; i < 3 * J; ++i)
      out[static_cast<size_t>(k * J * 3 + i)] = static_cast<float>(p(k - P, i));
  return out;
}

Result<std::vector<float>> decode_positions(const FeatureLayout& L, const float* features,
                                            int64_t T, const DecodeOptions& o,
                                            NonFinitePolicy policy) {
  switch (o.method) {
    case Decode::kRic:
      return recover_positions(L, features, T, policy);
    case Decode::kFk:
      return recover_positions_fk(L, features, T, policy);
    case Decode::kFused:
      return recover_positions_fused(L, features, T, o.velocity_weight, policy, o.pinned_frames,
                                     o.pinned_positions);
  }
  return error(Errc::kInvalidArgument, "decode: unknown method");
}

}  // namespace anim::skeleton
