#pragma once
// BVH (Biovision hierarchy) import and export. The reader accepts real-world files: any channel
// order, 3 or 6 channels per joint (position channels give the joint's local translation per frame,
// replacing OFFSET), End Sites, any rotation order, CRLF, arbitrary whitespace. Malformed input
// returns a kParseError Status naming the file and line; it never crashes or hangs (frame counts
// are checked against the data actually present before anything is allocated).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "runtime/core/status.hpp"
#include "runtime/skeleton/skeleton.hpp"

namespace anim::skeleton {

enum class Channel : uint8_t {
  kXposition,
  kYposition,
  kZposition,
  kXrotation,
  kYrotation,
  kZrotation
};

struct BvhMotion {
  Skeleton skeleton;                           // offsets in metres (file units * scale)
  std::vector<std::vector<Channel>> channels;  // per joint, in file order
  double frame_time = 1.0 / 30.0;              // seconds
  int64_t frames = 0;
  // Per frame and joint, row-major [frames][joints]:
  std::vector<Eigen::Quaterniond> rotations;  // local rotation relative to the parent
  std::vector<Eigen::Vector3d> translations;  // local translation (metres): position channels if
                                              // the joint has them, else its OFFSET
  double fps() const { return frame_time > 0 ? 1.0 / frame_time : 0.0; }
  int num_joints() const { return skeleton.num_joints(); }
  const Eigen::Quaterniond& rotation(int64_t frame, int joint) const {
    return rotations[static_cast<size_t>(frame * num_joints() + joint)];
  }
  const Eigen::Vector3d& translation(int64_t frame, int joint) const {
    return translations[static_cast<size_t>(frame * num_joints() + joint)];
  }
  Eigen::Vector3d root_translation(int64_t frame) const { return translation(frame, 0); }
};

struct BvhReadOptions {
  double scale = 0.01;              // multiplies file units (Bandai files are centimetres)
  int64_t max_frames = 10'000'000;  // hard cap, well above any real clip
  int max_joints = 4096;
  // Cap on frames x joints, the number of poses stored (56 bytes each, about 1.1 GB at the
  // default). Joints without channels cost no bytes in the file, so the byte-count check on
  // Frames: cannot bound them: a 10 kB file with 255 channel-less joints could otherwise ask
  // for terabytes.
  int64_t max_poses = 20'000'000;
};

Result<BvhMotion> read_bvh(const std::string& path, double scale = 0.01);
Result<BvhMotion> read_bvh(const std::string& path, const BvhReadOptions& options);
// `name_for_errors` is used in messages ("<name>:<line>: ...").
Result<BvhMotion> parse_bvh(std::string_view text, const std::string& name_for_errors,
                            double scale = 0.01);
Result<BvhMotion> parse_bvh(std::string_view text, const std::string& name_for_errors,
                            const BvhReadOptions& options);

struct BvhWriteOptions {
  double scale = 0.01;  // file units = metres / scale (0.01 writes centimetres)
  // Rotation channel order written for every joint (Euler order applied left to right).
  std::vector<Channel> rotation_order = {Channel::kZrotation, Channel::kXrotation,
                                         Channel::kYrotation};
  bool all_joints_have_position = false;  // else only the root has position channels
  int precision = 9;                      // significant digits
};

// Writes a motion (e.g. a read one or one from motion_from_positions). Joints whose
// translation varies over time must have position channels, so set all_joints_have_position for
// motions like the Bandai clips if exact translations matter.
std::string format_bvh(const BvhMotion& motion, const BvhWriteOptions& options = {});
Status write_bvh(const std::string& path, const BvhMotion& motion,
                 const BvhWriteOptions& options = {});

// Builds a BVH motion that reproduces world joint positions [T, J, 3] (metres, float, row-major)
// on `skeleton` (only bone directions of the rest pose matter; bone lengths are taken from the
// positions' first frame so exported files match the generated motion). Rotations are found by
// aligning each joint's rest child directions to the observed ones (minimal twist).
Result<BvhMotion> motion_from_positions(const Skeleton& skeleton, const float* positions,
                                        int64_t frames, double fps);
// Convenience: motion_from_positions + write_bvh.
Status write_bvh(const std::string& path, const Skeleton& skeleton, const float* positions,
                 int64_t frames, double fps, const BvhWriteOptions& options = {});

}  // namespace anim::skeleton
