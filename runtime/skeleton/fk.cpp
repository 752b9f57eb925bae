#include "runtime/skeleton/fk.hpp"

namespace anim::skeleton {

void forward_kinematics_frame(const Skeleton& skeleton, const Eigen::Quaterniond* local_rotations,
                              const Eigen::Vector3d* local_translations,
                              Eigen::Vector3d* world_positions,
                              Eigen::Quaterniond* world_rotations) {
  const int J = skeleton.num_joints();
  // Scratch for world rotations when the caller does not want them.
  thread_local std::vector<Eigen::Quaterniond> scratch;
  Eigen::Quaterniond* wr = world_rotations;
  if (wr == nullptr) {
    scratch.resize(static_cast<size_t>(J));
    wr = scratch.data();
  }
  for (int j = 0; j < J; ++j) {
    const int p = skeleton.parents[static_cast<size_t>(j)];
    if (p < 0) {
      wr[j] = local_rotations[j];
      world_positions[j] = local_translations[j];
    } else {
      wr[j] = wr[p] * local_rotations[j];
      world_positions[j] = world_positions[p] + wr[p] * local_translations[j];
    }
  }
}

void forward_kinematics(const BvhMotion& motion, std::vector<Eigen::Vector3d>* world_positions,
                        std::vector<Eigen::Quaterniond>* world_rotations) {
  const int J = motion.num_joints();
  const auto n = static_cast<size_t>(motion.frames * J);
  std::vector<Eigen::Vector3d> pos_local;
  std::vector<Eigen::Vector3d>& pos = world_positions ? *world_positions : pos_local;
  pos.resize(n);
  if (world_rotations) world_rotations->resize(n);
  for (int64_t f = 0; f < motion.frames; ++f) {
    const auto o = static_cast<size_t>(f * J);
    forward_kinematics_frame(motion.skeleton, motion.rotations.data() + o,
                             motion.translations.data() + o, pos.data() + o,
                             world_rotations ? world_rotations->data() + o : nullptr);
  }
}

std::vector<float> world_positions(const BvhMotion& motion) {
  const int J = motion.num_joints();
  std::vector<float> out(static_cast<size_t>(motion.frames * J * 3));
  std::vector<Eigen::Vector3d> wp(static_cast<size_t>(J));
  for (int64_t f = 0; f < motion.frames; ++f) {
    const auto o = static_cast<size_t>(f * J);
    forward_kinematics_frame(motion.skeleton, motion.rotations.data() + o,
                             motion.translations.data() + o, wp.data(), nullptr);
    for (int j = 0; j < J; ++j) {
      for (int k = 0; k < 3; ++k) {
        out[(o + static_cast<size_t>(j)) * 3 + static_cast<size_t>(k)] =
            static_cast<float>(wp[static_cast<size_t>(j)][k]);
      }
    }
  }
  return out;
}

}  // namespace anim::skeleton
